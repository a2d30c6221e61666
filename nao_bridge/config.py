"""What a bridge is told at start: its robot, its limits and how it plays (the command
line's flags, :mod:`nao_bridge.cli`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from nao_bridge.health import HealthLimits
from nao_bridge.player import PlayConfig


@dataclass(frozen=True)
class BridgeConfig:
    robot: str
    target: str
    key: bytes = field(repr=False)
    nonces: Path | None
    #: Where the execution under way is kept (see nao_bridge.journal); None: nowhere.
    journal: Path | None = None
    max_speed: float = 0.5
    #: Fraction of the NAO's joint speed limits a motion may reach at its speed factor.
    joint_speed_fraction: float = 1.0
    heartbeat_timeout_s: float = 1.0
    state_hz: float = 100.0
    #: The longest motion time a ticket may play (the ticket names what it plays).
    max_episode_s: float = 5.0
    fall_tilt_deg: float = 45.0
    min_stiffness: float = 0.5
    #: Fastest posture command (fraction of the joints' maximum speed).
    posture_max_speed: float = 0.5
    play: PlayConfig = field(default_factory=PlayConfig)
    health: HealthLimits = field(default_factory=HealthLimits)
    #: Where the falls the bridge saw are kept (see nao_bridge.health); None: in memory.
    falls: Path | None = None
    #: Where final outcomes wait for the evolver's acknowledgement; None: in memory.
    outbox: Path | None = None
    #: Where a latched e-stop is kept (see nao_bridge.latch); None: in memory.
    latch: Path | None = None
