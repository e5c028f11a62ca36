"""Separation of fractional subtour cuts by minimum cut (networkx).

For a task set ``S`` every feasible plan has ``x(into S) >= 1``: some rover
path must enter ``S`` from a start or a task outside it.  Given fractional
arc values, the most violated such cut for task ``t`` is a minimum
``root -> t`` cut in the support graph with capacities ``x`` (all starts
merged into one root).  Components not reachable from the root give cuts of
value 0 without any max-flow.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from solvers._arcs import ArcModel

__all__ = ["fractional_cuts"]

_ROOT = -1


def fractional_cuts(arcs: ArcModel, x: np.ndarray, tol: float = 1e-6, max_cuts: int = 50) -> list[list[int]]:
    """Task sets whose in-flow is below 1 under arc values ``x``.

    Parameters
    ----------
    arcs
        The arc graph.
    x
        Arc values (LP solution), one per arc.
    tol
        Violation tolerance.
    max_cuts
        Stop after this many sets.

    Returns
    -------
    list of list of int
        Disjoint task sets ``S`` with ``x(into S) < 1 - tol``.
    """
    n = arcs.n
    sel = (x > tol) & (arcs.head < n)
    g = nx.DiGraph()
    g.add_node(_ROOT)
    g.add_nodes_from(range(n))
    for t, h, v in zip(arcs.tail[sel], arcs.head[sel], x[sel], strict=True):
        u = int(t) if t < n else _ROOT
        if g.has_edge(u, int(h)):
            g[u][int(h)]["capacity"] += float(v)
        else:
            g.add_edge(u, int(h), capacity=float(v))
    cuts: list[list[int]] = []
    covered = np.zeros(n, dtype=bool)
    # 1) parts of the support graph the root does not reach at all
    reach = nx.descendants(g, _ROOT)
    unreached = [t for t in range(n) if t not in reach]
    if unreached:
        for comp in nx.weakly_connected_components(g.subgraph(unreached)):
            s = sorted(comp)
            cuts.append(s)
            covered[s] = True
            if len(cuts) >= max_cuts:
                return cuts
        return cuts
    # 2) minimum root -> t cuts, skipping tasks inside sets already found
    for t in range(n):
        if covered[t]:
            continue
        value, (_, sink_side) = nx.minimum_cut(g, _ROOT, t)
        if value < 1.0 - tol:
            s = sorted(int(v) for v in sink_side if v != _ROOT)
            if not covered[s].any():
                cuts.append(s)
            covered[s] = True
            if len(cuts) >= max_cuts:
                break
    return cuts
