"""How `dualsim-lab repertoire` prints a run's repertoire (the archive itself:
:mod:`evolver.search.repertoire`)."""

from __future__ import annotations

from evolver.search.repertoire import Repertoire
from models.repertoire.descriptors import AXES


def format_repertoire(rep: Repertoire, top: int) -> str:
    names = ", ".join(f"{a.name} ({a.unit}, {a.low:g}..{a.high:g}, {a.cells})" for a in AXES)
    lines = [
        f"axes: {names}",
        f"{rep.offered} genomes offered, {len(rep.elites)} elites in {rep.cells} cells: "
        f"coverage {rep.coverage:.1%}, QD-score {rep.qd_score:.0f}",
    ]
    if rep.elites:
        lines.append(f"{'fitness':>8}  {'direction':>9}  {'lean':>5}  {'margin':>7}  cell")
        for e in rep.elites[:top]:
            d, lean, margin = e.descriptor
            lines.append(f"{e.fitness:8.1f}  {d:9.1f}  {lean:5.1f}  {margin:7.3f}  {e.cell}")
        if len(rep.elites) > top:
            lines.append(f"... and {len(rep.elites) - top} more (--top N, or --json for all)")
    return "\n".join(lines)
