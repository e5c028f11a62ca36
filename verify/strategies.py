"""Hypothesis strategies: random problems, plans, fault settings and scenario files.

Problems are drawn on a coarse grid so positions repeat (rovers on tasks,
tasks on tasks), with zero durations, instruments, joint measurements (two
tasks at one rock that name each other ``together``, for two rovers with
unlike instruments) and speeds from a small palette, so that rovers of equal
speed (which pair contracts need) are common and unlike speeds occur too.
Scenario dictionaries come valid or broken by one of many mutations, each
tagged with whether the loader must refuse it.

Examples
--------
>>> from hypothesis import find
>>> p = find(problems(min_tasks=3), lambda p: p.n_rovers > 1)
>>> p.n_tasks, p.n_rovers
(3, 2)
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from hypothesis import strategies as st

from marsmarket.bus.sim import Faults
from marsmarket.market.modes import CLEARINGS, CONTRACTS, PRICINGS, MarketConfig
from marsmarket.plan import Plan
from marsmarket.problem import Problem, Rover, Task

__all__ = [
    "INSTRUMENTS",
    "MUTATIONS",
    "broken_scenarios",
    "constrained_problems",
    "faults",
    "market_configs",
    "plans",
    "problems",
    "scenario_dicts",
    "to_toml",
    "valid_plans",
]

#: The instrument names drawn from.
INSTRUMENTS = ("cam", "drill", "spec")

_coord = st.one_of(st.integers(0, 4).map(float), st.floats(-50.0, 150.0, allow_nan=False, allow_infinity=False))
_speed = st.one_of(st.sampled_from([0.5, 1.0, 2.0]), st.floats(0.05, 20.0))
_duration = st.one_of(st.just(0.0), st.sampled_from([1.0, 5.0]), st.floats(0.0, 100.0))


def _joint_instruments(rovers: tuple[Rover, ...]) -> list[tuple[str, str]]:
    """Instrument pairs a joint measurement can need: each on some rover, both on none."""
    if any(r.instruments is None for r in rovers):
        return []  # a rover that can do anything could do both halves
    kits = [r.instruments or frozenset() for r in rovers]
    return [
        (a, b)
        for a in INSTRUMENTS
        for b in INSTRUMENTS
        if a < b and any(a in k for k in kits) and any(b in k for k in kits) and not any({a, b} <= k for k in kits)
    ]


@st.composite
def problems(
    draw: st.DrawFn,
    min_tasks: int = 0,
    max_tasks: int = 7,
    min_rovers: int = 1,
    max_rovers: int = 4,
    instruments: bool = True,
    allow_unassignable: bool = False,
    joint: bool = True,
) -> Problem:
    """Random valid problems; every task assignable unless ``allow_unassignable``.

    Rover speeds come from a palette of one to three speeds (one: every rover
    as fast).  With ``instruments`` and ``joint``, some crews are split
    (every rover carries one instrument, so that joint measurements are
    possible) and then some tasks become joint pairs: two tasks at one rock,
    each naming the other ``together`` (a pair counts two tasks of
    ``max_tasks``).
    """
    m = draw(st.integers(min_rovers, max_rovers))
    n = draw(st.integers(min_tasks, max_tasks))
    palette = draw(st.lists(_speed, min_size=1, max_size=3))
    speed = st.sampled_from(palette)
    split = instruments and joint and m > 1 and draw(st.booleans())
    kit: st.SearchStrategy[frozenset[str] | None]
    if split:  # one instrument per rover: a joint pair needs two rovers at one rock
        kit = st.sampled_from(INSTRUMENTS).map(lambda i: frozenset({i}))
    else:
        kit = st.none() | st.frozensets(st.sampled_from(INSTRUMENTS)) if instruments else st.none()
    rovers = tuple(Rover(f"r{k}", draw(_coord), draw(_coord), draw(speed), draw(kit)) for k in range(m))
    need = st.none() | st.sampled_from(INSTRUMENTS) if instruments else st.none()
    pairs = _joint_instruments(rovers) if split else []
    tasks: list[Task] = []
    while len(tasks) < n:
        x, y, d = draw(_coord), draw(_coord), draw(_duration)
        j = len(tasks)
        if pairs and len(tasks) + 2 <= n and draw(st.booleans()):
            a, b = draw(st.sampled_from(pairs))
            tasks.append(Task(f"t{j}", x, y, d, a, together=f"t{j + 1}"))
            tasks.append(Task(f"t{j + 1}", x, y, d, b, together=f"t{j}"))
            continue
        t = Task(f"t{j}", x, y, d, draw(need))
        if not allow_unassignable and not any(r.can_do(t) for r in rovers):
            t = Task(t.id, t.x, t.y, t.duration, None)
        tasks.append(t)
    return Problem(rovers, tuple(tasks), name="drawn")


@st.composite
def constrained_problems(draw: st.DrawFn, max_tasks: int = 7, max_rovers: int = 3) -> Problem:
    """Random problems under windows, shifts, end points and capacities (what the market plans: no joint tasks).

    Windows are tight (a few seconds) or wide (most of the horizon), shifts may
    end early (before a rover could do everything), capacities may bind
    (fewer tubes than tasks), and each rover's end is open, its start or a
    lander; some tasks may then fit no rover at all.
    """
    base = draw(problems(max_tasks=max_tasks, max_rovers=max_rovers, joint=False))
    horizon = draw(st.sampled_from([50.0, 200.0, 1000.0]))
    tight = draw(st.booleans())
    width = st.floats(0.0, 10.0) if tight else st.floats(horizon / 2, horizon)
    tasks = []
    for t in base.tasks:
        window = None
        if draw(st.booleans()):
            w = draw(width)
            start = draw(st.floats(0.0, max(0.0, horizon - w)))
            window = (start, start + w)
        tasks.append(replace(t, window=window, demand=float(draw(st.integers(0, 2)))))
    lander: tuple[float, float] = (50.0, 50.0)
    ends: st.SearchStrategy[str | tuple[float, float]] = st.sampled_from(["open", "return", lander])
    rovers = tuple(
        replace(
            r,
            shift=draw((st.none() if k else st.nothing()) | st.floats(horizon / 4, horizon).map(lambda e: (0.0, e))),
            end=draw(ends),
            capacity=draw(st.none() | st.integers(0, 4).map(float)),
        )
        for k, r in enumerate(base.rovers)
    )  # the first rover always has a shift: every draw is constrained
    return Problem(rovers, tuple(tasks), name="drawn-constrained")


@st.composite
def valid_plans(draw: st.DrawFn, problem: Problem) -> Plan:
    """A random valid plan: each assignable task once, on a capable rover, in random order."""
    routes: dict[str, list[str]] = {r.id: [] for r in problem.rovers}
    for j, t in enumerate(problem.tasks):
        able = [r.id for k, r in enumerate(problem.rovers) if problem.capable[k, j]]
        if able:
            routes[draw(st.sampled_from(able))].append(t.id)
    return Plan({r: tuple(draw(st.permutations(seq))) for r, seq in routes.items()})


@st.composite
def plans(draw: st.DrawFn, problem: Problem) -> Plan:
    """A random plan, valid or broken: dropped, doubled, unknown or misplaced tasks, unknown rovers."""
    routes = {r: list(seq) for r, seq in draw(valid_plans(problem)).routes.items()}
    rover_ids = [r.id for r in problem.rovers]
    for _ in range(draw(st.integers(0, 3))):
        how = draw(st.sampled_from(["drop", "double", "unknown_task", "unknown_rover", "move"]))
        rover = draw(st.sampled_from(rover_ids))
        if how == "drop" and routes[rover]:
            routes[rover].pop(draw(st.integers(0, len(routes[rover]) - 1)))
        elif how == "double" and problem.tasks:
            routes[rover].append(draw(st.sampled_from(problem.tasks)).id)
        elif how == "unknown_task":
            routes[rover].append("no-such-task")
        elif how == "unknown_rover":
            routes["no-such-rover"] = []
        elif how == "move" and routes[rover]:
            routes[draw(st.sampled_from(rover_ids))].append(routes[rover].pop())
    return Plan({r: tuple(seq) for r, seq in routes.items()})


def faults(max_loss: float = 0.6) -> st.SearchStrategy[Faults]:
    """Fault settings of the bus: none, or loss, duplication, delay and reordering."""
    return st.one_of(
        st.just(Faults()),
        st.builds(
            Faults,
            loss=st.sampled_from([0.0, 0.1, 0.3, max_loss]),
            duplicate=st.sampled_from([0.0, 0.2, 0.5]),
            delay=st.sampled_from([0.0, 0.5, 3.0, 12.0]),
            reorder=st.booleans(),
            seed=st.integers(0, 2**16),
        ),
    )


@st.composite
def market_configs(draw: st.DrawFn, iterations: int = 4) -> MarketConfig:
    """A market configuration: scheduler, epsilon, synchronisation, clearing, contracts and pricing
    (WHISTLING pricing only with the whistling scheduler, the only one that can)."""
    kind = draw(st.sampled_from(["insertion", "whistling"]))
    pricing = draw(st.sampled_from(PRICINGS)) if kind == "whistling" else "insertion"
    from marsmarket.scheduling.scheduler import SchedulerSpec
    from marsmarket.scheduling.whistling import WhistlingParams

    return MarketConfig(
        epsilon=draw(st.sampled_from([0.0, 0.01, 1.0])),
        scheduler=SchedulerSpec(kind, WhistlingParams(iterations=iterations)),  # type: ignore[arg-type]
        sync=draw(st.sampled_from(["round-robin", "async"])),
        clearing=draw(st.sampled_from(CLEARINGS)),
        contracts=draw(st.sampled_from(CONTRACTS)),
        pricing=pricing,
    )


# ------------------------------------------------------------ scenario files
def _json_safe(p: Problem) -> dict[str, Any]:
    from marsmarket.io import problem_to_dict

    return problem_to_dict(p)


def scenario_dicts(max_tasks: int = 5) -> st.SearchStrategy[dict[str, Any]]:
    """Valid scenario objects (as :func:`marsmarket.io.problem_to_dict` writes them)."""
    return problems(max_tasks=max_tasks, max_rovers=3, allow_unassignable=True).map(_json_safe)


Mutation = Callable[[dict[str, Any], Any], dict[str, Any]]


def _set(path: list[Any], value: Any) -> Mutation:
    def apply(d: dict[str, Any], _: Any) -> dict[str, Any]:
        cur: Any = d
        for key in path[:-1]:
            cur = cur[key]
        cur[path[-1]] = value
        return d

    return apply


def _delete(path: list[Any]) -> Mutation:
    def apply(d: dict[str, Any], _: Any) -> dict[str, Any]:
        cur: Any = d
        for key in path[:-1]:
            cur = cur[key]
        del cur[path[-1]]
        return d

    return apply


def _dup_rover(d: dict[str, Any], _: Any) -> dict[str, Any]:
    d["rovers"].append(dict(d["rovers"][0]))
    return d


#: ``name -> (mutation, must_fail)``; rover 0 always exists, task mutations need a task.
MUTATIONS: dict[str, tuple[Mutation, bool]] = {
    "no_rovers_key": (_delete(["rovers"]), True),
    "empty_rovers": (_set(["rovers"], []), True),
    "rovers_not_list": (_set(["rovers"], {"id": "r"}), True),
    "rover_not_table": (_set(["rovers", 0], 7), True),
    "rover_no_id": (_delete(["rovers", 0, "id"]), True),
    "rover_no_x": (_delete(["rovers", 0, "x"]), True),
    "rover_id_number": (_set(["rovers", 0, "id"], 12), True),
    "rover_id_empty": (_set(["rovers", 0, "id"], "  "), True),
    "rover_x_string": (_set(["rovers", 0, "x"], "3"), True),
    "rover_x_bool": (_set(["rovers", 0, "x"], True), True),
    "rover_x_nan": (_set(["rovers", 0, "x"], math.nan), True),
    "rover_y_inf": (_set(["rovers", 0, "y"], -math.inf), True),
    "rover_x_huge": (_set(["rovers", 0, "x"], 1e300), True),
    "rover_x_bigint": (_set(["rovers", 0, "x"], 10**400), True),
    "speed_zero": (_set(["rovers", 0, "speed"], 0.0), True),
    "speed_negative": (_set(["rovers", 0, "speed"], -1.0), True),
    "speed_list": (_set(["rovers", 0, "speed"], [1.0]), True),
    "instruments_string": (_set(["rovers", 0, "instruments"], "cam"), True),
    "instruments_numbers": (_set(["rovers", 0, "instruments"], [1, 2]), True),
    "instruments_nobody": (_set(["rovers", 0, "instruments"], []), False),
    "rover_extra_key": (_set(["rovers", 0, "colour"], "red"), True),
    "duplicate_rover": (_dup_rover, True),
    "top_extra_key": (_set(["weather"], "dusty"), True),
    "name_number": (_set(["name"], 5), True),
    "field_not_table": (_set(["field"], 3), True),
    "field_width_zero": (_set(["field", "width"], 0), True),
    "field_height_negative": (_set(["field", "height"], -10.0), True),
    "field_extra_key": (_set(["field", "depth"], 1.0), True),
    "tasks_not_list": (_set(["tasks"], "rocks"), True),
    "no_tasks_key": (_delete(["tasks"]), False),
    "rover_id_long": (_set(["rovers", 0, "id"], "r" * 300), True),
}

#: Mutations that need at least one task.
TASK_MUTATIONS: dict[str, tuple[Mutation, bool]] = {
    "task_no_id": (_delete(["tasks", 0, "id"]), True),
    "task_no_y": (_delete(["tasks", 0, "y"]), True),
    "duration_negative": (_set(["tasks", 0, "duration"], -5.0), True),
    "duration_nan": (_set(["tasks", 0, "duration"], math.nan), True),
    "duration_string": (_set(["tasks", 0, "duration"], "5 s"), True),
    "task_instrument_list": (_set(["tasks", 0, "instrument"], ["cam"]), True),
    "task_instrument_unknown": (_set(["tasks", 0, "instrument"], "laser-x"), False),
    "task_extra_key": (_set(["tasks", 0, "priority"], 1), True),
    "task_not_table": (_set(["tasks", 0], None), True),
    "task_x_inf": (_set(["tasks", 0, "x"], math.inf), True),
    "duplicate_task": (lambda d, _: {**d, "tasks": [*d["tasks"], dict(d["tasks"][0])]}, True),
}


@st.composite
def broken_scenarios(draw: st.DrawFn) -> tuple[dict[str, Any], str, bool]:
    """A scenario object with one or two mutations: ``(data, names, must_fail)``.

    ``must_fail`` is that of the last mutation, which nothing can undo.
    """
    d = json.loads(json.dumps(draw(scenario_dicts())))
    names, fail = [], False
    for _ in range(draw(st.integers(1, 2))):
        pool = dict(MUTATIONS, **TASK_MUTATIONS) if d.get("tasks") and isinstance(d["tasks"], list) else MUTATIONS
        name = draw(st.sampled_from(sorted(pool)))
        mutate, must = pool[name]
        try:
            d = mutate(d, None)
        except (KeyError, IndexError, TypeError, AttributeError):
            continue  # an earlier mutation removed or retyped what this one edits
        names.append(name)
        fail = must  # a later mutation may undo an earlier one (e.g. delete the broken table)
    return d, "+".join(names), fail


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return '"<none>"'  # TOML has no null


def to_toml(data: dict[str, Any]) -> str:
    """Write a (possibly broken) scenario object as TOML text, inline tables only.

    Examples
    --------
    >>> to_toml({"name": "x", "rovers": [{"id": "r", "x": 0.0, "y": 1}]})
    'name = "x"\\nrovers = [{"id" = "r", "x" = 0.0, "y" = 1}]\\n'
    """
    return "".join(
        f"{json.dumps(str(k))[1:-1] if str(k).isidentifier() else json.dumps(str(k))} = {_toml_value(v)}\n"
        for k, v in data.items()
    )
