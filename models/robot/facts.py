"""The project's own copy of the published NAO H25 facts, loaded once as package data."""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any


@cache
def nao_facts() -> dict[str, Any]:
    """The parsed ``models/data/nao-facts.json`` (sources in its ``meta`` block)."""
    text = resources.files("models").joinpath("data/nao-facts.json").read_text("utf-8")
    return json.loads(text)
