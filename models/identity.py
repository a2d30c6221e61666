"""Who a certificate (or, in the ``lab`` profile, a login) speaks for: a role, and for a
bridge its robot, for a console its operator (``dualsim-pki`` issues them, the router's
access control admits them, a console and a bridge check their own at start).

The name is the certificate's common name and the login's user name, and the router's
access control matches it: ``router``, ``evolver``, ``worker``, ``bridge.<robot>``,
``console.<operator>``. A robot's name is one Zenoh key chunk (it is in the robot's
keys); roles hold no dot, so the first dot ends the role.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from models.errors import InputError

ROLES = ("router", "evolver", "worker", "bridge", "console")
#: A robot's or an operator's name: a key chunk that is also a plain file name.
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


@dataclass(frozen=True)
class Identity:
    role: str
    robot: str = ""
    operator: str = ""

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise InputError(f"role must be one of {', '.join(ROLES)}, got {self.role!r}")
        for what, value, owner in (
            ("robot", self.robot, "bridge"),
            ("operator", self.operator, "console"),
        ):
            if self.role == owner and not _NAME.fullmatch(value):
                raise InputError(
                    f"a {owner} needs a --{what} name (letters, digits, '_', '.', '-'), "
                    f"got {value!r}"
                )
            if value and self.role != owner:
                raise InputError(f"--{what} goes with the {owner} role, not {self.role}")

    @property
    def name(self) -> str:
        """The certificate's common name and the lab login's user name."""
        return ".".join(x for x in (self.role, self.robot, self.operator) if x)

    @classmethod
    def parse(cls, name: str) -> Identity:
        role, _, rest = name.partition(".")
        if role == "bridge":
            return cls(role, robot=rest)
        if role == "console":
            return cls(role, operator=rest)
        if rest:
            raise InputError(f"{name!r}: the {role} role takes no robot or operator")
        return cls(role)
