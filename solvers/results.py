"""The result types of the solvers: one :class:`SolveResult` for every plan, and a bound.

Every solver answer, exact or heuristic, rover plan or TSPLIB tour, is a
:class:`SolveResult` carrying its plan, recomputed objective, best lower
bound and gap; :class:`BoundResult` is a lower bound alone.
``gap`` follows :func:`marsmarket.gap.relative_gap`: ``(objective - bound) / bound``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from marsmarket.gap import relative_gap
from marsmarket.plan import Plan

__all__ = ["STATUSES", "BoundResult", "SolveResult"]

#: Allowed values of ``status``.
STATUSES = ("optimal", "feasible", "infeasible", "unknown")


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.6g}"


def _finite(x: float | None) -> float | None:
    return x if x is None or math.isfinite(x) else None


@dataclass(frozen=True)
class SolveResult:
    """The answer of every solver (:func:`~marsmarket.solvers.solve`, :func:`~.solve_exact`, the peers, TSPLIB).

    Attributes
    ----------
    status
        ``"optimal"`` (proven), ``"feasible"`` (a plan, not proven optimal),
        ``"infeasible"`` (some task no rover can do) or ``"unknown"`` (no plan).
    plan
        The best plan found, or ``None`` (always ``None`` for a TSPLIB tour).
    objective
        Its min-sum or min-max cost recomputed from the Problem (the tour
        length for a TSPLIB tour), or ``None`` without one.
    bound
        A proven lower bound on the optimum, or ``None`` when none is known
        (heuristic peers, infeasible problems).
    gap
        ``(objective - bound) / bound`` (:func:`marsmarket.gap.relative_gap`),
        or ``None`` without a plan or a bound.
    runtime
        Wall seconds.
    method
        ``"exact"``, ``"routing"``, ``"ssi"``, ``"tessi"``, ``"tessiduo"``, ``"pyvrp"`` or ``"tsplib"``.
    backend
        What ran: ``"highs"``, ``"cpsat"``, ``"cvxpy"``, ``"subsets"``, ``"none"``,
        or the method's own name for a heuristic.
    sense
        The objective: ``"minsum"``, ``"minmax"``, ``"makespan"`` or ``"weighted"``.
    message
        Why there is no plan or no proof (e.g. the tasks no rover can do), else ``""``.
    tour
        A TSPLIB closed tour (0-based city order), else ``None``.
    unallocated
        ``(task id, why)`` of every task an auction left off its plan
        (:mod:`~marsmarket.solvers.tessi`, :mod:`~marsmarket.solvers.ssi`), in task order; empty otherwise.

    Examples
    --------
    >>> r = SolveResult.heuristic(Plan({"r": ["a"]}), 5.0, 0.01, "ssi")
    >>> r.status, r.cost(), r.gap
    ('feasible', 5.0, None)
    """

    status: str
    plan: Plan | None
    objective: float | None
    bound: float | None
    gap: float | None
    runtime: float
    method: str
    backend: str
    sense: str = "minsum"
    message: str = ""
    tour: tuple[int, ...] | None = None
    unallocated: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status: must be one of {STATUSES}, got {self.status!r}")

    @classmethod
    def bounded(
        cls,
        status: str,
        plan: Plan | None,
        objective: float | None,
        bound: float | None,
        runtime: float,
        method: str,
        backend: str,
        sense: str = "minsum",
        message: str = "",
        tour: tuple[int, ...] | None = None,
    ) -> SolveResult:
        """A result whose gap is computed from ``objective`` and ``bound`` (non-finite bounds become ``None``)."""
        b = _finite(bound)
        return cls(
            status, plan, objective, b, relative_gap(objective, b), runtime, method, backend, sense, message, tour
        )

    @classmethod
    def heuristic(cls, plan: Plan, objective: float, runtime: float, method: str, sense: str = "minsum") -> SolveResult:
        """A peer heuristic's plan: status ``"feasible"``, no bound, no gap."""
        return cls("feasible", plan, objective, None, None, runtime, method, method, sense)

    def cost(self) -> float | None:
        """The recomputed objective value (``None`` without a plan)."""
        return self.objective

    def summary(self) -> str:
        """One line: method/back end, status, objective, bound, gap, time."""
        gap = "-" if self.gap is None else f"{100 * self.gap:.4f}%"
        what = self.method if self.backend in (self.method, "") else f"{self.method}/{self.backend}"
        text = (
            f"{what}: {self.status} {self.sense}={_fmt(self.objective)} "
            f"bound={_fmt(self.bound)} gap={gap} time={self.runtime:.3f}s"
        )
        return f"{text} ({self.message})" if self.message else text

    def __str__(self) -> str:
        return self.summary()

    def to_json(self) -> dict[str, object]:
        """A JSON-ready dict (plan as the plan-file object; every number finite or ``None``).

        With a plan, also ``allocated`` (the number of tasks on its routes)
        and ``unallocated`` (task id -> why it is on no route).

        Examples
        --------
        >>> r = SolveResult("unknown", Plan({"r": ["a"]}), None, None, None, 0.0, "tessi", "tessi",
        ...                 unallocated=(("b", "fits no route"),))
        >>> d = r.to_json()
        >>> d["allocated"], d["unallocated"]
        (1, {'b': 'fits no route'})
        """
        out: dict[str, object] = {
            "status": self.status,
            "cost": _finite(self.objective),
            "sense": self.sense,
            "bound": _finite(self.bound),
            "gap": _finite(self.gap),
            "runtime": self.runtime,
            "method": self.method,
            "backend": self.backend,
            "message": self.message,
            "plan": None if self.plan is None else self.plan.to_json(),
        }
        if self.plan is not None:
            out["allocated"] = sum(len(seq) for seq in self.plan.routes.values())
            out["unallocated"] = dict(self.unallocated)
        if self.tour is not None:
            out["tour"] = [int(c) + 1 for c in self.tour]  # TSPLIB numbers cities from 1
        return out


@dataclass(frozen=True)
class BoundResult:
    """A lower bound on the min-sum optimum: ``value``, ``method``, ``runtime``."""

    value: float
    method: str
    runtime: float

    def summary(self) -> str:
        """One line."""
        return f"bound {self.method}={self.value:.6g} time={self.runtime:.3f}s"

    def __str__(self) -> str:
        return self.summary()
