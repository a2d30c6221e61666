"""The paper's kick fitness (Eaton 2016), T = 5 s."""

from __future__ import annotations


def kick_fitness(upright_time: float, ball_forward: float) -> float:
    """``100 t`` when the ball did not move forward while the robot was upright, else
    ``(1 + d) 100 t``; t = time upright (s), d = forward ball travel (m) until the fall or T.

    The two cases meet at d = 0, so a ball that moved backwards simply counts as d = 0.
    A robot that stands still for 5 s scores 500; a 5-m kick with no fall about 3000.
    """
    if upright_time < 0:
        raise ValueError(f"upright time must be >= 0, got {upright_time}")
    return (1.0 + max(ball_forward, 0.0)) * 100.0 * upright_time
