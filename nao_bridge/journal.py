"""The execution under way, kept on disk while it runs.

A bridge killed mid-motion cannot report how the motion ended (the robot itself stops
when the fed-ahead motion runs out). The file it leaves behind lets the restarted
bridge publish that execution as aborted, or, if it was killed just after the end,
the final outcome it had made, so no execution goes without its outcome.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

from models.files import write_atomic
from models.vocab import ExecutionState
from models.wire.codec import MessageError
from models.wire.robot_protocol import Outcome
from models.wire.tracking import Summary
from nao_bridge.execution import Execution

log = logging.getLogger("bridge")


class Journal:
    def __init__(self, path: Path | None) -> None:
        self.path = path

    def begin(self, ex: Execution) -> None:
        if self.path is None:
            return
        record = {
            "execution": ex.id,
            "robot": ex.robot,
            "candidate": ex.candidate,
            "motion_hash": ex.motion_hash,
            "target": ex.target,
            "speed": ex.speed,
            "ticket": ex.ticket,
            "started": time.time(),
        }
        write_atomic(self.path, json.dumps(record))

    def finish(self, payload: bytes) -> None:
        """Keep the final outcome (an encoded :class:`Outcome`) until it is out: a bridge
        killed before :meth:`clear` reports it as it was, not as aborted."""
        if self.path is not None:
            record = self._record() | {"final": payload.hex()}
            write_atomic(self.path, json.dumps(record))

    def leftover(self) -> Outcome | None:
        """The execution a previous bridge left: its final outcome if it was made, else
        an aborted one; None if there is none (a broken record is dropped with a
        warning). Call :meth:`clear` once the outcome is out."""
        if self.path is None or not self.path.exists():
            return None
        record = self._record()
        try:
            if "final" in record:
                return Outcome.decode(bytes.fromhex(record["final"]))
            started = time.strftime("%H:%M:%S", time.localtime(float(record["started"])))
            return Outcome.decode(
                Outcome(
                    execution=str(record["execution"]),
                    robot=str(record["robot"]),
                    candidate=str(record["candidate"]),
                    motion_hash=str(record["motion_hash"]),
                    target=str(record["target"]),
                    speed=float(record["speed"]),
                    state=ExecutionState.ABORTED,
                    progress=0.0,
                    reason=f"the bridge stopped during this execution (started {started}); "
                    "reported when it restarted",
                    time=time.time(),
                    summary=Summary(),
                    ticket=str(record.get("ticket", "")),
                ).encode()
            )
        except (KeyError, TypeError, ValueError, OverflowError, OSError, MessageError) as exc:
            log.warning("%s: an unreadable execution record was dropped (%s)", self.path, exc)
            self.clear()
            return None

    def clear(self) -> None:
        if self.path is not None:
            self.path.unlink(missing_ok=True)

    def _record(self) -> dict:
        try:
            record = json.loads(self.path.read_text("utf-8")) if self.path else {}
        except (OSError, ValueError):
            return {}
        return record if isinstance(record, dict) else {}
