"""Paths read from files: a JSON list of elements or a CSV of waypoints (numpy only).

JSON: an object with a list ``"elements"``, each entry an object with a ``"type"`` and its fields
(lengths in m, angles in rad)::

    {"elements": [{"type": "line", "length": 12.0},
                  {"type": "arc", "radius": 15.0, "angle": 1.5708},
                  {"type": "arc", "radius": 10.0, "angle": 0.5, "turn": "right"},
                  {"type": "lane_change", "length": 20.0, "width": 3.0}],
     "start": [0.0, 0.0], "heading": 0.0}

``line``: ``length`` > 0. ``arc``: ``radius`` > 0, ``angle`` > 0 (swept angle) and ``turn``
``"left"`` (default) or ``"right"``. ``lane_change``: ``length`` > 0 along the path and the signed
lateral ``width`` (positive to the left). ``start`` (m) and ``heading`` (rad) are optional
(default: the origin, along +x); a path that returns to its start pose is closed.

CSV: one waypoint per row, ``x, y`` in m (a header row and ``#`` comments are skipped); the path is
the smooth spline through them (:meth:`Path.from_waypoints`), open.

Every error is a ``ValueError`` naming the file, the entry (index) and the field.
"""
from __future__ import annotations

import json
import math
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from .elements import Arc, LaneChange, Line
from .path import Path

__all__ = ["ELEMENT_FIELDS", "load_path_file", "path_from_dict"]

#: element type -> (required fields, optional fields)
ELEMENT_FIELDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "line": (("length",), ()),
    "arc": (("radius", "angle"), ("turn",)),
    "lane_change": (("length", "width"), ()),
}


def _number(where: str, name: str, value: Any, positive: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where}: field {name!r} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{where}: field {name!r} must be finite, got {value!r}")
    if positive and v <= 0.0:
        raise ValueError(f"{where}: field {name!r} must be > 0, got {value!r}")
    return v


def _element(where: str, entry: Any):
    if not isinstance(entry, dict):
        raise ValueError(f"{where}: must be an object with a 'type', got {entry!r}")
    kind = entry.get("type")
    if kind not in ELEMENT_FIELDS:
        raise ValueError(f"{where}: field 'type' must be one of {', '.join(ELEMENT_FIELDS)}, got {kind!r}")
    required, optional = ELEMENT_FIELDS[kind]
    for name in required:
        if name not in entry:
            raise ValueError(f"{where} ({kind}): field {name!r} is missing")
    unknown = sorted(set(entry) - {"type", *required, *optional})
    if unknown:
        raise ValueError(f"{where} ({kind}): unknown field {unknown[0]!r}; valid fields: "
                         f"{', '.join(('type',) + required + optional)}")
    if kind == "line":
        return Line(_number(where, "length", entry["length"], positive=True))
    if kind == "arc":
        radius = _number(where, "radius", entry["radius"], positive=True)
        angle = _number(where, "angle", entry["angle"], positive=True)
        turn = entry.get("turn", "left")
        if turn not in ("left", "right"):
            raise ValueError(f"{where} (arc): field 'turn' must be 'left' or 'right', got {turn!r}")
        return Arc(radius if turn == "left" else -radius, angle)
    return LaneChange(_number(where, "length", entry["length"], positive=True),
                      _number(where, "width", entry["width"], positive=False))


def path_from_dict(data: Any, source: str = "path") -> Path:
    """The path described by ``data`` (the JSON object above); errors name ``source``."""
    if not isinstance(data, dict):
        raise ValueError(f"{source}: expected an object with a list 'elements', got {type(data).__name__}")
    unknown = sorted(set(data) - {"elements", "start", "heading"})
    if unknown:
        raise ValueError(f"{source}: unknown field {unknown[0]!r}; valid fields: elements, start, heading")
    entries = data.get("elements")
    if not isinstance(entries, list) or not entries:
        raise ValueError(f"{source}: field 'elements' must be a non-empty list of elements, got {entries!r}")
    elements = [_element(f"{source}: elements[{i}]", e) for i, e in enumerate(entries)]
    start = data.get("start", [0.0, 0.0])
    if not isinstance(start, (list, tuple)) or len(start) != 2:
        raise ValueError(f"{source}: field 'start' must be [x, y] in m, got {start!r}")
    start = [_number(source, f"start[{i}]", v, positive=False) for i, v in enumerate(start)]
    heading = _number(source, "heading", data.get("heading", 0.0), positive=False)
    return Path.from_elements(elements, start=start, heading=heading)


def _load_csv(file: FilePath) -> Path:
    rows = []
    for line_no, line in enumerate(file.read_text().splitlines(), 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        cells = [c.strip() for c in text.replace(";", ",").split(",")]
        if len(cells) != 2:
            raise ValueError(f"{file}: row {line_no}: expected two values 'x, y' (m), got {line.strip()!r}")
        try:
            x, y = float(cells[0]), float(cells[1])
        except ValueError:
            if not rows:   # a header row
                continue
            raise ValueError(f"{file}: row {line_no}: x and y must be numbers (m), got {line.strip()!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"{file}: row {line_no}: x and y must be finite, got {line.strip()!r}")
        if rows and rows[-1] == (x, y):
            raise ValueError(f"{file}: row {line_no}: waypoint {(x, y)} repeats the previous one; "
                             f"consecutive waypoints must differ")
        rows.append((x, y))
    if len(set(rows)) < 2:
        raise ValueError(f"{file}: needs at least two distinct waypoints (x, y in m), got {len(set(rows))}")
    pts = np.array(rows, dtype=float)
    try:
        return Path.from_waypoints(pts, closed=False)
    except ValueError as exc:
        raise ValueError(f"{file}: {exc}") from None


def load_path_file(file) -> Path:
    """A :class:`Path` from a ``.json`` file of elements or a ``.csv`` file of waypoints (see the module).

    Raises ``FileNotFoundError`` for a missing file and ``ValueError`` (naming the file, the entry and
    the field) for anything it cannot read.
    """
    file = FilePath(file)
    if not file.is_file():
        raise FileNotFoundError(f"path file {str(file)!r} does not exist")
    suffix = file.suffix.lower()
    if suffix == ".csv":
        return _load_csv(file)
    if suffix != ".json":
        raise ValueError(f"{file}: unknown path file type {file.suffix!r}; expected .json (elements) or "
                         f".csv (waypoints x, y in m)")
    try:
        data = json.loads(file.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{file}: not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}") from None
    return path_from_dict(data, source=str(file))
