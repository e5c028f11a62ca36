"""Result dataclasses: every solver answer carries its plan, bound and gap."""

from __future__ import annotations

import math
from dataclasses import dataclass

from marsmarket.plan import Plan

__all__ = ["STATUSES", "BoundResult", "ExactResult", "HeuristicResult", "SolveResult", "relative_gap"]

#: Allowed values of ``status``.
STATUSES = ("optimal", "feasible", "infeasible", "unknown")


def relative_gap(objective: float | None, bound: float) -> float | None:
    """``(objective - bound) / objective``, 0 for a zero objective, ``None`` without a plan.

    Examples
    --------
    >>> relative_gap(100.0, 90.0)
    0.1
    >>> relative_gap(None, 3.0) is None
    True
    """
    if objective is None:
        return None
    if not math.isfinite(bound):
        return math.inf
    if objective <= 0.0:
        return 0.0 if bound >= objective - 1e-12 else math.inf
    return max(0.0, (objective - bound) / objective)


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.6g}"


@dataclass(frozen=True)
class ExactResult:
    """Answer of :func:`solvers.solve_exact`.

    Attributes
    ----------
    status
        ``"optimal"`` (proven), ``"feasible"`` (a plan, not proven),
        ``"infeasible"`` (some task no rover can do) or ``"unknown"``.
    plan
        The best plan found, or ``None``.
    objective
        Its min-sum or min-max cost recomputed from the Problem, or ``None``.
    bound
        A valid lower bound on the optimum (``-inf`` when none is known,
        ``inf`` when infeasible).
    gap
        ``(objective - bound) / objective``, or ``None`` without a plan.
    runtime
        Wall seconds.
    backend
        The back end that ran: ``"highs"``, ``"cvxpy"``, ``"cpsat"``, ``"subsets"`` or ``"none"``.
    sense
        ``"minsum"`` or ``"minmax"``.
    message
        Why there is no plan (e.g. the tasks no rover can do), else ``""``.
    """

    status: str
    plan: Plan | None
    objective: float | None
    bound: float
    gap: float | None
    runtime: float
    backend: str
    sense: str = "minsum"
    message: str = ""

    def cost(self) -> float | None:
        """The recomputed objective value (``None`` without a plan)."""
        return self.objective

    def summary(self) -> str:
        """One line: status, objective, bound, gap, time, back end."""
        gap = "-" if self.gap is None else f"{100 * self.gap:.4f}%"
        text = (
            f"{self.status} {self.sense}={_fmt(self.objective)} bound={_fmt(self.bound)} gap={gap} "
            f"time={self.runtime:.3f}s backend={self.backend}"
        )
        return f"{text} ({self.message})" if self.message else text

    def __str__(self) -> str:
        return self.summary()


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


@dataclass(frozen=True)
class HeuristicResult:
    """A plan from a peer heuristic (routing, SSI, PyVRP); no optimality claim."""

    plan: Plan
    cost: float
    runtime: float
    method: str
    sense: str = "minsum"

    def summary(self) -> str:
        """One line."""
        return f"{self.method} {self.sense}={self.cost:.6g} time={self.runtime:.3f}s"

    def __str__(self) -> str:
        return self.summary()


@dataclass(frozen=True)
class SolveResult:
    """The uniform answer of :func:`solvers.solve` (for the CLI)."""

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

    def cost(self) -> float | None:
        """The recomputed objective value."""
        return self.objective

    def summary(self) -> str:
        """One line."""
        gap = "-" if self.gap is None else f"{100 * self.gap:.4f}%"
        text = (
            f"{self.method}/{self.backend}: {self.status} {self.sense}={_fmt(self.objective)} "
            f"bound={_fmt(self.bound)} gap={gap} time={self.runtime:.3f}s"
        )
        return f"{text} ({self.message})" if self.message else text

    def __str__(self) -> str:
        return self.summary()

    def to_json(self) -> dict[str, object]:
        """A JSON-ready dict (plan as the plan-file object)."""
        return {
            "status": self.status,
            "objective": self.objective,
            "sense": self.sense,
            "bound": self.bound if self.bound is None or math.isfinite(self.bound) else None,
            "gap": self.gap if self.gap is None or math.isfinite(self.gap) else None,
            "runtime": self.runtime,
            "method": self.method,
            "backend": self.backend,
            "message": self.message,
            "plan": None if self.plan is None else self.plan.to_json(),
        }
