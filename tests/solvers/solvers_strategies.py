"""Hypothesis strategies: small random problems, homogeneous or heterogeneous."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import strategies as st

from marsmarket.problem import Problem, Rover, Task

coord = st.floats(0, 100, allow_nan=False).map(lambda x: round(x, 3))


@st.composite
def problems(draw: st.DrawFn, max_tasks: int = 7, max_rovers: int = 3, hetero: bool = False) -> Problem:
    """A random problem; ``hetero`` draws speeds and instruments per rover."""
    m = draw(st.integers(1, max_rovers))
    n = draw(st.integers(1, max_tasks))
    instruments = ["cam", "drill"]
    rovers = []
    for k in range(m):
        speed = draw(st.sampled_from([0.5, 1.0, 2.0])) if hetero else 1.0
        carried = frozenset(draw(st.lists(st.sampled_from(instruments), unique=True))) if hetero and k > 0 else None
        rovers.append(Rover(f"r{k}", draw(coord), draw(coord), speed, carried))
    tasks = []
    for j in range(n):
        need = draw(st.sampled_from([None, *instruments])) if hetero else None
        tasks.append(Task(f"t{j}", draw(coord), draw(coord), draw(st.sampled_from([0.0, 5.0])), need))
    return Problem(tuple(rovers), tuple(tasks))


def assert_valid_plan(problem: Problem, plan) -> None:  # type: ignore[no-untyped-def]
    """Every task exactly once, each on a rover that can do it."""
    idx = plan.to_indices(problem)
    assert sorted(t for r in idx for t in r) == list(range(problem.n_tasks))
    for k, route in enumerate(idx):
        assert all(problem.capable[k, t] for t in route)


_OBJECTIVES = ("minsum", "makespan", "weighted")


def timed_problem(seed: int, max_tasks: int = 5, max_rovers: int = 3, twins: bool = False) -> Problem:
    """A tiny random problem with every constraint of issue 27 drawn from ``seed``.

    Windows on about 60 % of tasks, shifts and capacities on about 60 % of
    rovers, ends open / return / lander in equal parts, demands 0-2, two
    speeds, instruments on some tasks and rovers, and the objective cycling
    through ``minsum``, ``makespan``, ``weighted`` (alpha 0.5) with the seed.
    ``twins``: every rover a copy of the first (interchangeable rovers, one depot).
    """
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, max_tasks + 1)), int(rng.integers(1, max_rovers + 1))
    tasks = []
    for j in range(n):
        window = None
        if rng.random() < 0.6:
            opens = float(rng.uniform(0, 30))
            window = (opens, opens + float(rng.uniform(5, 40)))
        tasks.append(
            Task(
                f"t{j}", float(rng.uniform(0, 20)), float(rng.uniform(0, 20)), float(rng.uniform(0, 3)),
                "cam" if rng.random() < 0.15 else None, window=window, demand=float(rng.integers(0, 3)),
            )
        )  # fmt: skip
    rovers = []
    for k in range(m):
        shift = (float(rng.uniform(0, 5)), float(rng.uniform(30, 90))) if rng.random() < 0.6 else None
        end: str | tuple[float, float] = ("open", "return", "lander")[int(rng.integers(0, 3))]
        if end == "lander":
            end = (float(rng.uniform(0, 20)), float(rng.uniform(0, 20)))
        capacity = float(rng.integers(1, 5)) if rng.random() < 0.6 else None
        carried = frozenset({"drill"}) if k > 0 and rng.random() < 0.3 else None
        rovers.append(
            Rover(
                f"r{k}", float(rng.uniform(0, 20)), float(rng.uniform(0, 20)), float(rng.choice([1.0, 1.5])), carried,
                shift=shift, end=end, capacity=capacity,
            )
        )  # fmt: skip
    if twins:
        rovers = [dataclasses.replace(rovers[0], id=f"r{k}") for k in range(m)]
    return Problem(tuple(rovers), tuple(tasks), objective=_OBJECTIVES[seed % 3], alpha=0.5)


@st.composite
def timed_problems(draw: st.DrawFn, max_tasks: int = 8, max_rovers: int = 3) -> Problem:
    """A random constrained problem: tight or wide windows, shifts that end early or late, capacities that bind.

    Each task has no window, a tight one (5-15 s) or a wide one (up to 200 s)
    opening in the first 100 s, and a demand of 0-2; each rover may have a
    shift (starting in the first 20 s, ending after 40-300 s), an open,
    returning or lander end, a capacity of 1-4, and speed 1 or 2.
    """
    m = draw(st.integers(1, max_rovers))
    n = draw(st.integers(1, max_tasks))
    tasks = []
    for j in range(n):
        kind = draw(st.sampled_from(["none", "tight", "wide"]))
        window = None
        if kind != "none":
            opens = draw(st.floats(0, 100).map(lambda x: round(x, 1)))
            width = draw(st.floats(5, 15) if kind == "tight" else st.floats(15, 200))
            window = (opens, opens + round(width, 1))
        duration = draw(st.sampled_from([0.0, 2.0, 5.0]))
        demand = float(draw(st.integers(0, 2)))
        tasks.append(Task(f"t{j}", draw(coord), draw(coord), duration, window=window, demand=demand))
    rovers = []
    for k in range(m):
        shift = None
        if draw(st.booleans()):
            start = draw(st.floats(0, 20).map(lambda x: round(x, 1)))
            shift = (start, start + draw(st.sampled_from([40.0, 120.0, 300.0])))
        end: str | tuple[float, float] = draw(st.sampled_from(["open", "return", "lander"]))
        if end == "lander":
            end = (draw(coord), draw(coord))
        capacity = draw(st.one_of(st.none(), st.integers(1, 4).map(float)))
        speed = draw(st.sampled_from([1.0, 2.0]))
        rovers.append(Rover(f"r{k}", draw(coord), draw(coord), speed, shift=shift, end=end, capacity=capacity))
    objective = draw(st.sampled_from(["minsum", "makespan", "weighted"]))
    return Problem(tuple(rovers), tuple(tasks), objective=objective, alpha=draw(st.sampled_from([0.0, 0.5, 1.0])))
