"""What makes two kicks different in a way a robot or a floor can care about: the
behaviour descriptor of an episode, measured in the episode the primary engine played
(no extra simulation), and the grid of cells a repertoire keeps one kick in each of.

Three axes, chosen before any study of transfer (docs/design.md, "The repertoire"):

- **ball direction** (deg, left positive): where the kick sends the ball. A robot with
  one weak or hot leg, a foot worn on one side or a floor with a grain deflects or fails
  kicks of one side first; kicks of the other side, or straight ones, remain.
- **peak torso lean** (deg from vertical while upright): how far the motion takes the
  body from standing. Weaker, hotter or slacker servos, a softer or slipperier floor
  fail the kicks that lean far first; the little-leaning ones are what such a robot can
  still play safely.
- **least support margin** (m): how close the centre of mass came to leaving the
  feet's support (:mod:`models.task.path`). Mass and friction differences move the
  edge: kicks that keep a margin survive where a kick on the edge falls.

The ball's travel is not an axis: it is what the fitness rewards, so an axis of it would
only repeat the objective. Ranges cover what the primary engine's evolved populations
reach (the bounds are the grid's outer cells: a value outside lands in the edge cell).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from models.task.episode import Episode


@dataclass(frozen=True)
class Axis:
    name: str
    unit: str
    low: float
    high: float
    cells: int


AXES = (
    Axis("ball direction", "deg", -45.0, 45.0, 9),
    Axis("peak lean", "deg", 0.0, 45.0, 9),
    Axis("least support margin", "m", -0.08, 0.02, 5),
)
#: A ball that moved less than this (m) has no direction: the kick counts as straight.
STILL_BALL_M = 0.02


def descriptor(episode: Episode) -> tuple[float, float, float] | None:
    """The episode's place among kicks; None for an episode without a path (stores from
    before paths were kept), whose margin is unknown."""
    if not episode.path:
        return None
    dx, dy = episode.ball_dx, episode.ball_dy
    direction = math.degrees(math.atan2(dy, dx)) if math.hypot(dx, dy) >= STILL_BALL_M else 0.0
    margin = min(sample[3] for sample in episode.path)
    return direction, float(episode.max_tilt), float(margin)


def grid() -> tuple[list[int], list[tuple[float, float]]]:
    """The cells per axis and each axis's bounds, as a grid archive takes them."""
    return [a.cells for a in AXES], [(a.low, a.high) for a in AXES]
