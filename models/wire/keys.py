"""Every Zenoh key expression of dualsim, each declared once with a builder and a parser.

The key space is a public interface (README, "Zenoh keys"); nothing else in the
project spells a key.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from models.errors import InputError

ROOT = "dualsim"
_CHUNK = re.compile(r"[A-Za-z0-9_.\-]+")
_FIELD = re.compile(r"\{(\w+)\}")


@dataclass(frozen=True)
class KeyFormat:
    """A key pattern like ``dualsim/run/{run}/progress``; each field is one chunk."""

    pattern: str

    @property
    def fields(self) -> tuple[str, ...]:
        return tuple(_FIELD.findall(self.pattern))

    def build(self, **values: str) -> str:
        if set(values) != set(self.fields):
            raise InputError(
                f"key {self.pattern} needs {', '.join(self.fields)}, got {sorted(values)}"
            )
        for name, value in values.items():
            if not isinstance(value, str) or not _CHUNK.fullmatch(value):
                raise InputError(
                    f"key field {name}={value!r} must be letters, digits, '_', '-' or '.'"
                )
        return self.pattern.format(**values)

    def wildcard(self, **values: str) -> str:
        """The key expression matching every key of this format with the given fields fixed."""
        filled = {f: values.get(f, "*") for f in self.fields}
        for name, value in values.items():
            if name not in filled:
                raise InputError(f"key {self.pattern} has no field {name!r}")
            if not isinstance(value, str) or not _CHUNK.fullmatch(value):
                raise InputError(f"key field {name}={value!r} is not a single chunk")
        return self.pattern.format(**filled)

    def parse(self, key: str) -> dict[str, str]:
        parts = _FIELD.split(self.pattern)  # literal, field, literal, ...
        chunk = _CHUNK.pattern
        regex = "".join(f"(?P<{p}>{chunk})" if i % 2 else re.escape(p) for i, p in enumerate(parts))
        match = re.fullmatch(regex, str(key))
        if match is None:
            raise InputError(f"{key!r} is not a key of the form {self.pattern}")
        return match.groupdict()


RUN_PROGRESS = KeyFormat(f"{ROOT}/run/{{run}}/progress")
RUN_STATUS = KeyFormat(f"{ROOT}/run/{{run}}/status")
RUN_CANDIDATE = KeyFormat(f"{ROOT}/run/{{run}}/candidates/{{candidate}}")
RUN_GATE = KeyFormat(f"{ROOT}/run/{{run}}/gate/{{verb}}")
#: The evolver's queryable a bridge asks whether a ticket of the run still stands.
RUN_TICKET = KeyFormat(f"{ROOT}/run/{{run}}/ticket")
#: A worker's presence and its queryable, under the pool it serves (models.vocab.WorkerRole).
WORKER_TOKEN = KeyFormat(f"{ROOT}/worker/{{role}}/{{engine}}/{{worker}}")
WORKER_EVAL = KeyFormat(f"{ROOT}/worker/{{role}}/{{engine}}/{{worker}}/eval")
ROBOT_STATE = KeyFormat(f"{ROOT}/robot/{{robot}}/state")
ROBOT_EXECUTE = KeyFormat(f"{ROOT}/robot/{{robot}}/execute")
ROBOT_OUTCOME = KeyFormat(f"{ROOT}/robot/{{robot}}/outcome/{{execution}}")
#: The evolver's acknowledgement that it stored an execution's final outcome.
ROBOT_OUTCOME_ACK = KeyFormat(f"{ROOT}/robot/{{robot}}/outcome-ack/{{execution}}")
ROBOT_ESTOP = KeyFormat(f"{ROOT}/robot/{{robot}}/estop")
ROBOT_HEARTBEAT = KeyFormat(f"{ROOT}/robot/{{robot}}/heartbeat")
ROBOT_POSTURE = KeyFormat(f"{ROOT}/robot/{{robot}}/posture")
#: A console's explicit reset of a latched e-stop (a query; it moves nothing).
ROBOT_RESET = KeyFormat(f"{ROOT}/robot/{{robot}}/reset")
ROBOT_TOKEN = KeyFormat(f"{ROOT}/robot/{{robot}}")

ALL_KEYS = (
    RUN_PROGRESS,
    RUN_STATUS,
    RUN_CANDIDATE,
    RUN_GATE,
    RUN_TICKET,
    WORKER_TOKEN,
    WORKER_EVAL,
    ROBOT_STATE,
    ROBOT_EXECUTE,
    ROBOT_OUTCOME,
    ROBOT_OUTCOME_ACK,
    ROBOT_ESTOP,
    ROBOT_HEARTBEAT,
    ROBOT_POSTURE,
    ROBOT_RESET,
    ROBOT_TOKEN,
)
