"""Branch-and-cut on highspy: arc MIP with lazily added subtour cuts.

Data -> variables -> constraints -> objective -> solve -> check -> extract:

1. The model of :mod:`marsmarket.solvers._formulation`: arc variables of
   :mod:`marsmarket.solvers._arcs` (aggregated for identical rovers,
   rover-indexed otherwise or for min-max), degree rows, and for min-max a
   makespan column ``T`` with one row ``cost_k(x) - T <= 0`` per rover; on a
   problem with windows, shifts, end points or capacities the constrained
   model of :mod:`marsmarket.solvers._timed` (start times, tight big-M
   precedence rows, capacity rows, return arcs, ``makespan``/``weighted``).
2. LP rounds: the LP relaxation is solved and fractional subtour cuts are
   separated by minimum cut (:mod:`marsmarket.solvers._separation`) and added as rows,
   until none is violated.
3. Reduced-cost fixing: with the LP's reduced costs and the best plan's
   value, arcs that cannot be in a better plan get upper bound 0 (valid for
   every objective: the LP is a relaxation of the same model; after the
   first LP rounds, the pairs of tasks still joined both ways also get
   ``x_ij + x_ji <= 1``).
4. The MIP is solved.  When HiGHS's incumbent has a task-only cycle the run
   is interrupted; the cycles of every incumbent of the run are cut off and
   the loop goes back to 2.  A run ending optimal on a plan without cycles
   is optimal for the full model (every row added and every arc fixed is
   valid); it counts as proven only when the plan's own value, recomputed
   from the Problem, meets the bound.

Every MIP run is warm-started with the best feasible plan known (a cut
never removes a real plan; :func:`marsmarket.solvers._common.run_mip` works around
two HiGHS 1.16 presolve defects), and a solution with cycles is repaired by
cheapest insertion into a feasible plan (feasible insertion,
:mod:`marsmarket.feasible`, on the constrained model), so a time
limit still leaves a plan.  On the constrained model a plan is kept, and
a proof accepted, only when :mod:`marsmarket.timing` finds it feasible; a
MIP HiGHS proves infeasible is reported so (``RawSolution.infeasible``).
HiGHS (1.16) cannot add rows from a callback, hence the restarts.

Limits: the time limit is kept on the wall clock (the interrupt callback
stops a MIP run once it passes, and a run starts only when the budget covers
the setup HiGHS cannot interrupt, :meth:`_BranchAndCut.setup_estimate`), and
a MIP run stops once the process has grown :data:`~marsmarket.solvers._common.MIP_MEMORY_MB`
beyond its size at the run's start, keeping its plan and bound (``RawSolution.note``).
"""

from __future__ import annotations

import logging
import time

import highspy
import numpy as np
from highspy.highs import HighsCallbackEvent

from marsmarket.feasible import feasible_repair, routes_feasible
from marsmarket.insertion import insertion_costs
from marsmarket.problem import Problem
from marsmarket.solvers._arcs import ArcModel, cut_row, degree_rows, routes_from_values, subtours
from marsmarket.solvers._common import (
    MIP_MEMORY_MB,
    Deadline,
    RawSolution,
    add_rows,
    new_highs,
    routes_value,
    rss_mb,
    run_mip,
)
from marsmarket.solvers._formulation import formulation, resolve_objective
from marsmarket.solvers._separation import add_two_cycle_cuts, fractional_cuts

__all__ = ["solve_highs"]

log = logging.getLogger("marsmarket")

_ROOT_ROUNDS = 40
_MAX_ITER = 500
#: CPU seconds per free arc of a MIP run's setup (presolve, the start's check, clique and probing work) before
#: HiGHS first polls and can be stopped: 11.9 s CPU on 160k free arcs at 500 x 20, 10^6 arcs ~50 s over before.
_MIP_SETUP_PER_ARC = 7.5e-5


def _repair(problem: Problem, routes: list[list[int]], objective: str) -> list[list[int]]:
    """Complete partial routes: insert each missing task where it raises the objective least.

    Missing tasks are taken in index order; each goes to the capable rover
    and position with the smallest increase of its route cost (min-sum) or
    of the resulting route cost (min-max); ties to the lowest rover index.
    """
    out = [list(r) for r in routes]
    costs = np.array([problem.route_cost(k, r) for k, r in enumerate(out)])
    seen = {t for r in out for t in r}
    for t in (t for t in range(problem.n_tasks) if t not in seen):
        rovers = np.flatnonzero(problem.capable[:, t])
        best: tuple[float, int, int] | None = None
        for k in rovers.tolist():
            delta, pos = insertion_costs(problem, k, out[k], [t])
            key = float(costs[k] + delta[0]) if objective == "minmax" else float(delta[0])
            if best is None or key < best[0] - 1e-12:
                best = (key, k, int(pos[0]))
        if best is None:  # solve_exact refuses unassignable tasks first: only a direct call gets here
            raise ValueError(f"task index {t} has no capable rover")
        _, k, at = best
        out[k].insert(at, t)
        costs[k] = problem.route_cost(k, out[k])
    return out


def _add_cut(h: highspy.Highs, arcs: ArcModel, s: list[int]) -> None:
    cols, vals, lo, hi = cut_row(arcs, s)
    h.addRow(lo, hi, cols.size, cols.astype(np.int32), vals)


class _BranchAndCut:
    """The HiGHS model and what the loop knows: best plan, bound, root duals, fixed arcs."""

    def __init__(
        self, problem: Problem, objective: str, seed: int, incumbent: list[list[int]] | None, deadline: Deadline
    ) -> None:
        problem, objective, timed = resolve_objective(problem, objective)
        self.problem, self.objective, self.deadline = problem, objective, deadline
        self.form = form = formulation(problem, objective, timed)
        self.arcs = arcs = form.arcs
        nv = self.nv = arcs.n_arcs
        a, lo, hi = degree_rows(arcs)
        h = self.h = new_highs()
        h.setOptionValue("random_seed", int(seed))
        h.setOptionValue("mip_rel_gap", 1e-9)
        h.setOptionValue("mip_abs_gap", 1e-9)
        # variables: arcs in [0, 1], then the formulation's own (min-max T; start times, T)
        self.cost = form.cost
        starts = np.zeros(nv + 1, np.int32)
        h.addCols(nv, form.cost[:nv], np.zeros(nv), np.ones(nv), 0, starts, np.zeros(0, np.int32), np.zeros(0))
        extra = form.n_columns - nv
        if extra:
            h.addCols(
                extra, form.cost[nv:], form.lower, form.upper, 0, np.zeros(extra + 1, np.int32),
                np.zeros(0, np.int32), np.zeros(0),
            )  # fmt: skip
        # constraints: degree rows, then the formulation's (route cost <= T; time, capacity, makespan rows)
        add_rows(h, a, lo, hi)
        add_rows(h, form.rows, form.row_lower, form.row_upper)
        self.best: list[list[int]] | None = None
        self.best_value = np.inf
        if incumbent is not None and self._usable(incumbent):
            self.best, self.best_value = incumbent, routes_value(problem, incumbent, objective)
        self.bound = -np.inf
        self.infeasible = False  # HiGHS proved the MIP infeasible
        self.root: tuple[float, np.ndarray] | None = None  # value and reduced costs of the last optimal LP
        self.fixed = np.zeros(nv, dtype=bool)
        self.cycles: list[list[int]] = []  # cycles of the solutions HiGHS found in the current MIP run
        self.rss0 = rss_mb()  # the process before a MIP run; the run may add MIP_MEMORY_MB
        self.capped = False  # a MIP run was stopped at the memory cap
        self.cpu0 = time.process_time()
        self.setup = 0.0  # the longest wall time a MIP run took to its first poll (HiGHS cannot stop before)
        self.run_start: float | None = None  # wall clock of the current MIP run, until its first poll
        self.run_cpu = 0.0
        h.cbMipImprovingSolution.subscribe(self._on_solution)
        h.cbMipInterrupt.subscribe(self._on_poll)

    def _usable(self, routes: list[list[int]]) -> bool:
        """Whether ``routes`` may be kept: on the constrained model, feasible for marsmarket.timing."""
        return not self.form.timed or routes_feasible(self.problem, routes)

    def _time(self) -> None:
        # HiGHS's time_limit is on its own clock, which runs on across run() calls
        rem = self.deadline.remaining()
        limit = highspy.kHighsInf if rem is None else self.h.getRunTime() + max(rem, 1e-3)
        self.h.setOptionValue("time_limit", limit)

    def _on_solution(self, event: HighsCallbackEvent) -> None:
        self.cycles.extend(subtours(self.arcs, np.asarray(event.data_out.mip_solution)[: self.nv]))

    def _on_poll(self, event: HighsCallbackEvent) -> None:
        # HiGHS's incumbent has a cycle: the rest of this run would only prove a
        # plan we cannot use; stop, cut the cycle off and start again.  Also stop
        # on the wall clock (HiGHS's own time limit is kept only loosely on large
        # models) and at the memory cap.  (The flag outlives a run, so it is always set.)
        if self.run_start is not None:
            self.setup = max(self.setup, time.perf_counter() - self.run_start)
            log.debug("highs: MIP setup %.2f s wall, %.2f s CPU", self.setup, time.process_time() - self.run_cpu)
            self.run_start = None
        if not self.capped and rss_mb() - self.rss0 > MIP_MEMORY_MB:
            self.capped = True
            log.info("highs: MIP stopped at the memory cap (%d MiB of growth)", MIP_MEMORY_MB)
        event.interrupt(bool(self.cycles) or self.capped or self.deadline.expired())

    def offer(self, routes: list[list[int]]) -> None:
        """Keep ``routes`` if it beats the best plan, and fix arcs with the better value."""
        if not self._usable(routes):
            return
        value = routes_value(self.problem, routes, self.objective)
        if value < self.best_value - 1e-12 or self.best is None:
            self.best, self.best_value = routes, value
            self.fix_arcs()

    def setup_estimate(self) -> float:
        """Wall seconds the next MIP run needs before HiGHS first polls (and can be stopped).

        The longest setup measured in this solve, or, before the first run,
        :data:`_MIP_SETUP_PER_ARC` CPU seconds per free arc scaled by how much
        slower than CPU time the wall clock has run so far (a shared machine).
        """
        cpu = time.process_time() - self.cpu0
        slowdown = max(1.0, self.deadline.elapsed() / cpu) if cpu > 0 else 1.0
        return max(self.setup, _MIP_SETUP_PER_ARC * int((~self.fixed).sum()) * slowdown)

    def lp_rounds(self) -> None:
        """Solve the LP relaxation, adding fractional subtour cuts, until none is violated."""
        h, nv = self.h, self.nv
        h.changeColsIntegrality(nv, np.arange(nv, dtype=np.int32), np.full(nv, highspy.HighsVarType.kContinuous))
        for rnd in range(_ROOT_ROUNDS):
            if self.deadline.expired():
                return
            self._time()
            h.run()
            if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
                log.debug("highs LP round %d: %s", rnd, h.getModelStatus())
                return
            lp = float(h.getInfo().objective_function_value)
            self.bound = max(self.bound, lp)
            sol = h.getSolution()
            self.root = (lp, np.asarray(sol.col_dual)[:nv])
            cuts = fractional_cuts(self.arcs, np.asarray(sol.col_value)[:nv])
            log.debug(
                "highs LP round %d: %.4f, %d cuts",
                rnd,
                lp,
                len(cuts),
                extra={"highs_bound": self.bound, "highs_best": self.best_value},
            )
            if not cuts:
                return
            for s in cuts:
                _add_cut(h, self.arcs, s)

    def fix_arcs(self) -> None:
        """Reduced-cost fixing: by LP duality every plan using arc a costs at least
        LP + rc_a, so arcs with LP + rc_a above the best plan's value are in no
        better plan (nor in an optimal one): their upper bound becomes 0."""
        if self.root is None or not np.isfinite(self.best_value):
            return
        lp, rc = self.root
        drop = ~self.fixed & (rc > self.best_value - lp + 1e-7 * max(1.0, abs(self.best_value)))
        if drop.any():
            idx = np.flatnonzero(drop).astype(np.int32)
            self.h.changeColsBounds(idx.size, idx, np.zeros(idx.size), np.zeros(idx.size))
            self.fixed[drop] = True
            log.debug("highs: %d of %d arcs fixed to 0 (best %.4f)", self.fixed.sum(), self.nv, self.best_value)

    def mip(self) -> tuple[list[list[int]] | None, bool]:
        """One MIP run from the best plan: ``(cycles to cut, proven)``; ``None`` when it gave nothing."""
        h, nv = self.h, self.nv
        h.changeColsIntegrality(nv, np.arange(nv, dtype=np.int32), np.full(nv, highspy.HighsVarType.kInteger))
        self._time()
        self.cycles = []
        self.rss0 = rss_mb()
        start = None if self.best is None else self.form.point(self.best)
        self.run_start, self.run_cpu = time.perf_counter(), time.process_time()
        run_mip(h, self.cost, start)
        self.run_start = None
        status, info = h.getModelStatus(), h.getInfo()
        if status == highspy.HighsModelStatus.kInfeasible:
            self.infeasible = True
            return [], False
        if np.isfinite(info.mip_dual_bound):
            self.bound = max(self.bound, float(info.mip_dual_bound))
        if info.primal_solution_status != 2:  # no feasible MIP solution
            return None, False
        x = np.asarray(h.getSolution().col_value)[:nv]
        cycles = subtours(self.arcs, x)
        routes = routes_from_values(self.arcs, x)
        log.debug(
            "highs MIP: %s, cycles of %s, bound %.4f",
            status,
            [len(c) for c in cycles],
            self.bound,
            extra={"highs_bound": self.bound, "highs_best": self.best_value},
        )
        if not cycles and status == highspy.HighsModelStatus.kInterrupt and self.cycles:
            # stopped on an earlier incumbent's cycle: cut those and go again
            self.offer(routes)
            return sorted({tuple(sorted(c)) for c in self.cycles}), False  # type: ignore[misc]
        if not cycles:
            # proven: HiGHS says optimal and, checked on our own numbers, the plan meets the bound
            value = routes_value(self.problem, routes, self.objective)
            proven = status == highspy.HighsModelStatus.kOptimal
            if proven and value > self.bound + 1e-6 * max(1.0, abs(value)):
                log.warning("highs: optimal status but plan %.6g above bound %.6g; not proven", value, self.bound)
                proven = False
            if proven and not self._usable(routes):
                # within HiGHS's tolerances, not within marsmarket.timing's: no proof on our own numbers
                log.warning("highs: optimal plan breaks a window, shift or capacity by round-off; not proven")
                proven = False
            if proven:
                self.best, self.best_value = routes, value
            else:
                self.offer(routes)
            return [], proven
        repaired = (
            feasible_repair(self.problem, routes, self.objective)
            if self.form.timed
            else _repair(self.problem, routes, self.objective)
        )
        if repaired is not None:
            self.offer(repaired)
        return sorted({tuple(sorted(c)) for c in [*cycles, *self.cycles]}), False  # type: ignore[misc]


def solve_highs(
    problem: Problem,
    objective: str = "minsum",
    time_limit: float | None = None,
    seed: int = 0,
    incumbent: list[list[int]] | None = None,
) -> RawSolution:
    """Solve to optimality (or the time limit) with HiGHS branch-and-cut.

    Parameters
    ----------
    problem
        A feasible problem with at least one task.
    objective
        ``"minsum"`` or ``"minmax"``; on a timed problem ``"minsum"``, ``"makespan"``
        or ``"weighted"`` (:func:`~marsmarket.solvers._formulation.resolve_objective`).
    time_limit
        Wall seconds for the whole loop, or ``None``.
    seed
        HiGHS random seed.
    incumbent
        A feasible plan (index routes) to start from.

    Returns
    -------
    RawSolution
        Routes (or ``None``), a valid lower bound and whether it is proven
        (``infeasible``: HiGHS proved that no plan exists).

    References
    ----------
    .. [1] G. Dantzig, R. Fulkerson and S. Johnson, "Solution of a Large-Scale Traveling-Salesman Problem", *Journal
           of the Operations Research Society of America* 2(4):393-410, 1954.
    .. [2] M. Padberg and G. Rinaldi, "A Branch-and-Cut Algorithm for the Resolution of Large-Scale Symmetric
           Traveling Salesman Problems", *SIAM Review* 33(1):60-100, 1991.
    """
    deadline = Deadline(time_limit)
    bc = _BranchAndCut(problem, objective, seed, incumbent, deadline)
    proven = False
    for it in range(_MAX_ITER):
        if deadline.expired():
            break
        bc.lp_rounds()
        bc.fix_arcs()
        if it == 0 and not deadline.expired():
            add_two_cycle_cuts(bc.h, bc.arcs, bc.fixed, None if bc.root is None else bc.root[1])
        rem = deadline.remaining()
        if rem is not None and rem < bc.setup_estimate():
            # HiGHS cannot be stopped before its MIP setup ends (on 10^6 arcs it
            # ran ~50 s over the limit): start a run only when the budget covers it
            log.debug("highs: %.1f s left, too little for a MIP run on %d free arcs", rem, (~bc.fixed).sum())
            break
        cycles, proven = bc.mip()
        if not cycles or bc.capped:
            break
        for c in cycles:
            _add_cut(bc.h, bc.arcs, list(c))
    bc.h.cbMipImprovingSolution.clear()
    bc.h.cbMipInterrupt.clear()
    if bc.infeasible:
        return RawSolution(None, np.inf, False, "highs", infeasible=True)
    bound = bc.bound
    if bc.best is not None:
        bound = min(bound, bc.best_value)
    note = f"stopped at the memory cap ({MIP_MEMORY_MB} MiB of MIP growth)" if bc.capped and not proven else ""
    return RawSolution(bc.best, bound, proven, "highs", note=note)
