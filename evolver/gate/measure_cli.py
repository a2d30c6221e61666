"""``dualsim-gate measure``: how far the ball went in one of a robot's plays, measured by
hand (a NAO measures none), for a script or a lab without the console. It goes to the
running evolver on ``gate/measure`` when one answers, so the evolver stays the store's
one writer; with none answering it writes the store, holding its owner lock."""

from __future__ import annotations

import argparse
import json
import logging

import zenoh

from evolver.gate.adaptation import measure
from evolver.gate.offline import owned, worker_session
from evolver.gate.service import Gate
from models.errors import InputError
from models.wire.evaluation import decode_error
from models.wire.keys import RUN_GATE
from models.wire.suggestion import MEASURE_VERB, Measurement

log = logging.getLogger("gate")


def _ask_evolver(session: zenoh.Session, run_id: str, told: Measurement) -> Measurement | None:
    """The evolver's answer (None if none answers); InputError with its refusal."""
    key = RUN_GATE.build(run=run_id, verb=MEASURE_VERB)
    for reply in session.get(key, payload=told.encode(), timeout=3.0):
        if reply.ok is not None:
            return Measurement.decode(reply.ok.payload.to_bytes())
        raise InputError(f"refused: {decode_error(reply.result.payload.to_bytes())}")
    return None


def measure_command(args: argparse.Namespace, gate: Gate) -> int:
    told = Measurement(args.robot, args.execution, args.ball, args.operator)
    with worker_session(args, log, f"dualsim-gate {MEASURE_VERB}") as (session, _):
        stored = _ask_evolver(session, gate.run_id, told)
    if stored is None:
        with owned(args.db, f"no evolver answered {MEASURE_VERB} for run {gate.run_id}"):
            log.info("no evolver answers for run %s; writing %s", gate.run_id, args.db)
            stored = measure(gate, told)
    print(json.dumps(stored.__dict__))
    return 0
