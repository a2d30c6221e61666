"""The repertoire a run's evaluations make: every genome the primary engine played in
all of the run's worlds, offered to a grid archive (pyribs) at its descriptor (from its
play in the nominal world, :mod:`models.repertoire.descriptors`) with its fitness as the
GA scored it (the mean or the worst over the worlds). No play is added: it is a function
of the store, so a resumed run's repertoire is the uninterrupted run's."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from evolver.search.evolution import NOMINAL, playback_settings_id
from evolver.store import RunStore
from models.errors import InputError
from models.repertoire.descriptors import AXES, descriptor
from models.runconfig import RunConfig
from models.task.episode import Episode


@dataclass(frozen=True)
class Offer:
    """A genome as the archive sees it."""

    genome: str
    fitness: float
    descriptor: tuple[float, ...]


@dataclass(frozen=True)
class Elite:
    genome: str
    fitness: float
    descriptor: tuple[float, ...]
    cell: tuple[int, ...]


@dataclass(frozen=True)
class Repertoire:
    #: Best first.
    elites: tuple[Elite, ...]
    offered: int
    cells: int

    @property
    def coverage(self) -> float:
        return len(self.elites) / self.cells

    @property
    def qd_score(self) -> float:
        """The sum of the elites' fitness (fitness is never negative: no offset)."""
        return float(sum(e.fitness for e in self.elites))

    def to_dict(self) -> dict[str, Any]:
        return {
            "axes": [asdict(a) for a in AXES],
            "offered": self.offered,
            "cells": self.cells,
            "coverage": self.coverage,
            "qd_score": self.qd_score,
            "elites": [asdict(e) for e in self.elites],
        }


def build(offers: Sequence[Offer]) -> Repertoire:
    """The best offer of each cell (the first of equals, in the order given)."""
    # imported here: pyribs takes seconds to import, which only this needs
    from evolver.search.map_elites import grid_archive

    archive = grid_archive(solution_dim=1)
    if offers:
        archive.add(
            solution=np.arange(len(offers), dtype=float)[:, None],
            objective=np.array([o.fitness for o in offers]),
            measures=np.array([o.descriptor for o in offers]),
        )
    data = archive.data(["solution", "index"])
    elites = [
        Elite(
            offers[int(s[0])].genome,
            offers[int(s[0])].fitness,
            offers[int(s[0])].descriptor,
            tuple(int(c) for c in archive.int_to_grid_index([i])[0]),
        )
        for s, i in zip(data["solution"], data["index"], strict=True)
    ]
    elites.sort(key=lambda e: (-e.fitness, e.cell))
    return Repertoire(tuple(elites), len(offers), int(archive.cells))


def _evolution_plays(store: RunStore) -> tuple[RunConfig, dict[str, dict[str, Episode]]]:
    """The run's config, and each genome's plays by the primary engine per world of the
    run, in the order the genomes were first stored."""
    record = store.run()
    if record is None:
        raise InputError("the store holds no run")
    config = RunConfig.from_dict(record.config)
    worlds = {s.scenario_id() for s in config.evolution_scenarios()}
    plays: dict[str, dict[str, Episode]] = defaultdict(dict)
    for genome_hex, scenario_id, episode in store.episodes_of(
        config.engine, playback_settings_id(config)
    ):
        if scenario_id in worlds:
            plays[genome_hex][scenario_id] = episode
    return config, plays


def offers_of(store: RunStore) -> list[Offer]:
    """Every genome evolution played in all of its worlds, in the order it was stored."""
    config, plays = _evolution_plays(store)
    worlds = [s.scenario_id() for s in config.evolution_scenarios()]
    nominal = NOMINAL.scenario_id()
    offers = []
    for genome_hex, by_world in plays.items():  # dicts keep the order of first storing
        if len(by_world) < len(worlds) or nominal not in by_world:
            continue
        place = descriptor(by_world[nominal])
        if place is None:
            continue
        scores = [by_world[w].fitness for w in worlds]
        fitness = min(scores) if config.world_fitness == "min" else float(np.mean(scores))
        offers.append(Offer(genome_hex, float(fitness), place))
    return offers


def descriptors_of(store: RunStore) -> dict[str, tuple[float, float, float]]:
    """Each genome's descriptor, from its play in the nominal world (genomes without one,
    or whose play has no path, are not there)."""
    nominal = NOMINAL.scenario_id()
    _, plays = _evolution_plays(store)
    places = {g: descriptor(w[nominal]) for g, w in plays.items() if nominal in w}
    return {g: place for g, place in places.items() if place is not None}
