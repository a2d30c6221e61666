"""Seed files: genomes evolved earlier, shipped with the project so that a run (the demo's)
can offer the gate kicks at once while its own evolution starts from them.

A seed file (``format = "dualsim.seeds/1"``, JSON) names the command that made it, so
anyone can make it again, and lists its genomes in the default coding (hex).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from typing import Any

from models.errors import InputError
from models.motion.genome import from_hex

FORMAT = "dualsim.seeds/1"


@dataclass(frozen=True)
class Seeds:
    genomes: tuple[str, ...]
    #: How the genomes were made: the commands, the commit, the date.
    made_by: str

    def to_dict(self) -> dict[str, Any]:
        return {"format": FORMAT, "made_by": self.made_by, "genomes": list(self.genomes)}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1) + "\n"

    @classmethod
    def from_dict(cls, data: Any) -> Seeds:
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise InputError(f"a seed file must have format {FORMAT!r}")
        genomes = data.get("genomes")
        if not isinstance(genomes, list) or not genomes:
            raise InputError("a seed file must list its genomes")
        for i, g in enumerate(genomes):
            if not isinstance(g, str):
                raise InputError(f"genomes[{i}]: must be a hex string")
            from_hex(g)
        return cls(tuple(genomes), str(data.get("made_by", "")))


def shipped_seeds(name: str) -> Seeds:
    """A seed file shipped in ``models/data/seeds/<name>.json``."""
    path = resources.files("models").joinpath(f"data/seeds/{name}.json")
    if not path.is_file():
        raise InputError(f"no shipped seed file {name!r}")
    return Seeds.from_dict(json.loads(path.read_text("utf-8")))
