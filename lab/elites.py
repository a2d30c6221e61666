"""The repertoire's elites judged by the run's own gate, in a copy of its store: each
elite that reaches the gate's threshold becomes a candidate there (as a generation's best
does in the run) and is validated per speed, so a study and the adaptation study can
play a pool of diverse validated kicks, not only the generations' bests. The copy is a
run of its own id, so both can be served at once; the original store is only read."""

from __future__ import annotations

import secrets
from dataclasses import dataclass
from pathlib import Path

from evolver.gate.elites import add_elites, elites_to_offer
from evolver.gate.tables import GateStore
from evolver.store import RunStore
from lab.rejudge import finished_run
from models.errors import InputError
from models.runconfig import RunConfig
from models.wire.keys import RUN_PROGRESS


@dataclass(frozen=True)
class Copied:
    """What the copy holds: its run id, the elites added as candidates (ids), and how
    many elites were left out (already candidates, or below the threshold)."""

    run_id: str
    added: tuple[str, ...]
    already: int
    below: int


def copy_with_elites(source: RunStore, into: Path, top: int, actor: str) -> Copied:
    """Copy ``source`` to ``into`` and add its best ``top`` elites as candidates waiting
    for validation: a copy that stops at any point after this is finished by a served
    resume of it."""
    record = finished_run(
        source, "judge its elites when its evolution has ended (its repertoire still grows)"
    )
    config = RunConfig.from_dict(record.config)
    picked, below = elites_to_offer(source, config, top)
    if not picked:
        raise InputError(
            f"run {record.id} has no elite at or above the gate's threshold "
            f"({config.gate.threshold:g})"
        )
    run_id = f"{record.id}-elites-{secrets.token_hex(2)}"
    RUN_PROGRESS.build(run=run_id)  # the id must be a valid key chunk
    source.copy_to(into)
    with RunStore(into) as copy:
        why = {"from": str(source.path), "elites": len(picked)}
        copy.replace_run(run_id, record.config, record.config_id, actor, why)
        added = add_elites(copy, GateStore(copy), config, picked)
    return Copied(run_id, tuple(added), len(picked) - len(added), below)
