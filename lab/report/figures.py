"""The run's figures (matplotlib, headless): fitness per generation as in the paper's
Fig. 2, and the joint restriction of each generation's best genome."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from models.motion import genome


def _caption(runs: list[dict[str, Any]]) -> str:
    first = runs[0]
    s = first["settings"]
    engine = s["engine"]
    step = f"{s['timestep'] * 1000:g} ms, {s['solver_iterations']} solver iterations"
    ids = ", ".join(r["run"] for r in runs)
    population = first["config"]["population"]
    return f"{ids}\n{engine}, {step}, T = {s['episode_s']:g} s, population {population}"


def fitness_figure(runs: list[dict[str, Any]], path: Path) -> None:
    """Max and mean fitness per generation; with several runs, their average and the band
    between the lowest and highest run."""
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    n = min(len(r["generations"]) for r in runs)
    gens = np.arange(1, n + 1)
    for key, colour, label in (("best", "tab:red", "max"), ("mean", "tab:blue", "mean")):
        values = np.array([[g[key] for g in r["generations"][:n]] for r in runs])
        ax.plot(
            gens,
            values.mean(axis=0),
            color=colour,
            label=f"{label} fitness" + (f" (average of {len(runs)} runs)" if len(runs) > 1 else ""),
        )
        if len(runs) > 1:
            ax.fill_between(
                gens,
                values.min(axis=0),
                values.max(axis=0),
                color=colour,
                alpha=0.2,
                label=f"{label}: range over runs",
            )
    ax.axhline(500, color="grey", lw=0.8, ls=":", label="standing still for 5 s (500)")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness (100 t, or (1 + d) 100 t; t in s, d in m)")
    ax.set_title(_caption(runs), fontsize=8)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def restriction_figure(runs: list[dict[str, Any]], path: Path) -> None:
    """The four restriction values r_k of each generation's best genome and their mean
    (the paper: 2.41 at generation 1, at most 3.91 at 124, about 3 at 500)."""
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    for run in runs:
        values = np.array(
            [
                genome.restriction_values(genome.from_hex(g["best_genome"]))
                for g in run["generations"]
            ]
        )
        gens = np.arange(1, len(values) + 1)
        if len(runs) == 1:
            for k in range(values.shape[1]):
                ax.plot(gens, values[:, k], lw=0.8, alpha=0.6, label=f"keyframe {k + 1}")
        ax.plot(
            gens,
            values.mean(axis=1),
            color="black",
            lw=2,
            label="mean" + (f" ({run['run']})" if len(runs) > 1 else ""),
        )
    ax.set_xlabel("generation")
    ax.set_ylabel("joint restriction r (0 = full joint range, 15 = 1/16 of it)")
    ax.set_ylim(-0.5, 15.5)
    ax.set_title(_caption(runs), fontsize=8)
    ax.legend(fontsize=8, ncol=3)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
