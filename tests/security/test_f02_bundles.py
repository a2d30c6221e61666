"""Finding 2: a machine holds its own key and the CA's certificate, nothing more.

What a worker PC is given by the README's steps (``dualsim-pki`` as it issues it) is
searched for every private key in it, and those keys are used as an attacker on that
PC would: to mint a console certificate for ``alice`` and log in to a real secure
router with it. The CA's own key, which stays in the CA's folder, mints one the router
takes: the forgery is sound, only the key is missing.
"""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

import pytest
import zenoh
from bundles import Bundles
from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID


def private_keys(folder: Path) -> list[ec.EllipticCurvePrivateKey]:
    """Every PEM private key in any file under ``folder``."""
    keys = []
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        data = path.read_bytes()
        for block in data.split(b"-----END PRIVATE KEY-----")[:-1]:
            pem = block[block.index(b"-----BEGIN PRIVATE KEY-----") :]
            key = serialization.load_pem_private_key(pem + b"-----END PRIVATE KEY-----\n", None)
            assert isinstance(key, ec.EllipticCurvePrivateKey)
            keys.append(key)
    return keys


def public(key: ec.EllipticCurvePrivateKey | ec.EllipticCurvePublicKey) -> bytes:
    pub = key.public_key() if isinstance(key, ec.EllipticCurvePrivateKey) else key
    return pub.public_bytes(
        serialization.Encoding.DER, serialization.PublicFormat.SubjectPublicKeyInfo
    )


def certificate(folder: Path) -> x509.Certificate:
    tls = json.loads((folder / "zenoh.json5").read_text())["transport"]["link"]["tls"]
    return x509.load_pem_x509_certificate(Path(tls["connect_certificate"]).read_bytes())


def ca_certificate(folder: Path) -> x509.Certificate:
    tls = json.loads((folder / "zenoh.json5").read_text())["transport"]["link"]["tls"]
    return x509.load_pem_x509_certificate(Path(tls["root_ca_certificate"]).read_bytes())


def mint(signer: ec.EllipticCurvePrivateKey, issuer: x509.Name, cn: str) -> tuple[bytes, bytes]:
    """(certificate, key) PEMs for ``cn``, as the CA's certificate would name its issue."""
    key = ec.generate_private_key(ec.SECP256R1())
    now = dt.datetime.now(dt.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)]))
        .issuer_name(issuer)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=1))
        .add_extension(x509.SubjectAlternativeName([x509.DNSName("localhost")]), critical=False)
        .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
        .sign(signer, hashes.SHA256())
    )
    pem = key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    return cert.public_bytes(serialization.Encoding.PEM), pem


def log_in_as(folder: Path, cert: bytes, key: bytes, where: Path) -> zenoh.Session:
    """A session with the worker PC's own config, presenting the minted certificate."""
    where.mkdir()
    (where / "cert.pem").write_bytes(cert)
    (where / "key.pem").write_bytes(key)
    config = json.loads((folder / "zenoh.json5").read_text())
    config["transport"]["link"]["tls"] |= {
        "enable_mtls": True,
        "connect_certificate": str(where / "cert.pem"),
        "connect_private_key": str(where / "key.pem"),
    }
    config["transport"].pop("auth", None)
    (where / "zenoh.json5").write_text(json.dumps(config))
    return zenoh.open(zenoh.Config.from_file(str(where / "zenoh.json5")))


@pytest.fixture
def deployment(tmp_path, endpoint, make_router) -> Bundles:
    tls = endpoint.replace("tcp/", "tls/")
    bundles = Bundles(tmp_path / "lab", tls)
    for name in ("worker", "console.alice", "router"):
        bundles.issue(name)
    make_router(bundles.root, tls).start()
    return bundles


def test_a_worker_pc_holds_only_the_workers_own_key(deployment):
    folder = deployment.root / "worker"
    keys = [public(k) for k in private_keys(folder)]
    own = certificate(folder)
    assert public(ca_certificate(folder).public_key()) not in keys, "the CA's key is on it"
    assert len(keys) == 1, f"{len(keys)} private keys on a worker PC"
    assert keys == [public(own.public_key())]
    assert own.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == "worker"


def test_no_key_on_a_worker_pc_mints_a_certificate_the_router_takes(deployment, tmp_path):
    folder = deployment.root / "worker"
    issuer = ca_certificate(folder).subject
    for i, key in enumerate(private_keys(folder)):
        cert, cert_key = mint(key, issuer, "console.alice")
        with pytest.raises(zenoh.ZError):
            log_in_as(folder, cert, cert_key, tmp_path / f"forged-{i}").close()
    ca_key = serialization.load_pem_private_key((deployment.ca / "ca-key.pem").read_bytes(), None)
    assert isinstance(ca_key, ec.EllipticCurvePrivateKey)
    cert, cert_key = mint(ca_key, issuer, "console.alice")
    log_in_as(folder, cert, cert_key, tmp_path / "by-the-ca").close()  # the CA's key would
