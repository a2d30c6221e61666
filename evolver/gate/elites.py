"""The repertoire's elites as candidates: each elite at or above the gate's threshold
(best first, at most ``[gate] elites``) joins the gate as a generation's best does, under
an id of its own ("e", the generation it first appeared in, its motion), and is validated
per speed like any candidate. So the robot's plays choose among diverse validated kicks,
not only the generations' bests. The evolver offers them when evolution has ended (the
archive is then final); ``dualsim-lab elites`` does the same in a copy of a finished store.
"""

from __future__ import annotations

from collections.abc import Sequence

from evolver.gate.tables import GateStore
from evolver.search.repertoire import Elite, build, offers_of
from evolver.store import RunStore
from models.motion import genome
from models.runconfig import RunConfig

#: An elite's candidate id begins so (a generation's best's begins with "c").
ELITE_PREFIX = "e"


def first_generations(store: RunStore) -> dict[str, int]:
    """The generation each genome was first in the population of (from the scored
    checkpoints, read at once)."""
    first: dict[str, int] = {}
    for generation, (population, _) in enumerate(store.scored_checkpoints()):
        for bits in population:
            first.setdefault(genome.to_hex(bits), generation)
    return first


def chosen(elites: Sequence[Elite], threshold: float, top: int) -> tuple[list[Elite], int]:
    """The best ``top`` elites that reach the threshold (best first), and how many
    elites were below it."""
    reaching = [e for e in elites if e.fitness >= threshold]
    return reaching[:top], len(elites) - len(reaching)


def elites_to_offer(store: RunStore, config: RunConfig, top: int) -> tuple[list[Elite], int]:
    """The store's repertoire's elites :func:`chosen` under the run's threshold."""
    return chosen(build(offers_of(store)).elites, config.gate.threshold, top)


def add_elites(
    store: RunStore, gate: GateStore, config: RunConfig, picked: Sequence[Elite]
) -> list[str]:
    """Each elite in ``picked`` as a candidate waiting for validation; the ids added (an
    elite whose genome already is a candidate, a generation's best or an elite offered
    before, is left as it is)."""
    generations = first_generations(store)
    added = []
    for e in picked:
        motion_hash = genome.decode(genome.from_hex(e.genome), config.genome).content_hash()
        generation = generations.get(e.genome, 0)
        cid = f"{ELITE_PREFIX}{generation:04d}-{motion_hash[:8]}"
        cause = f"elite of cell {e.cell} of the repertoire"
        if gate.add(cid, e.genome, motion_hash, generation, e.fitness, cause):
            added.append(cid)
    return added
