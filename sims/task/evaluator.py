"""``evaluate(motion, scenario) -> Episode`` for either engine: the one interface that
the worker, the gate and the tools use."""

from __future__ import annotations

from models import vocab
from models.errors import InputError
from models.motion.keyframes import Motion
from models.motion.speed import Playback
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.task.settings import SimSettings, default_settings
from models.vocab import ENGINES
from sims.engines.base import Engine
from sims.engines.quiet import stdout_to_stderr
from sims.task.kick import run_episode


def make_engine(name: str, settings: SimSettings | None = None) -> Engine:
    """Load the world into the named engine (``bullet`` or ``mujoco``)."""
    settings = settings or default_settings(name)
    if settings.engine != name:
        raise InputError(f"settings are for {settings.engine!r}, not {name!r}")
    if name == vocab.Engine.BULLET:
        with stdout_to_stderr():
            from sims.engines.bullet_engine import BulletEngine

            return BulletEngine(settings)
    if name == vocab.Engine.MUJOCO:
        from sims.engines.mujoco_engine import MujocoEngine

        return MujocoEngine(settings)
    raise InputError(f"engine must be one of {', '.join(ENGINES)}, got {name!r}")


class Evaluator:
    """Keeps one engine's world loaded; every episode starts from a reset."""

    def __init__(self, engine: str, settings: SimSettings | None = None) -> None:
        self.engine = make_engine(engine, settings)

    @property
    def settings(self) -> SimSettings:
        return self.engine.settings

    def evaluate(
        self,
        motion: Motion,
        scenario: Scenario | None = None,
        speed: float = 1.0,
        settle_s: float = 0.0,
    ) -> Episode:
        """The whole motion (the settings' T) at ``speed``, then ``settle_s`` held."""
        playback = Playback(self.settings.episode_s, speed, settle_s)
        return run_episode(self.engine, motion, scenario or Scenario(), playback)

    def close(self) -> None:
        self.engine.close()

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
