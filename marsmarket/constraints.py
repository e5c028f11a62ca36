"""Validation of the constrained model's fields (issue 27): windows, shifts, ends, capacities, objectives.

:class:`~marsmarket.problem.Task`, :class:`~marsmarket.problem.Rover` and
:class:`~marsmarket.problem.Problem` call these checks in their
``__post_init__``; each raises one :class:`~marsmarket.errors.InputError`
naming the field (``window``, ``shift``, ``end``, ``capacity``, ``demand``,
``objective``, ``alpha``).  The defaults (no window, no shift, an open end,
no capacity, demand 0, ``minsum``) are today's problem exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from marsmarket.errors import InputError
from marsmarket.validate import MAX_MAGNITUDE, number

if TYPE_CHECKING:
    from marsmarket.problem import Problem, Rover, Task

__all__ = [
    "ENDS",
    "METRICS",
    "OBJECTIVES",
    "apply_metric",
    "check_alpha",
    "check_end",
    "check_interval",
    "check_metric",
    "check_objective",
    "constraint_arrays",
    "constraint_fields",
    "market_refusal",
]

#: The objectives a problem may name (docs/architecture.md, objectives).
OBJECTIVES = ("minsum", "makespan", "weighted")

#: Distance conventions (docs/architecture.md, distances): ``euclidean`` (today's, unrounded),
#: ``dimacs`` (truncated to one decimal, the DIMACS challenge's and the published Solomon optima's,
#: PyVRP's ``round_func="dimacs"`` divided back by 10) and ``round`` (to the nearest integer,
#: TSPLIB's ``EUC_2D`` / CVRPLIB's, PyVRP's ``"round"``).
METRICS = ("euclidean", "dimacs", "round")

#: The named end points of a rover; a lander position ``(x, y)`` is the third kind.
ENDS = ("open", "return")


def _pair(value: object, field: str, what: str) -> tuple[object, object]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 2:
        raise InputError(f"must be a pair [{what}], got {value!r}"[:200], field=field)
    return value[0], value[1]


def check_interval(value: object, field: str, names: tuple[str, str]) -> tuple[float, float] | None:
    """A time interval ``[a, b]`` in mission seconds with ``0 <= a <= b``, or ``None``.

    Used for a task's ``window`` (``names = ("open", "close")``) and a rover's
    ``shift`` (``("start", "end")``).

    Examples
    --------
    >>> check_interval([10, 20], "window", ("open", "close"))
    (10.0, 20.0)
    >>> check_interval((30, 20), "window", ("open", "close"))
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: window: open 30 is after close 20
    """
    if value is None:
        return None
    a, b = _pair(value, field, ", ".join(names))
    lo = number(a, f"{field}[0]", low=0.0, high=MAX_MAGNITUDE)
    hi = number(b, f"{field}[1]", low=0.0, high=MAX_MAGNITUDE)
    if lo > hi:
        raise InputError(f"{names[0]} {lo:g} is after {names[1]} {hi:g}", field=field)
    return lo, hi


def check_end(value: object) -> str | tuple[float, float]:
    """A rover's end point: ``"open"``, ``"return"`` or a lander position ``(x, y)``.

    Examples
    --------
    >>> check_end("return"), check_end([5, 6])
    ('return', (5.0, 6.0))
    >>> check_end("home")
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: end: must be "open", "return" or a position [x, y], got 'home'
    """
    if isinstance(value, str):
        if value not in ENDS:
            raise InputError(f'must be "open", "return" or a position [x, y], got {value!r}'[:200], field="end")
        return value
    if isinstance(value, (bytes, bytearray)) or not isinstance(value, Sequence) or len(value) != 2:
        raise InputError(f'must be "open", "return" or a position [x, y], got {value!r}'[:200], field="end")
    return number(value[0], "end[0]"), number(value[1], "end[1]")


def check_objective(value: object) -> str:
    """One of :data:`OBJECTIVES`.

    Examples
    --------
    >>> check_objective("minmax")
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: objective: must be one of minsum, makespan, weighted, got 'minmax'
    """
    return _one_of(value, OBJECTIVES, "objective")


def check_metric(value: object) -> str:
    """One of :data:`METRICS`.

    Examples
    --------
    >>> check_metric("manhattan")
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: metric: must be one of euclidean, dimacs, round, got 'manhattan'
    """
    return _one_of(value, METRICS, "metric")


def _one_of(value: object, choices: tuple[str, ...], field: str) -> str:
    if not isinstance(value, str) or value not in choices:
        raise InputError(f"must be one of {', '.join(choices)}, got {value!r}"[:200], field=field)
    return value


def apply_metric(d: np.ndarray, metric: str) -> np.ndarray:
    """Round Euclidean distances ``d`` (in place) as ``metric`` says; ``euclidean`` leaves them unchanged.

    ``dimacs`` is ``trunc(10 d) / 10``, ``round`` is ``floor(d + 0.5)`` (TSPLIB's ``nint``).

    Examples
    --------
    >>> apply_metric(np.array([1.26, 2.5, 7.0]), "dimacs").tolist()
    [1.2, 2.5, 7.0]
    >>> apply_metric(np.array([1.26, 2.5]), "round").tolist()
    [1.0, 3.0]
    """
    if metric == "dimacs":
        np.trunc(d * 10.0, out=d)
        d /= 10.0
    elif metric == "round":
        d += 0.5
        np.floor(d, out=d)
    return d


def check_alpha(value: object) -> float:
    """The weight of minsum in the ``weighted`` objective: a number >= 0.

    Examples
    --------
    >>> check_alpha(0.5)
    0.5
    """
    return number(value, "alpha", low=0.0, high=MAX_MAGNITUDE)


def constraint_arrays(
    tasks: Sequence[Task], rovers: Sequence[Rover], returns: np.ndarray, end_xy: np.ndarray, end_dist: np.ndarray
) -> dict[str, np.ndarray]:
    """The constrained model's arrays of a :class:`~marsmarket.problem.Problem` (before they are made read-only).

    No window or shift is ``(0, inf)``, no capacity ``inf``; ``end_dist`` is 0
    where the end is open.

    Examples
    --------
    >>> from marsmarket.problem import Problem, Rover, Task
    >>> Problem((Rover("r", 0, 0),), (Task("t", 1, 1, window=(5, 9)),)).windows.tolist()
    [[5.0, 9.0]]
    """
    n, m = len(tasks), len(rovers)
    return {
        "windows": np.array([t.window or (0.0, np.inf) for t in tasks], dtype=float).reshape(n, 2),
        "demands": np.array([t.demand for t in tasks], dtype=float),
        "capacities": np.array([np.inf if r.capacity is None else r.capacity for r in rovers], dtype=float),
        "shifts": np.array([r.shift or (0.0, np.inf) for r in rovers], dtype=float).reshape(m, 2),
        "returns": returns,
        "end_xy": end_xy,
        "end_dist": end_dist,
    }


def constraint_fields(problem: Problem) -> tuple[str, ...]:
    """The first field of each kind that makes ``problem`` constrained, e.g. ``("tasks[0].window",)``.

    Empty exactly when the problem is today's (what the market can plan).

    Examples
    --------
    >>> from marsmarket.problem import Problem, Rover, Task
    >>> constraint_fields(Problem((Rover("r", 0, 0, capacity=2),), (Task("t", 1, 1),), objective="makespan"))
    ('rovers[0].capacity', 'objective')
    """
    defaults: list[tuple[str, str, object]] = [
        ("tasks", "window", None),
        ("tasks", "demand", 0.0),
        ("rovers", "shift", None),
        ("rovers", "end", "open"),
        ("rovers", "capacity", None),
    ]
    out: list[str] = []
    for kind, name, default in defaults:
        items: Sequence[object] = problem.tasks if kind == "tasks" else problem.rovers
        k = next((j for j, item in enumerate(items) if getattr(item, name) != default), None)
        if k is not None:
            out.append(f"{kind}[{k}].{name}")
    if problem.objective != "minsum":
        out.append("objective")
    return tuple(out)


def market_refusal(problem: Problem, file: str | None = None, constraints: bool = True) -> InputError | None:
    """The error for a problem a market command cannot plan (constrained, or not Euclidean), else ``None``.

    The rover stack, the networked agents and the experiments plan today's
    problem only; ``constraints=False`` (``marsmarket run``, whose in-process
    market plans windows, shifts, end points and capacities:
    :func:`marsmarket.market.constrained.constrained_refusal` names what it
    cannot) checks the metric alone.  The error names the first field.

    Examples
    --------
    >>> from marsmarket.problem import Problem, Rover, Task
    >>> p = Problem((Rover("r", 0, 0),), (Task("t", 1, 1, window=(0, 9)),))
    >>> print(market_refusal(p, "f.toml"))  # doctest: +ELLIPSIS
    f.toml: tasks[0].window: this command cannot honour it yet (plan it with `run` or `solve`, check a plan ...)
    >>> market_refusal(p, constraints=False) is None
    True
    """
    fields = constraint_fields(problem) if constraints else ()
    if problem.metric != "euclidean":
        fields += ("metric",)
    if not fields:
        return None
    how = "`run` or `solve`" if fields[0] != "metric" else "`solve`"
    why = f"this command cannot honour it yet (plan it with {how}, check a plan with `verify`)"
    return InputError(why, field=fields[0], file=file)
