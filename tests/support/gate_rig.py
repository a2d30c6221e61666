"""The real gate of a run without its evolution, for the red-team tests: a real SQLite
store holding one candidate validated at 0.25 and 0.5 (a gentle motion near StandInit, so
no bridge refuses it for its joint speeds), the gate's verbs and ticket checks on Zenoh
(:class:`evolver.gate.api.GateAPI`) and its outcome listener, all on a session the test
gives. Tickets are signed with the key the test gives (its bridge's)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import zenoh

from evolver.gate.api import GateAPI
from evolver.gate.outcome_listener import OutcomeListener
from evolver.gate.service import Gate
from evolver.store import RunStore
from models.gate.speeds import SpeedVerdict
from models.gate.tickets import Ticket
from models.motion import genome
from models.motion.keyframes import Motion
from models.robot.joints import JOINT_NAMES, STAND_INIT
from models.runconfig import RunConfig
from models.vocab import Verdict
from models.wire.candidates import ApproveRequest

RUN_ID = "redteam"
SPEED, FASTER = 0.25, 0.5
#: 0.6 s of motion time (2.4 s at 0.25), watched 0.2 s after: what every ticket names; the
#: ramp's second step opens after a transfer at the first.
EPISODE_S, SETTLE_S = 0.6, 0.2
RUN_FILE = {
    "sim": {"episode_s": EPISODE_S},
    "gate": {
        "speeds": [SPEED, FASTER],
        "ramp": [SPEED, FASTER],
        "settle_s": SETTLE_S,
        "max_speed": FASTER,
    },
}


def gentle_motion() -> Motion:
    """StandInit with the arms lowered a little, keyframes 1.6 s apart."""
    k = STAND_INIT.copy()
    for name in ("LShoulderPitch", "RShoulderPitch"):
        k[JOINT_NAMES.index(name)] += 0.2
    return Motion(np.array([k, STAND_INIT, k, STAND_INIT]), np.full(4, 1.6))


class GateRig:
    def __init__(self, db: Path, session: zenoh.Session, key: bytes) -> None:
        config = RunConfig.from_dict(RUN_FILE)
        self.store = RunStore(db)
        self.store.create_run(RUN_ID, config.to_file_dict(), config.config_id(), {}, "rig")
        self.gate = Gate(self.store, config, RUN_ID, key, {})
        coded = genome.to_hex(genome.encode(gentle_motion(), config.genome))
        self.motion = self.gate.motion_of(coded)
        self.cid = f"c0001-{self.motion.content_hash()[:8]}"
        c = self.gate.candidates
        c.add(self.cid, coded, self.motion.content_hash(), 1, 900.0)
        c.transition(self.cid, "validating", "the rig", "rig")
        for speed in (SPEED, FASTER):
            c.put_speed(self.cid, SpeedVerdict(speed, Verdict.VALIDATED, "the rig", 500.0, 0.0))
        c.transition(self.cid, "validated", "the rig", "rig", verdict="validated")
        self.api = GateAPI(session, RUN_ID, self.gate)
        self.outcomes = OutcomeListener(session, self.gate)

    def approve(self, robot: str, speed: float = SPEED) -> Ticket:
        """A ticket from the gate, as an approval over Zenoh gets it."""
        ticket, motion, _ = self.gate.approve(ApproveRequest(self.cid, "mock", speed, "ada", robot))
        assert motion.content_hash() == self.motion.content_hash()
        return ticket

    def state(self) -> str:
        c = self.gate.candidates.get(self.cid)
        assert c is not None
        return c.state

    def close(self) -> None:
        self.outcomes.close()
        self.api.close()
        self.gate.close()
        self.store.close()

    def __enter__(self) -> GateRig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
