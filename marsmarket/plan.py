"""The :class:`Plan`: routes per rover, the one currency every part trades in.

A plan is only routes (rover id -> ordered task ids).  Its cost is never
stored: every cost is recomputed from the :class:`~marsmarket.problem.Problem`
so no number can be trusted from input.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

from marsmarket.errors import PlanError
from marsmarket.problem import Problem

__all__ = ["Plan", "PlanCost"]


@dataclass(frozen=True)
class PlanCost:
    """The recomputed costs of a plan.

    Attributes
    ----------
    total
        Min-sum cost: sum of route costs (travel time + durations), s.
    travel
        Sum of travel times only, s.
    makespan
        Largest route cost, s; with windows, shifts, end points or
        capacities the latest end time over rovers
        (:attr:`marsmarket.timing.RouteSchedule.end_time`: waiting, the shift
        start and the drive home count), as the ``makespan`` objective.
    routes
        Cost of each rover's route.
    """

    total: float
    travel: float
    makespan: float
    routes: Mapping[str, float]


@dataclass(frozen=True)
class Plan:
    """Routes per rover: ``{rover id: (task id, ...)}``.

    Rovers missing from ``routes`` have empty routes.  The plan is not checked
    against a problem when built (verify must be able to hold bad plans); the
    cost methods raise :class:`~marsmarket.errors.PlanError` on unknown ids.

    Examples
    --------
    >>> from marsmarket.problem import Problem, Rover, Task
    >>> p = Problem((Rover("r1", 0, 0), Rover("r2", 10, 0)), (Task("a", 3, 4), Task("b", 10, 1)))
    >>> plan = Plan({"r1": ["a"], "r2": ["b"]})
    >>> plan.cost(p), plan.makespan(p)
    (6.0, 5.0)
    """

    routes: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.routes, Mapping):
            raise PlanError("must be an object mapping rover ids to lists of task ids", field="routes")
        routes: dict[str, tuple[str, ...]] = {}
        for rover, seq in self.routes.items():
            if not isinstance(rover, str):
                raise PlanError(f"rover id must be a string, got {rover!r}", field="routes")
            if isinstance(seq, (str, bytes)) or not isinstance(seq, Iterable):
                raise PlanError("must be a list of task ids", field=f"routes.{rover}")
            items = tuple(seq)
            for i, t in enumerate(items):
                if not isinstance(t, str):
                    raise PlanError(f"task id must be a string, got {t!r}", field=f"routes.{rover}[{i}]")
            routes[rover] = items
        object.__setattr__(self, "routes", MappingProxyType(routes))

    # ------------------------------------------------------------- builders
    @classmethod
    def from_indices(cls, problem: Problem, routes: Sequence[Sequence[int]]) -> Plan:
        """Build a plan from per-rover lists of task indices (rover order).

        Examples
        --------
        >>> from marsmarket.problem import Problem, Rover, Task
        >>> p = Problem((Rover("r1", 0, 0),), (Task("a", 1, 0), Task("b", 2, 0)))
        >>> Plan.from_indices(p, [[1, 0]]).routes["r1"]
        ('b', 'a')
        """
        if len(routes) != problem.n_rovers:
            raise ValueError(f"routes: expected {problem.n_rovers} routes, got {len(routes)}")
        return cls(
            {r.id: tuple(problem.tasks[int(i)].id for i in seq) for r, seq in zip(problem.rovers, routes, strict=True)}
        )

    def route(self, rover: str) -> tuple[str, ...]:
        """The route of ``rover`` (empty when the plan does not name it)."""
        return self.routes.get(rover, ())

    def to_indices(self, problem: Problem) -> list[list[int]]:
        """Per-rover task indices in the problem's rover order.

        Raises
        ------
        PlanError
            On a rover or task id the problem does not know.
        """
        for rover in self.routes:
            if rover not in problem.rover_index:
                raise PlanError(f"unknown rover id {rover!r}", field="routes")
        out: list[list[int]] = []
        for r in problem.rovers:
            idx = []
            for i, t in enumerate(self.route(r.id)):
                j = problem.task_index.get(t)
                if j is None:
                    raise PlanError(f"unknown task id {t!r}", field=f"routes.{r.id}[{i}]")
                idx.append(j)
            out.append(idx)
        return out

    # ----------------------------------------------------------------- cost
    def evaluate(self, problem: Problem) -> PlanCost:
        """All costs of the plan, recomputed from ``problem``."""
        idx = self.to_indices(problem)
        costs = {r.id: problem.route_cost(k, seq) for k, (r, seq) in enumerate(zip(problem.rovers, idx, strict=True))}
        travel = sum(problem.route_travel(k, seq) for k, seq in enumerate(idx))
        makespan = max(costs.values(), default=0.0)
        if problem.constrained:  # waiting, a late shift start and the drive home count: the latest end time
            from marsmarket.timing import route_schedule

            makespan = max((route_schedule(problem, k, seq).end_time for k, seq in enumerate(idx)), default=0.0)
        return PlanCost(
            total=float(sum(costs.values())),
            travel=float(travel),
            makespan=float(makespan),
            routes=MappingProxyType(costs),
        )

    def cost(self, problem: Problem) -> float:
        """Min-sum cost (sum of route costs), recomputed from ``problem``."""
        return self.evaluate(problem).total

    def makespan(self, problem: Problem) -> float:
        """Min-max cost (the largest route cost)."""
        return self.evaluate(problem).makespan

    def assigned(self) -> list[str]:
        """All task ids in the plan, in rover then route order (duplicates kept)."""
        return [t for seq in self.routes.values() for t in seq]

    def to_json(self) -> dict[str, dict[str, list[str]]]:
        """The plan-file object ``{"routes": {...}}`` (docs/architecture.md, file formats)."""
        return {"routes": {r: list(seq) for r, seq in self.routes.items()}}
