"""Hypothesis strategies: small random problems, homogeneous or heterogeneous."""

from __future__ import annotations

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
