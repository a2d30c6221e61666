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

from deploy.pki import ROLES, common_name
from deploy.profiles import write_profile

BIN = Path(sys.executable).parent


def role_session(directory: Path, role: str) -> zenoh.Session:
    return zenoh.open(zenoh.Config.from_file(str(directory / f"{role}.json5")))


@pytest.fixture
def secure(secure_router):
    return secure_router.directory


@pytest.mark.world
def test_pki_init_gives_each_role_a_private_key_and_a_certificate_from_the_ca(tmp_path):
    directory = tmp_path / "lab"

    def run():
        return subprocess.run(
            [str(BIN / "dualsim-pki"), "init", str(directory), "--host", "lab-pc"],
            capture_output=True,
            text=True,
            check=False,
        )

    assert run().returncode == 0
    ca = x509.load_pem_x509_certificate((directory / "ca.pem").read_bytes())
    for role in ROLES:
        assert common_name(directory / f"{role}.pem") == role
        assert stat.S_IMODE(os.stat(directory / f"{role}-key.pem").st_mode) == 0o600
        cert = x509.load_pem_x509_certificate((directory / f"{role}.pem").read_bytes())
        ca.public_key().verify(
            cert.signature, cert.tbs_certificate_bytes, ec.ECDSA(hashes.SHA256())
        )
        names = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        assert "lab-pc" in names.get_values_for_type(x509.DNSName)
        config = json.loads((directory / f"{role}.json5").read_text())
        assert config["mode"] == ("router" if role == "router" else "client")
    again = run()
    assert again.returncode == 2 and "already holds a CA" in again.stderr


def test_access_control_keeps_each_role_to_its_own_keys(secure, fault_table):
    got: list[tuple[str, bytes]] = []
    arrived = threading.Condition()

    def on(sample: zenoh.Sample) -> None:
        with arrived:
            got.append((str(sample.key_expr), sample.payload.to_bytes()))
            arrived.notify_all()

    sessions = {r: role_session(secure, r) for r in ("evolver", "worker", "bridge", "console")}
    try:
        sub = sessions["console"].declare_subscriber("dualsim/**", on)
        serve = lambda q: (q.reply("dualsim/worker/mujoco/w1/eval", b"ok"), q.drop())  # noqa: E731
        queryable = sessions["worker"].declare_queryable("dualsim/worker/mujoco/w1/eval", serve)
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
        by_evolver = list(sessions["evolver"].get("dualsim/worker/mujoco/w1/eval", timeout=3))
        by_console = list(sessions["console"].get("dualsim/worker/mujoco/w1/eval", timeout=3))
        by_bridge = list(sessions["bridge"].get("dualsim/worker/mujoco/w1/eval", timeout=3))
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
    config = json.loads((secure / "console.json5").read_text())
    no_cert = json.loads(json.dumps(config))
    tls = no_cert["transport"]["link"]["tls"]
    del tls["connect_certificate"], tls["connect_private_key"]
    tls["enable_mtls"] = False
    other = tmp_path / "other"
    write_profile(other, "secure", endpoint.replace("tcp/", "tls/"), [])
    foreign = json.loads((other / "console.json5").read_text())
    foreign["transport"]["link"]["tls"]["root_ca_certificate"] = str(secure / "ca.pem")
    for name, c in (("no certificate", no_cert), ("another CA's certificate", foreign)):
        path = tmp_path / f"{name}.json5"
        path.write_text(json.dumps(c))
        with pytest.raises(zenoh.ZError):
            zenoh.open(zenoh.Config.from_file(str(path)))
        fault_table.append({"fault": f"client with {name} (secure profile)", "survived": True})


def test_lab_profile_refuses_a_wrong_password(tmp_path, endpoint, make_router, fault_table):
    tls = endpoint.replace("tcp/", "tls/")
    directory = tmp_path / "lab"
    write_profile(directory, "lab", tls, [])
    make_router(directory, tls).start()
    role_session(directory, "console").close()  # the right password gets in
    config = json.loads((directory / "console.json5").read_text())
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
            "--config",
            str(run_file),
            "--zenoh-config",
            str(secure / "evolver.json5"),
            "--local-workers",
            "2",
            "--worker-zenoh-config",
            str(secure / "worker.json5"),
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
