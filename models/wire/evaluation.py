"""The messages of the evaluation protocol (MessagePack maps).

``eval`` (evolver -> worker, the query payload)::

    {"v": 1, "kind": "eval", "batch": str, "engine": "bullet"|"mujoco",
     "settings": {SimSettings}, "scenario": {Scenario},
     "items": [{"id": int, "genome": hex} | {"id": int, "motion": {Motion}},
               optionally with "scenario": {Scenario} overriding the batch's]}

``episodes`` (worker -> evolver, the reply)::

    {"v": 1, "kind": "episodes", "batch": str, "worker": str,
     "episodes": [{"id": int, "episode": {Episode}}]}

``error`` (any reply_err): ``{"v": 1, "kind": "error", "error": str}``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from models.errors import InputError
from models.motion import genome
from models.motion.keyframes import Motion
from models.motion.speed import Playback
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.task.settings import SimSettings
from models.vocab import ENGINES
from models.wire.codec import Fields, MessageError, brief, pack, unpack

MAX_BATCH = 1000
#: Physics steps a worker accepts in one request by default: 1000 paper-length episodes at
#: a 1 ms step, minutes of work; a day's worth in one request is refused.
MAX_REQUEST_STEPS = 5_000_000
#: Longest error text a reply carries (decoders accept strings up to 10,000 characters).
MAX_ERROR = 2000


@dataclass(frozen=True)
class EvalItem:
    id: int
    genome: str | None = None
    motion: Motion | None = None
    #: This item's own perturbation (a validation trial), else the batch's.
    scenario: Scenario | None = None
    #: The playback: the whole motion at this speed, then this long held
    #: (:mod:`models.motion.speed`); evolution plays at 1 without a settle.
    speed: float = 1.0
    settle_s: float = 0.0

    def __post_init__(self) -> None:
        Playback(1.0, self.speed, self.settle_s)  # refuses a speed or settle out of range

    def playback(self, settings: SimSettings) -> Playback:
        return Playback(settings.episode_s, self.speed, self.settle_s)

    def resolve(self) -> Motion:
        """The motion to play: the given one, or the genome decoded."""
        if self.motion is not None:
            return self.motion
        return genome.decode(genome.from_hex(self.genome or ""))


def item_steps(settings: SimSettings, item: EvalItem | None = None) -> int:
    """Physics steps one evaluation takes at most (the whole playback, no fall)."""
    wall = (item or EvalItem(0, genome="")).playback(settings).wall_s
    return round(wall / settings.control_dt) * settings.substeps


def request_steps(settings: SimSettings, items: int | Sequence[EvalItem]) -> int:
    """Physics steps evaluations under ``settings`` take at most: ``items`` at full speed,
    or these items at their own playbacks."""
    if isinstance(items, int):
        return items * item_steps(settings)
    return sum(item_steps(settings, i) for i in items)


@dataclass(frozen=True)
class EvalRequest:
    batch: str
    engine: str
    settings: SimSettings
    scenario: Scenario
    items: tuple[EvalItem, ...]

    def encode(self) -> bytes:
        items = []
        for i in self.items:
            item: dict[str, Any] = {"id": i.id}
            if i.motion is None:
                item["genome"] = i.genome
            else:
                item["motion"] = i.motion.to_dict()
            if i.scenario is not None:
                item["scenario"] = i.scenario.to_dict()
            if (i.speed, i.settle_s) != (1.0, 0.0):
                item |= {"speed": i.speed, "settle_s": i.settle_s}
            items.append(item)
        return pack(
            "eval",
            {
                "batch": self.batch,
                "engine": self.engine,
                "settings": self.settings.to_dict(),
                "scenario": self.scenario.to_dict(),
                "items": items,
            },
        )

    @classmethod
    def decode(cls, payload: bytes | None) -> EvalRequest:
        f = unpack(payload, "eval")
        engine = f.str("engine")
        if engine not in ENGINES:
            raise MessageError(f"eval: engine {brief(engine)} is not one of {', '.join(ENGINES)}")
        try:
            settings = SimSettings.from_dict(f.map("settings").data)
            scenario = Scenario.from_dict(f.map("scenario").data)
            items = tuple(_item(item) for item in f.maps("items", MAX_BATCH))
        except MessageError:
            raise
        except InputError as exc:
            raise MessageError(f"eval: {exc}") from None
        if settings.engine != engine:
            raise MessageError(f"eval: settings are for {settings.engine!r}, not {engine!r}")
        if len({i.id for i in items}) != len(items):
            raise MessageError("eval: item ids must be unique")
        return cls(f.str("batch", 200), engine, settings, scenario, items)


def _item(f: Fields) -> EvalItem:
    ident = f.int("id", 0)
    if f.optional("genome") == f.optional("motion"):
        raise MessageError(f"{f.where}: give exactly one of 'genome' and 'motion'")
    scenario = Scenario.from_dict(f.map("scenario").data) if f.optional("scenario") else None
    speed = f.float("speed", 1e-3, 1.0) if f.optional("speed") else 1.0
    settle = f.float("settle_s", 0.0, 600.0) if f.optional("settle_s") else 0.0
    if f.optional("genome"):
        hex_text = f.str("genome", 200)
        genome.from_hex(hex_text)  # validate now, so one bad item fails the batch up front
        return EvalItem(ident, hex_text, None, scenario, speed, settle)
    return EvalItem(ident, None, Motion.from_dict(f.map("motion").data), scenario, speed, settle)


@dataclass(frozen=True)
class EvalReply:
    batch: str
    worker: str
    episodes: tuple[tuple[int, Episode], ...]

    def encode(self) -> bytes:
        return pack(
            "episodes",
            {
                "batch": self.batch,
                "worker": self.worker,
                "episodes": [{"id": i, "episode": e.to_dict()} for i, e in self.episodes],
            },
        )

    @classmethod
    def decode(cls, payload: bytes | None) -> EvalReply:
        f = unpack(payload, "episodes")
        episodes = []
        for item in f.maps("episodes", MAX_BATCH):
            try:
                episodes.append((item.int("id", 0), Episode.from_dict(item.map("episode").data)))
            except MessageError:
                raise
            except InputError as exc:
                raise MessageError(f"{item.where}: {exc}") from None
        return cls(f.str("batch", 200), f.str("worker", 200), tuple(episodes))


def clip(message: str) -> str:
    """An error text cut to MAX_ERROR characters, for replies and log lines."""
    return message if len(message) <= MAX_ERROR else f"{message[: MAX_ERROR - 3]}..."


def encode_error(message: str) -> bytes:
    return pack("error", {"error": clip(message)})


def decode_error(payload: bytes | None) -> str:
    try:
        return unpack(payload, "error").str("error")
    except MessageError as exc:
        return f"undecodable error reply ({exc})"
