"""The e-stop key: a put or a query with any payload (a malformed one too) stops the robot;
a query is answered once the robot has been told to stop."""

from __future__ import annotations

from collections.abc import Callable

import zenoh

from models.wire.codec import MessageError
from models.wire.robot_protocol import Estop, EstopAck

Stop = Callable[[str, Callable[[EstopAck], None] | None], None]


class EstopKey:
    """Zenoh callbacks for ``.../estop`` that call ``stop(reason, answer)``."""

    def __init__(self, stop: Stop, complain: Callable[[str, str], None]) -> None:
        self._stop, self._complain = stop, complain

    def reason(self, payload: bytes | None) -> str:
        try:
            stop = Estop.decode(payload)
        except MessageError as exc:
            self._complain("estop", f"malformed e-stop, stopping all the same: {exc}")
            return "malformed e-stop message"
        return f"{stop.operator or 'someone'}: {stop.reason or 'no reason given'}"

    def on_sample(self, sample: zenoh.Sample) -> None:
        self._stop(self.reason(sample.payload.to_bytes()), None)

    def on_query(self, query: zenoh.Query) -> None:
        def answer(ack: EstopAck) -> None:
            try:
                query.reply(query.key_expr, ack.encode())
            finally:
                query.drop()

        payload = query.payload.to_bytes() if query.payload is not None else None
        self._stop(self.reason(payload), answer)
