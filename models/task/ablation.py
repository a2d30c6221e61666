"""A reality's differences from the model, one at a time: the same reality with one
section of its file, or one key of a section that has several, left out, so that this
part is the model's own (or the file format's default). Played beside the reality as it
is, they say which difference refuses a kick; they say nothing of whether the gate
predicted it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from models.task.reality import SECTIONS, Reality

#: The sections a play feels: sensor noise reaches only the mock robot's readings.
PLAYED = tuple(s for s in SECTIONS if s != "sensors")
AS_IT_IS = "as it is"


@dataclass(frozen=True)
class Ablation:
    label: str
    #: The dotted keys left out of the file (none: the reality as it is).
    left_out: tuple[str, ...]
    reality: Reality


def ablations(data: dict[str, Any]) -> list[Ablation]:
    """The reality as it is, then without each played section it has, and without each
    key of a section with more than one."""
    whole = Reality.from_dict(data)
    out = [Ablation(AS_IT_IS, (), whole)]
    for section in PLAYED:
        keys = list(data.get(section, {}))
        if not keys:
            continue
        out.append(_without(data, section, keys, f"[{section}]"))
        if len(keys) > 1:
            out += [_without(data, section, [k], f"{section}.{k}") for k in keys]
    return out


def _without(data: dict[str, Any], section: str, keys: list[str], what: str) -> Ablation:
    kept = {k: v for k, v in data[section].items() if k not in keys}
    table = {k: v for k, v in data.items() if k != section} | ({section: kept} if kept else {})
    table["name"] = f"{data['name']} without {what}"
    return Ablation(
        f"without {what}", tuple(f"{section}.{k}" for k in keys), Reality.from_dict(table)
    )
