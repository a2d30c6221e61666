"""The repertoire's elites judged by the run's own gate, in a copy of its store: each
elite that reaches the gate's threshold becomes a candidate there (as a generation's best
does in the run) and is validated per speed, so a study and the adaptation study can
play a pool of diverse validated kicks, not only the generations' bests. The copy is a
run of its own id, so both can be served at once; the original store is only read."""

from __future__ import annotations

import secrets
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from evolver.gate.tables import GateStore
from evolver.store import RunStore
from lab.rejudge import finished_run
from lab.repertoire import Elite, build, offers_of
from models.errors import InputError
from models.motion import genome
from models.runconfig import RunConfig
from models.wire.keys import RUN_PROGRESS

#: An elite's candidate id begins so (a generation's best's begins with "c").
ELITE_PREFIX = "e"


@dataclass(frozen=True)
class Copied:
    """What the copy holds: its run id, the elites added as candidates (ids), and how
    many elites were left out (already candidates, or below the threshold)."""

    run_id: str
    added: tuple[str, ...]
    already: int
    below: int


def first_generations(store: RunStore) -> dict[str, int]:
    """The generation each genome was first in the population of (from the checkpoints)."""
    first: dict[str, int] = {}
    for stats in store.generations():
        population, _ = store.checkpoint_fitness(stats.generation)
        for bits in population:
            first.setdefault(genome.to_hex(bits), stats.generation)
    return first


def chosen(elites: Sequence[Elite], threshold: float, top: int) -> tuple[list[Elite], int]:
    """The best ``top`` elites that reach the threshold (best first), and how many
    elites were below it."""
    reaching = [e for e in elites if e.fitness >= threshold]
    return reaching[:top], len(elites) - len(reaching)


def copy_with_elites(source: RunStore, into: Path, top: int, actor: str) -> Copied:
    """Copy ``source`` to ``into`` and add its best ``top`` elites as candidates waiting
    for validation: a copy that stops at any point after this is finished by a served
    resume of it."""
    record = finished_run(
        source, "judge its elites when its evolution has ended (its repertoire still grows)"
    )
    config = RunConfig.from_dict(record.config)
    picked, below = chosen(build(offers_of(source)).elites, config.gate.threshold, top)
    if not picked:
        raise InputError(
            f"run {record.id} has no elite at or above the gate's threshold "
            f"({config.gate.threshold:g})"
        )
    generations = first_generations(source)
    run_id = f"{record.id}-elites-{secrets.token_hex(2)}"
    RUN_PROGRESS.build(run=run_id)  # the id must be a valid key chunk
    source.copy_to(into)
    added = []
    with RunStore(into) as copy:
        why = {"from": str(source.path), "elites": len(picked)}
        copy.replace_run(run_id, record.config, record.config_id, actor, why)
        gate = GateStore(copy)
        for e in picked:
            motion_hash = genome.decode(genome.from_hex(e.genome), config.genome).content_hash()
            generation = generations.get(e.genome, 0)
            cid = f"{ELITE_PREFIX}{generation:04d}-{motion_hash[:8]}"
            cause = f"elite of cell {e.cell} of the repertoire"
            if gate.add(cid, e.genome, motion_hash, generation, e.fitness, cause):
                added.append(cid)
    return Copied(run_id, tuple(added), len(picked) - len(added), below)
