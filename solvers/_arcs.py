"""The arc graph shared by the MIP back ends (HiGHS direct and cvxpy).

Nodes are numbered ``0..n-1`` for tasks, ``n..n+m-1`` for rover starts and
``n+m`` for one shared sink.  An arc into task ``j`` costs the leg's travel
time plus ``j``'s duration; arcs into the sink cost 0 (the route is an open
path that ends at its last task).

Two variants:

* **aggregated** (``per_rover=False``): one variable per arc; valid when every
  rover has the same speed and can do every task (the Mars field).  The
  rover is told by the start node a path leaves from.
* **rover-indexed** (``per_rover=True``): one variable per (rover, arc) the
  rover may use, with flow conservation per rover so a task is entered and
  left by the same rover.  Needed for heterogeneous speeds or instruments
  and for min-max (a route-cost row per rover).

Subtour elimination is stated on the aggregated arc values in both variants:
an integer solution in which every task has in- and out-degree one (per
rover) decomposes into rover paths plus task-only cycles, and the cut
``sum(arcs inside S) <= |S| - 1`` removes a cycle on ``S``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from marsmarket.problem import Problem

__all__ = ["ArcModel", "build_arcs", "cut_row", "degree_rows", "needs_per_rover", "routes_from_values", "subtours"]


@dataclass(frozen=True)
class ArcModel:
    """Arcs of the graph: parallel arrays ``tail``, ``head``, ``rover``, ``cost``."""

    n: int
    m: int
    tail: np.ndarray
    head: np.ndarray
    rover: np.ndarray
    cost: np.ndarray
    per_rover: bool

    @property
    def sink(self) -> int:
        """Node id of the shared sink."""
        return self.n + self.m

    @property
    def n_arcs(self) -> int:
        """Number of arc variables."""
        return int(self.tail.size)


def needs_per_rover(problem: Problem) -> bool:
    """Whether rovers differ in speed or capability (so arcs need a rover index)."""
    if problem.n_tasks == 0:
        return False
    return bool(np.ptp(problem.speeds) > 0 or not problem.capable.all())


def build_arcs(problem: Problem, per_rover: bool) -> ArcModel:
    """All arcs of the aggregated or the rover-indexed graph with their costs."""
    n, m = problem.n_tasks, problem.n_rovers
    dist, start, dur = problem.dist, problem.start_dist, problem.durations
    tails: list[np.ndarray] = []
    heads: list[np.ndarray] = []
    rovers: list[np.ndarray] = []
    costs: list[np.ndarray] = []
    ii, jj = np.nonzero(~np.eye(n, dtype=bool))

    def add(t: np.ndarray, h: np.ndarray, k: int, c: np.ndarray) -> None:
        tails.append(t.astype(np.int64))
        heads.append(h.astype(np.int64))
        rovers.append(np.full(t.size, k, dtype=np.int64))
        costs.append(c.astype(float))

    if not per_rover:
        speed = float(problem.speeds[0])
        for k in range(m):
            js = np.arange(n)
            add(np.full(n, n + k), js, -1, start[k] / speed + dur)
        add(ii, jj, -1, dist[ii, jj] / speed + dur[jj])
        add(np.arange(n), np.full(n, n + m), -1, np.zeros(n))
    else:
        for k in range(m):
            speed = float(problem.speeds[k])
            ok = problem.capable[k]
            js = np.flatnonzero(ok)
            add(np.full(js.size, n + k), js, k, start[k, js] / speed + dur[js])
            sel = ok[ii] & ok[jj]
            add(ii[sel], jj[sel], k, dist[ii[sel], jj[sel]] / speed + dur[jj[sel]])
            add(js, np.full(js.size, n + m), k, np.zeros(js.size))
    cat = np.concatenate
    return ArcModel(n, m, cat(tails), cat(heads), cat(rovers), cat(costs), per_rover)


def degree_rows(arcs: ArcModel) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """Degree (and per-rover conservation) rows as ``lower <= A x <= upper``.

    * every task is entered exactly once;
    * aggregated: every task is left exactly once (to a task or the sink);
      rover-indexed: per rover, a task is left as often as it is entered;
    * every rover leaves its start at most once (0 = the rover stays idle).
    """
    n, m, nv = arcs.n, arcs.m, arcs.n_arcs
    cols = np.arange(nv)
    rows_r: list[np.ndarray] = []
    rows_c: list[np.ndarray] = []
    rows_v: list[np.ndarray] = []
    lo: list[np.ndarray] = []
    hi: list[np.ndarray] = []
    r0 = 0
    # in-degree of each task == 1
    into = arcs.head < n
    rows_r.append(arcs.head[into])
    rows_c.append(cols[into])
    rows_v.append(np.ones(int(into.sum())))
    lo.append(np.ones(n))
    hi.append(np.ones(n))
    r0 += n
    if not arcs.per_rover:
        out = arcs.tail < n
        rows_r.append(r0 + arcs.tail[out])
        rows_c.append(cols[out])
        rows_v.append(np.ones(int(out.sum())))
        lo.append(np.ones(n))
        hi.append(np.ones(n))
        r0 += n
    else:
        # row r0 + k*n + j: in_k(j) - out_k(j) == 0
        rk = arcs.rover
        rows_r.append(r0 + rk[into] * n + arcs.head[into])
        rows_c.append(cols[into])
        rows_v.append(np.ones(int(into.sum())))
        out = arcs.tail < n
        rows_r.append(r0 + rk[out] * n + arcs.tail[out])
        rows_c.append(cols[out])
        rows_v.append(-np.ones(int(out.sum())))
        lo.append(np.zeros(m * n))
        hi.append(np.zeros(m * n))
        r0 += m * n
    st = (arcs.tail >= n) & (arcs.tail < n + m)
    rows_r.append(r0 + arcs.tail[st] - n)
    rows_c.append(cols[st])
    rows_v.append(np.ones(int(st.sum())))
    lo.append(np.zeros(m))
    hi.append(np.ones(m))
    r0 += m
    a = sp.csr_matrix((np.concatenate(rows_v), (np.concatenate(rows_r), np.concatenate(rows_c))), shape=(r0, nv))
    return a, np.concatenate(lo), np.concatenate(hi)


def routes_from_values(arcs: ArcModel, x: np.ndarray) -> list[list[int]]:
    """Per-rover task sequences read off a 0/1 arc vector (tasks on cycles are left out)."""
    n, m = arcs.n, arcs.m
    chosen = np.flatnonzero(x > 0.5)
    succ: dict[tuple[int, int], int] = {}
    for a in chosen:
        succ[(int(arcs.rover[a]), int(arcs.tail[a]))] = int(arcs.head[a])
    routes: list[list[int]] = []
    for k in range(m):
        key = k if arcs.per_rover else -1
        route: list[int] = []
        node = succ.get((key, n + k), arcs.sink)
        while node < n and len(route) <= n:
            route.append(node)
            node = succ.get((key, node), arcs.sink)
        routes.append(route)
    return routes


def subtours(arcs: ArcModel, x: np.ndarray) -> list[list[int]]:
    """Task-only cycles of a 0/1 arc vector (tasks no rover path reaches)."""
    n = arcs.n
    seen = {t for r in routes_from_values(arcs, x) for t in r}
    succ: dict[int, int] = {}
    for a in np.flatnonzero(x > 0.5):
        if arcs.tail[a] < n:
            succ[int(arcs.tail[a])] = int(arcs.head[a])
    cycles: list[list[int]] = []
    for t in range(n):
        if t in seen:
            continue
        cyc: list[int] = []
        node = t
        while node < n and node not in seen:
            seen.add(node)
            cyc.append(node)
            node = succ.get(node, arcs.sink)
        if cyc:
            cycles.append(cyc)
    return cycles


def cut_row(arcs: ArcModel, s: list[int]) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Subtour cut of task set ``s``: ``(columns, values, lower, upper)``.

    Picks the sparser of the two equivalent forms (equivalent under the
    degree rows): ``sum(inside S) <= |S| - 1`` or ``sum(into S) >= 1``.
    """
    ins = np.zeros(arcs.n + arcs.m + 1, dtype=bool)
    ins[s] = True
    head_in = ins[arcs.head]
    inside = np.flatnonzero(head_in & ins[arcs.tail])
    into = np.flatnonzero(head_in & ~ins[arcs.tail])
    if inside.size <= into.size:
        return inside, np.ones(inside.size), -np.inf, float(len(s) - 1)
    return into, np.ones(into.size), 1.0, np.inf
