"""Across machines, on loopback: the lab PKI, the router, the secure and lab profiles."""

from __future__ import annotations

import json
import os
import sqlite3
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh
from cryptography import x509
from cryptography.hazmat.primitives import hashes
from cryptography.hazmat.primitives.asymmetric import ec

from deploy.authority import write_deployment
from deploy.pki import common_name

BIN = Path(sys.executable).parent


def role_session(router, name: str) -> zenoh.Session:
    return zenoh.open(zenoh.Config.from_file(str(router.config(name))))


@pytest.fixture
def secure(secure_router):
    return secure_router


def pki(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "dualsim-pki"), *args], capture_output=True, text=True, cwd=cwd, check=False
    )


@pytest.mark.world
def test_pki_issues_each_machine_a_bundle_of_its_own_key_and_the_cas_certificate(tmp_path):
    assert pki("init", "lab-ca", "--host", "lab-pc", cwd=tmp_path).returncode == 0
    bundles = {
        "router": ["router"],
        "evolver": ["evolver"],
        "worker": ["worker"],
        "bridge.nao": ["bridge", "--robot", "nao"],
        "console.alice": ["console", "--operator", "alice"],
    }
    for name, args in bundles.items():
        done = pki("issue", "lab-ca", *args, "--out", f"{name}-pki", cwd=tmp_path)
        assert done.returncode == 0, done.stderr
    ca = x509.load_pem_x509_certificate((tmp_path / "lab-ca" / "ca.pem").read_bytes())
    for name in bundles:
        bundle = tmp_path / f"{name}-pki"
        assert sorted(p.name for p in bundle.iterdir()) == [
            "ca.pem",
            "cert.pem",
            "key.pem",
            "zenoh.json5",
        ]
        assert (bundle / "ca.pem").read_bytes() == (tmp_path / "lab-ca" / "ca.pem").read_bytes()
        assert common_name(bundle / "cert.pem") == name
        assert stat.S_IMODE(os.stat(bundle / "key.pem").st_mode) == 0o600
        cert = x509.load_pem_x509_certificate((bundle / "cert.pem").read_bytes())
        ca.public_key().verify(
            cert.signature, cert.tbs_certificate_bytes, ec.ECDSA(hashes.SHA256())
        )
        names = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        assert "lab-pc" in names.get_values_for_type(x509.DNSName)
        config = json.loads((bundle / "zenoh.json5").read_text())
        assert config["mode"] == ("router" if name == "router" else "client")
        assert f"{name}-pki/key.pem" in json.dumps(config)  # relative to the bundle's folder
    again = pki("init", "lab-ca", cwd=tmp_path)
    assert again.returncode == 2 and "already holds a CA" in again.stderr
    for wrong, why in (
        (["bridge"], "needs a --robot"),
        (["worker", "--robot", "nao"], "goes with the bridge role"),
        (["console", "--operator", "a/b"], "needs a --operator"),
        (["worker", "--out", "lab-ca"], "exists"),
    ):
        done = pki("issue", "lab-ca", *wrong, cwd=tmp_path)
        assert done.returncode == 2 and why in done.stderr, done.stderr


@pytest.mark.world
def test_a_bridge_refuses_the_bundle_of_another_robot(tmp_path):
    configs = write_deployment(tmp_path, "secure", "tls/localhost:7447", [], robots=("nao",))
    for config, robot in ((configs["bridge.nao"], "nao2"), (configs["console.operator"], "nao")):
        done = subprocess.run(
            [
                *(str(BIN / "dualsim-bridge"), "-c", str(config), "--naoqi", "tcp://127.0.0.1:1"),
                *("--robot", robot, "--target", "mock", "--ticket-key", str(tmp_path / "none")),
            ],
            capture_output=True,
            text=True,
            check=False,
        )
        assert done.returncode == 2, done.stderr
        assert f"not of the bridge of {robot}" in done.stderr


def test_access_control_keeps_each_role_to_its_own_keys(secure, fault_table):
    got: list[tuple[str, bytes]] = []
    arrived = threading.Condition()

    def on(sample: zenoh.Sample) -> None:
        with arrived:
            got.append((str(sample.key_expr), sample.payload.to_bytes()))
            arrived.notify_all()

    names = {
        "evolver": "evolver",
        "worker": "worker",
        "bridge": "bridge.nao",
        "console": "console.operator",
    }
    sessions = {r: role_session(secure, n) for r, n in names.items()}
    try:
        sub = sessions["console"].declare_subscriber("dualsim/**", on)
        serve = lambda q: (q.reply("dualsim/worker/primary/mujoco/w1/eval", b"ok"), q.drop())  # noqa: E731
        queryable = sessions["worker"].declare_queryable(
            "dualsim/worker/primary/mujoco/w1/eval", serve
        )
        time.sleep(0.5)  # declarations travel through the router
        forged = [
            ("worker", "dualsim/run/x/progress"),
            ("bridge", "dualsim/run/x/candidates/c1"),
            ("worker", "dualsim/robot/nao/estop"),
            ("evolver", "dualsim/robot/nao/state"),
        ]
        for role, key in forged:
            sessions[role].put(key, f"forged by {role}".encode())
        allowed = [
            ("evolver", "dualsim/run/x/progress"),
            ("bridge", "dualsim/robot/nao/state"),
            ("console", "dualsim/robot/nao/estop"),
        ]
        for role, key in allowed:
            sessions[role].put(key, f"sent by {role}".encode())
        with arrived:
            assert arrived.wait_for(lambda: len(got) >= len(allowed), 10)
        by_evolver = list(
            sessions["evolver"].get("dualsim/worker/primary/mujoco/w1/eval", timeout=3)
        )
        by_console = list(
            sessions["console"].get("dualsim/worker/primary/mujoco/w1/eval", timeout=3)
        )
        by_bridge = list(sessions["bridge"].get("dualsim/worker/primary/mujoco/w1/eval", timeout=3))
        time.sleep(0.5)  # let anything forged that slipped through arrive too
        sub.undeclare()
        queryable.undeclare()
    finally:
        for s in sessions.values():
            s.close()
    assert sorted(got) == sorted((k, f"sent by {r}".encode()) for r, k in allowed)
    assert [r.ok is not None for r in by_evolver] == [True]
    assert by_console == [] and by_bridge == []
    fault_table.append(
        {"fault": "roles' certificates used for other roles' keys (6 tries)", "survived": True}
    )


def test_strangers_are_refused(secure, tmp_path, endpoint, fault_table):
    config = json.loads(secure.config("console.operator").read_text())
    no_cert = json.loads(json.dumps(config))
    tls = no_cert["transport"]["link"]["tls"]
    del tls["connect_certificate"], tls["connect_private_key"]
    tls["enable_mtls"] = False
    other = tmp_path / "other"
    foreign_path = write_deployment(other, "secure", endpoint.replace("tcp/", "tls/"), [])
    foreign = json.loads(foreign_path["console.operator"].read_text())
    ca = secure.directory / "console.operator" / "ca.pem"
    foreign["transport"]["link"]["tls"]["root_ca_certificate"] = str(ca)
    for name, c in (("no certificate", no_cert), ("another CA's certificate", foreign)):
        path = tmp_path / f"{name}.json5"
        path.write_text(json.dumps(c))
        with pytest.raises(zenoh.ZError):
            zenoh.open(zenoh.Config.from_file(str(path)))
        fault_table.append({"fault": f"client with {name} (secure profile)", "survived": True})


def test_lab_profile_refuses_a_wrong_password(tmp_path, endpoint, make_router, fault_table):
    tls = endpoint.replace("tcp/", "tls/")
    directory = tmp_path / "lab"
    write_deployment(directory, "lab", tls, [])
    router = make_router(directory, tls)
    router.start()
    role_session(router, "console.operator").close()  # the right password gets in
    config = json.loads(router.config("console.operator").read_text())
    config["transport"]["auth"]["usrpwd"]["password"] = "not-the-password"
    path = tmp_path / "wrong.json5"
    path.write_text(json.dumps(config))
    with pytest.raises(zenoh.ZError):
        zenoh.open(zenoh.Config.from_file(str(path)))
    fault_table.append({"fault": "client with a wrong password (lab profile)", "survived": True})


def test_a_secure_deployment_runs_an_evolution_through_the_router(secure, tmp_path):
    run_file = tmp_path / "run.toml"
    run_file.write_text(
        '[run]\npopulation = 10\ngenerations = 3\nengine = "mujoco"\n'
        "[sim]\nepisode_s = 1.0\n[gate]\nvalidator_workers = 0\nthreshold = 1e9\n"
    )
    db = tmp_path / "secure.db"
    proc = subprocess.run(
        [
            str(BIN / "dualsim-evolver"),
            "run",
            "--db",
            str(db),
            "--run-file",
            str(run_file),
            "--zenoh-config",
            str(secure.config("evolver")),
            "--local-workers",
            "2",
            "--worker-zenoh-config",
            str(secure.config("worker")),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "joined the mujoco primary pool" in proc.stderr
    with sqlite3.connect(db) as con:
        assert con.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        gens = con.execute("SELECT evaluations, cached FROM generations").fetchall()
        stored = con.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]
    assert len(gens) == 3 and all(s + c == 10 for s, c in gens)
    assert stored == sum(s for s, _ in gens)
