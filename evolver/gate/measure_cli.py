"""``dualsim-gate measure``: how far the ball went in one of a robot's plays, measured by
hand (a NAO measures none), for a script or a lab without the console. It goes to the
running evolver on ``gate/measure`` when one answers, so the evolver stays the store's
one writer; with none answering it writes the store, holding its owner lock."""

from __future__ import annotations

import argparse
import json
import logging
from dataclasses import asdict

from evolver.gate.adaptation import measure
from evolver.gate.offline import ask_evolver, owned, worker_session
from evolver.gate.service import Gate
from models.errors import InputError
from models.wire.suggestion import MEASURE_VERB, Measurement

log = logging.getLogger("gate")


def measure_command(args: argparse.Namespace, gate: Gate) -> int:
    told = Measurement(args.robot, args.execution, args.ball, args.operator)
    with worker_session(args, log, f"dualsim-gate {MEASURE_VERB}") as (session, _):
        answer = ask_evolver(session, gate.run_id, MEASURE_VERB, told.encode(), Measurement.decode)
    if answer is None:
        with owned(args.db, f"no evolver answered {MEASURE_VERB} for run {gate.run_id}"):
            log.info("no evolver answers for run %s; writing %s", gate.run_id, args.db)
            answer = True, measure(gate, told)
    _, stored = answer
    if not isinstance(stored, Measurement):  # the evolver's refusal
        raise InputError(f"refused: {stored}")
    print(json.dumps(asdict(stored)))
    return 0
