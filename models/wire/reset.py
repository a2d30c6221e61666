"""The explicit reset of a latched e-stop, on ``dualsim/robot/<name>/reset`` (a query).

An e-stop latches (ISO 13850, IEC 60204-1): the bridge refuses every execution and
posture command until a console sends ``estop_reset`` ``{"operator"}``. The reset only
releases the latch; it starts nothing and moves nothing. It is answered with
``reset_done`` ``{"robot", "was": the released e-stop's reason ("": none was latched)}``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from models.wire.codec import pack, unpack
from models.wire.robot_protocol import MAX_REASON


@dataclass(frozen=True)
class EstopReset:
    operator: str = ""

    def encode(self) -> bytes:
        return pack("estop_reset", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> EstopReset:
        return cls(unpack(payload, "estop_reset").str("operator", 200))


@dataclass(frozen=True)
class ResetDone:
    robot: str
    #: The reason of the e-stop the reset released ("": none was latched).
    was: str

    def encode(self) -> bytes:
        return pack("reset_done", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> ResetDone:
        f = unpack(payload, "reset_done")
        return cls(f.str("robot", 200), f.str("was", MAX_REASON))
