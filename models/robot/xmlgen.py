"""Small helpers shared by the URDF and MJCF writers."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterable


def fmt(values: float | Iterable[float]) -> str:
    """Numbers as XML attribute text, with enough digits to round-trip a float32."""
    if isinstance(values, int | float):
        values = (values,)
    return " ".join(f"{float(v):.9g}" for v in values)


def to_text(root: ET.Element) -> str:
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"
