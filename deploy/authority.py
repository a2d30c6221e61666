"""The lab's certificate authority folder, and the bundles it issues, one per machine.

The folder (``dualsim-pki init``) holds the CA's key and certificate, the deployment's
profile and router endpoint, and the list of identities issued so far (with the
``lab`` profile's passwords): it stays on the machine that made it. A bundle
(``dualsim-pki issue``) holds one identity's key and certificate, the CA's
certificate and that identity's Zenoh config, and nothing else: never the CA's key,
never another role's key. The router's bundle also holds its access control, made
from every identity issued before it, so a new robot or operator is admitted once the
router's bundle is issued again and the router restarted.
"""

from __future__ import annotations

import json
import secrets
import shutil
from dataclasses import dataclass
from pathlib import Path

from deploy.pki import Issued, create_ca, issue, write_private
from deploy.profiles import client_config, router_config
from models.errors import InputError
from models.identity import Identity

_SETTINGS = "deployment.json"
_ISSUED = "issued.json"


@dataclass(frozen=True)
class Authority:
    directory: Path
    profile: str
    router: str
    hosts: tuple[str, ...]

    @property
    def ca(self) -> Issued:
        return Issued(self.directory / "ca.pem", self.directory / "ca-key.pem")

    @classmethod
    def create(cls, directory: Path, profile: str, router: str, hosts: list[str]) -> Authority:
        """A new CA in ``directory`` for clients that connect to ``router``
        (e.g. ``tls/lab-pc:7447``)."""
        if profile not in ("lab", "secure"):
            raise InputError(f"profile must be lab or secure, got {profile!r}")
        if (directory / "ca-key.pem").exists():
            raise InputError(f"{directory} already holds a CA; use another directory")
        host = router.split("/", 1)[-1].rsplit(":", 1)[0]
        authority = cls(directory, profile, router, tuple(dict.fromkeys([host, *hosts])))
        create_ca(directory)
        settings = {"profile": profile, "router": router, "hosts": list(authority.hosts)}
        write_private(directory / _SETTINGS, json.dumps(settings, indent=2).encode())
        write_private(directory / _ISSUED, b"{}")
        return authority

    @classmethod
    def open(cls, directory: Path) -> Authority:
        try:
            s = json.loads((directory / _SETTINGS).read_text())
        except (OSError, ValueError):
            raise InputError(f"{directory} holds no CA made by dualsim-pki init") from None
        return cls(directory, s["profile"], s["router"], tuple(s["hosts"]))

    def issued(self) -> dict[str, str]:
        """Every identity's name issued so far, with its lab password ("" when secure)."""
        return dict(json.loads((self.directory / _ISSUED).read_text()))

    def admitted(self) -> list[Identity]:
        return [Identity.parse(n) for n in self.issued() if n != "router"]

    def issue(self, who: Identity, bundle: Path) -> list[Path]:
        """Write ``who``'s bundle into the new folder ``bundle``; the files written."""
        if bundle.exists():
            raise InputError(f"{bundle} exists; a bundle goes into a new folder")
        issued = self.issued()
        if who.name not in issued:  # a second bundle of one name logs in with the same password
            issued[who.name] = secrets.token_urlsafe(18) if self.profile == "lab" else ""
        password = issued[who.name]
        bundle.mkdir(mode=0o700, parents=True)
        cert = issue(self.ca, bundle, who.name, list(self.hosts))
        shutil.copyfile(self.ca.certificate, bundle / "ca.pem")
        written = [bundle / "ca.pem", cert.certificate, cert.key]
        if who.role == "router":
            port = self.router.rsplit(":", 1)[-1]
            config = router_config(self.profile, bundle, [f"tls/0.0.0.0:{port}"], self.admitted())
            if self.profile == "lab":
                users = "".join(f"{n}:{p}\n" for n, p in issued.items() if n != "router")
                write_private(bundle / "users.txt", users.encode())
                written.append(bundle / "users.txt")
        else:
            config = client_config(self.profile, who, bundle, [self.router], password)
        write_private(bundle / "zenoh.json5", (json.dumps(config, indent=2) + "\n").encode())
        write_private(self.directory / _ISSUED, json.dumps(issued, indent=2).encode())
        return [*written, bundle / "zenoh.json5"]


def write_deployment(
    directory: Path,
    profile: str,
    router: str,
    hosts: list[str],
    robots: tuple[str, ...] = ("nao",),
    operators: tuple[str, ...] = ("operator",),
) -> dict[str, Path]:
    """A CA in ``directory/ca`` and a bundle per identity in ``directory/<name>`` (the
    router's last), for trying a deployment on one machine: name -> the bundle's config."""
    authority = Authority.create(directory / "ca", profile, router, hosts)
    who = [
        Identity("evolver"),
        Identity("worker"),
        *(Identity("bridge", robot=r) for r in robots),
        *(Identity("console", operator=o) for o in operators),
        Identity("router"),
    ]
    for w in who:
        authority.issue(w, directory / w.name)
    return {w.name: directory / w.name / "zenoh.json5" for w in who}
