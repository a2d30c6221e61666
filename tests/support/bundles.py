"""A deployment made with ``dualsim-pki`` as the README makes it: a CA folder that stays
put and one folder per machine, for the red-team files of findings 2 and 3.

``machine(name)`` is what the machine running identity ``name`` (``worker``,
``bridge.robot-a``, ``console.alice``, ...) holds: its bundle. When ``dualsim-pki``
has no ``issue`` (the code before issue 27), it is what that README handed every
machine instead, the one shared folder with each role's config in it, so the same
attacks show what that let through.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import zenoh

BIN = Path(sys.executable).parent


class Bundles:
    def __init__(self, root: Path, router: str, profile: str = "secure") -> None:
        """A CA in ``root/ca`` for clients that connect to ``router`` (a tls endpoint)."""
        self.root, self.ca = root, root / "ca"
        self._pki("init", str(self.ca), "--router", router, "--profile", profile)
        self.bundled = "issue" in self._pki("--help").stdout

    def _pki(self, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [str(BIN / "dualsim-pki"), *args], capture_output=True, text=True, check=True
        )

    def issue(self, name: str) -> Path:
        """The folder of the machine that runs ``name``, with ``zenoh.json5`` in it."""
        folder = self.root / name
        role, _, rest = name.partition(".")
        if self.bundled:
            flag = {"bridge": ["--robot", rest], "console": ["--operator", rest]}.get(role, [])
            self._pki("issue", str(self.ca), role, *flag, "--out", str(folder))
        else:
            shutil.copytree(self.ca, folder)
            shutil.copy(folder / f"{role}.json5", folder / "zenoh.json5")
        return folder

    def config(self, name: str) -> Path:
        return self.root / name / "zenoh.json5"

    def session(self, name: str) -> zenoh.Session:
        return zenoh.open(zenoh.Config.from_file(str(self.config(name))))
