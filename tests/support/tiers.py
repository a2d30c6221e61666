"""The suite's two tiers: the kernel tier (``pytest --kernel``, what ``make check`` runs
after every edit) and everything (``make test``).

A test that needs a world — a simulator, a Zenoh session, a NAOqi session or a
subprocess — is marked ``world``. The kernel tier deselects those and, so that the tier
cannot drift, makes every way into a world fail in the tests it keeps: an unmarked test
that opens one fails at once and names the marker.
"""

from __future__ import annotations

import subprocess
from collections.abc import Iterator

import pytest

OPTION = "--kernel"


class NeedsWorld(AssertionError):
    """An unmarked test reached for a world in the kernel tier."""


def add_option(parser: pytest.Parser) -> None:
    parser.addoption(
        OPTION,
        action="store_true",
        help="run only the kernel tier: tests not marked 'world' (no simulator, no Zenoh, "
        "no NAOqi, no subprocess), and fail any of them that opens one",
    )


#: Fixtures that bring a world with them: a test using one is a world test, marked or not.
WORLD_FIXTURES = frozenset(
    {
        *("engine", "zsession", "workers", "peer", "robot", "client"),
        *("secure_router", "make_router", "stack"),
    }
)


def deselect(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark the tests that use a world fixture; in the kernel tier, drop every world test."""
    for item in items:
        if WORLD_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.world)
    if not config.getoption(OPTION):
        return
    kept = [i for i in items if i.get_closest_marker("world") is None]
    dropped = [i for i in items if i.get_closest_marker("world") is not None]
    if dropped:
        config.hook.pytest_deselected(items=dropped)
        items[:] = kept


def _refuse(what: str):
    def refuse(*_args, **_kwargs):
        raise NeedsWorld(f"this test opens {what}: mark it @pytest.mark.world")

    return refuse


@pytest.fixture(scope="session", autouse=True)
def _kernel_guard(request: pytest.FixtureRequest) -> Iterator[None]:
    """Session-wide, so that no fixture of any scope gets past it."""
    if not request.config.getoption(OPTION):
        yield
        return
    import mujoco
    import pybullet
    import qi
    import zenoh

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(subprocess.Popen, "__init__", _refuse("a subprocess"))
        mp.setattr(zenoh, "open", _refuse("a Zenoh session"))
        mp.setattr(qi, "Session", _refuse("a NAOqi session"))
        mp.setattr(pybullet, "connect", _refuse("a PyBullet world"))
        mp.setattr(mujoco, "MjModel", _refuse("a MuJoCo world"))
        yield
