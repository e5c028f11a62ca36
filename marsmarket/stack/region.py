"""The OpTrader's ``characterise-region`` request: region files and their decomposition.

Region file (TOML; the same keys in JSON are accepted)::

    name = "delta"                      # optional
    polygon = [[10, 10], [60, 10], [60, 50], [10, 50]]   # >= 3 vertices (x, y), m
    duration = 5.0                      # optional: characterise time, s (default 5)
    sensor_range = 5.0                  # optional: rock sensor range of a survey, m (default 5)
    [[rocks]]                           # optional: rocks the scientists know
    id = "rock-a"                       # optional (default region-rock-NN)
    x = 20.0
    y = 30.0
    duration = 5.0                      # optional (default: the file's duration)
    instrument = "spectrometer"         # optional

Decomposition (:func:`decompose_region`): with known rocks, every rock
inside the polygon (boundary included) becomes a characterise-rock task and
the others are dropped.  Without known rocks the region is surveyed: a grid
of survey waypoints whose sensor discs cover the polygon becomes the task
list, the scenario's rocks inside the polygon are the ground truth the
rovers' sensors can find, and each rock sensed becomes a new task auctioned
while execution goes on.
"""

from __future__ import annotations

import json
import logging
import math
import os
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from marsmarket.errors import InputError
from marsmarket.problem import Problem, Task
from marsmarket.stack.options import MissionOptions

__all__ = [
    "Region",
    "RegionRequest",
    "decompose_region",
    "load_region",
    "parse_region",
    "point_in_polygon",
    "region_options",
]

log = logging.getLogger("marsmarket")


@dataclass(frozen=True)
class Region:
    """A region to characterise: a polygon and, when known, its rocks.

    Examples
    --------
    >>> Region(((0, 0), (10, 0), (10, 10))).survey
    True
    """

    polygon: tuple[tuple[float, float], ...]
    rocks: tuple[Task, ...] = ()
    name: str = "region"
    duration: float = 5.0
    sensor_range: float = 5.0

    @property
    def survey(self) -> bool:
        """Whether the rocks are unknown (survey mode)."""
        return not self.rocks


@dataclass(frozen=True)
class RegionRequest:
    """A decomposed request: the problem to auction and what execution needs.

    Attributes
    ----------
    problem
        The scenario's rovers with the region's tasks.
    hidden
        Ground-truth rocks a survey can discover (empty with known rocks).
    survey
        Ids of the survey waypoints (empty with known rocks).
    """

    region: Region
    problem: Problem
    hidden: tuple[Task, ...]
    survey: frozenset[str]


def point_in_polygon(x: float, y: float, polygon: Sequence[tuple[float, float]]) -> bool:
    """Whether ``(x, y)`` is inside ``polygon`` or on its boundary (even-odd rule).

    Examples
    --------
    >>> sq = [(0, 0), (4, 0), (4, 4), (0, 4)]
    >>> point_in_polygon(2, 2, sq), point_in_polygon(4, 2, sq), point_in_polygon(5, 2, sq)
    (True, True, False)
    """
    inside = False
    n = len(polygon)
    for i in range(n):
        (x1, y1), (x2, y2) = polygon[i], polygon[(i + 1) % n]
        # on the edge?
        cross = (x2 - x1) * (y - y1) - (y2 - y1) * (x - x1)
        on_line = abs(cross) <= 1e-9 * max(1.0, math.hypot(x2 - x1, y2 - y1))
        if on_line and min(x1, x2) - 1e-9 <= x <= max(x1, x2) + 1e-9 and min(y1, y2) - 1e-9 <= y <= max(y1, y2) + 1e-9:
            return True
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def _number(v: object, field: str, low: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)) or abs(float(v)) > 1e9:
        raise InputError(f"must be a finite number, got {v!r}", field=field)
    if low is not None and float(v) <= low:
        raise InputError(f"must be > {low:g}, got {v!r}", field=field)
    return float(v)


def parse_region(data: object, file: str | None = None) -> Region:
    """Validate a region object (the parsed file).

    Examples
    --------
    >>> parse_region({"polygon": [[0, 0], [1, 0], [0, 1]], "rocks": [{"x": 0.2, "y": 0.2}]}).rocks[0].id
    'region-rock-01'
    >>> parse_region({"polygon": [[0, 0], [1, 0]]})
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: polygon: must have at least 3 vertices, got 2
    """
    try:
        return _parse(data)
    except InputError as exc:
        raise (exc.with_file(file) if file else exc) from None


def _parse(data: object) -> Region:
    if not isinstance(data, dict):
        raise InputError("must be a table/object with a polygon", field="region")
    known = {"name", "polygon", "rocks", "duration", "sensor_range"}
    for key in data:
        if key not in known:
            raise InputError(f"unknown key (expected one of {', '.join(sorted(known))})", field=str(key))
    poly = data.get("polygon")
    if not isinstance(poly, list):
        raise InputError("must be a list of [x, y] vertices", field="polygon")
    if len(poly) < 3:
        raise InputError(f"must have at least 3 vertices, got {len(poly)}", field="polygon")
    if len(poly) > 10_000:
        raise InputError("must have at most 10000 vertices", field="polygon")
    vertices = []
    for i, v in enumerate(poly):
        if not isinstance(v, list) or len(v) != 2:
            raise InputError("must be a pair [x, y]", field=f"polygon[{i}]")
        vertices.append((_number(v[0], f"polygon[{i}][0]"), _number(v[1], f"polygon[{i}][1]")))
    edges = zip(vertices, vertices[1:] + vertices[:1], strict=True)
    area = 0.5 * abs(sum(x1 * y2 - x2 * y1 for (x1, y1), (x2, y2) in edges))
    if area <= 1e-9:
        raise InputError("must enclose a non-zero area", field="polygon")
    name = data.get("name", "region")
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"must be a non-empty string, got {name!r}", field="name")
    duration = _number(data.get("duration", 5.0), "duration", low=None)
    if duration < 0:
        raise InputError(f"must be >= 0, got {duration:g}", field="duration")
    sensor = _number(data.get("sensor_range", 5.0), "sensor_range", low=0.0)
    rocks_raw = data.get("rocks", [])
    if not isinstance(rocks_raw, list):
        raise InputError("must be a list of rock tables", field="rocks")
    rocks: list[Task] = []
    seen: set[str] = set()
    width = max(2, len(str(len(rocks_raw))))
    for i, r in enumerate(rocks_raw):
        if not isinstance(r, dict):
            raise InputError("must be a table with x and y", field=f"rocks[{i}]")
        for key in r:
            if key not in {"id", "x", "y", "duration", "instrument"}:
                raise InputError("unknown key (expected id, x, y, duration, instrument)", field=f"rocks[{i}].{key}")
        rid = r.get("id", f"region-rock-{i + 1:0{width}d}")
        if not isinstance(rid, str) or not rid.strip() or rid in seen:
            raise InputError(f"must be a unique non-empty string, got {rid!r}", field=f"rocks[{i}].id")
        seen.add(rid)
        if "x" not in r or "y" not in r:
            raise InputError("needs x and y", field=f"rocks[{i}]")
        try:
            rocks.append(
                Task(rid, _number(r["x"], "x"), _number(r["y"], "y"), r.get("duration", duration), r.get("instrument"))
            )
        except InputError as exc:
            raise exc.with_prefix(f"rocks[{i}]") from None
    return Region(tuple(vertices), tuple(rocks), name, duration, sensor)


def load_region(path: str | os.PathLike[str]) -> Region:
    """Read a region file (``.toml`` or ``.json``; see the module docstring).

    Raises
    ------
    InputError
        On an unreadable file or bad content, naming the file and the field.
    """
    file = os.fspath(path)
    try:
        with open(file, "rb") as fh:
            raw = fh.read(10_000_001)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", file=file) from None
    if len(raw) > 10_000_000:
        raise InputError("file too large (more than 10 MB)", file=file)
    data: Any
    try:
        text = raw.decode("utf-8")
        if file.lower().endswith(".json") or text.lstrip().startswith("{"):
            data = json.loads(text)
        else:
            data = tomllib.loads(text)
    except UnicodeDecodeError:
        raise InputError("not UTF-8 text", file=file) from None
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"cannot parse: {' '.join(str(exc).split())}", file=file) from None
    return parse_region(data, file)


def _survey_points(region: Region) -> list[tuple[float, float]]:
    """Centres of grid cells whose sensor discs cover the polygon (cell = r * sqrt 2)."""
    poly = region.polygon
    step = region.sensor_range * math.sqrt(2.0)
    xs, ys = [p[0] for p in poly], [p[1] for p in poly]
    x0, y0 = min(xs), min(ys)
    nx, ny = max(1, math.ceil((max(xs) - x0) / step)), max(1, math.ceil((max(ys) - y0) / step))
    out: list[tuple[float, float]] = []
    for j in range(ny):
        row = range(nx) if j % 2 == 0 else range(nx - 1, -1, -1)  # boustrophedon order
        for i in row:
            cx, cy = x0 + (i + 0.5) * step, y0 + (j + 0.5) * step
            corners = [(x0 + (i + a) * step, y0 + (j + b) * step) for a in (0, 1) for b in (0, 1)]
            lo_x, lo_y = x0 + i * step, y0 + j * step
            touches = (
                point_in_polygon(cx, cy, poly)
                or any(point_in_polygon(x, y, poly) for x, y in corners)
                or any(lo_x <= vx <= lo_x + step and lo_y <= vy <= lo_y + step for vx, vy in poly)
            )
            if touches:
                out.append((cx, cy))
    return out


def decompose_region(problem: Problem, region: Region) -> RegionRequest:
    """Decompose ``characterise-region`` into the tasks the OpTrader auctions.

    Parameters
    ----------
    problem
        The scenario: its rovers do the work; in survey mode its rocks
        inside the polygon are the ground truth to discover.
    region
        The request.

    Examples
    --------
    >>> from marsmarket.problem import Rover
    >>> p = Problem((Rover("r1", 0, 0),), ())
    >>> reg = parse_region({"polygon": [[0, 0], [10, 0], [10, 10], [0, 10]],
    ...                     "rocks": [{"id": "a", "x": 5, "y": 5}, {"id": "b", "x": 20, "y": 5}]})
    >>> [t.id for t in decompose_region(p, reg).problem.tasks]
    ['a']
    """
    poly = region.polygon
    name = f"{problem.name or 'problem'}-{region.name}"
    if not region.survey:
        inside = tuple(t for t in region.rocks if point_in_polygon(t.x, t.y, poly))
        dropped = len(region.rocks) - len(inside)
        if dropped:
            log.info("region %s: %d known rocks outside the polygon dropped", region.name, dropped)
        sub = Problem(problem.rovers, inside, name=name, width=problem.width, height=problem.height)
        return RegionRequest(region, sub, (), frozenset())
    points = _survey_points(region)
    width = max(2, len(str(len(points))))
    survey = tuple(Task(f"survey-{i + 1:0{width}d}", x, y, 0.0) for i, (x, y) in enumerate(points))
    hidden = tuple(
        Task(t.id, t.x, t.y, region.duration if t.duration == 0 else t.duration, t.instrument)
        for t in problem.tasks
        if point_in_polygon(t.x, t.y, poly)
    )
    sub = Problem(problem.rovers, survey, name=name, width=problem.width, height=problem.height)
    return RegionRequest(region, sub, hidden, frozenset(t.id for t in survey))


def region_options(request: RegionRequest, base: MissionOptions | None = None) -> MissionOptions:
    """Mission options that execute ``request`` (hidden rocks, survey ids, sensor range).

    Examples
    --------
    >>> from marsmarket.scenarios import mars
    >>> req = decompose_region(mars(0), parse_region({"polygon": [[0, 0], [30, 0], [30, 30], [0, 30]]}))
    >>> opts = region_options(req); len(opts.survey) == req.problem.n_tasks, len(opts.hidden) == len(req.hidden)
    (True, True)
    """
    base = base or MissionOptions()
    return replace(base, hidden=request.hidden, survey=request.survey, sensor_range=request.region.sensor_range)
