# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Where and why the market falls short of the optimum
#
# Every market plan here is put next to the **proven** min-sum optimum of the
# same problem (`solvers.solve_exact`), so each gap is exact, not an estimate.
# We look at the gap by auction mode and MAPA, by the numbers of rocks and
# rovers, by how clustered the rovers start, and at a picture of the worst
# case.
#
# `SCALE` sets the sizes: `"ci"` runs in seconds (CI executes this notebook),
# `"paper"` uses the paper's 50-rock, 6-rover fields and more seeds.

# %%
SCALE = "ci"  # "ci" or "paper"

if SCALE == "paper":
    SEEDS, ROCKS, ROVERS = range(10), 50, 6
    ROCK_SIZES, ROVER_SIZES = (20, 35, 50, 70), (2, 4, 6, 8)
    RADII = (0.0, 5.0, 20.0, 50.0)
else:
    SEEDS, ROCKS, ROVERS = range(3), 16, 4
    ROCK_SIZES, ROVER_SIZES = (8, 16), (2, 4)
    RADII = (0.0, 5.0, 50.0)

# %%
import statistics

import matplotlib.pyplot as plt

from marsmarket.market import MODES, run_market
from marsmarket.plotting import plot_plan
from marsmarket.scenarios import mars
from solvers import solve_exact

_optima: dict[tuple[int, int, int, float], tuple[float, object]] = {}


def optimum(seed: int, rocks: int, rovers: int, radius: float = 5.0) -> tuple[float, object]:
    """Proven min-sum optimum and its plan (cached)."""
    key = (seed, rocks, rovers, radius)
    if key not in _optima:
        res = solve_exact(mars(seed, rocks, rovers, cluster_radius=radius), time_limit=300)
        assert res.status == "optimal", res.summary()
        _optima[key] = (res.objective, res.plan)
    return _optima[key]


def gap(seed: int, rocks: int, rovers: int, mode: str, mapa: int, radius: float = 5.0) -> float:
    """Market cost / proven optimum - 1."""
    p = mars(seed, rocks, rovers, cluster_radius=radius)
    return run_market(p, mode, mapa, seed=seed).cost() / optimum(seed, rocks, rovers, radius)[0] - 1.0


# %% [markdown]
# ## Gap by mode and MAPA
#
# MAPA 1 with bids is close to a sequential single-item auction whose
# winners re-sequence with WHISTLING; larger MAPA forces several awards per
# auction, one per bidder, so some tasks go to a rover that was not the
# cheapest for them, and only the modes that let rovers re-trade (OTnorm,
# OTafter, and OTfirst after the OpTrader is done) can repair that.

# %%
table = {}
for mode in MODES:
    for mapa in (1, 3, 6):
        gaps = [gap(s, ROCKS, ROVERS, mode.value, mapa) for s in SEEDS]
        table[(mode.value, mapa)] = statistics.fmean(gaps)
print(f"{'mode':<9}" + "".join(f"MAPA {k:<6}" for k in (1, 3, 6)))
for mode in MODES:
    print(f"{mode.value:<9}" + "".join(f"{100 * table[(mode.value, k)]:>7.2f}%   " for k in (1, 3, 6)))

fig, ax = plt.subplots(figsize=(6, 3.5))
for mode in MODES:
    ax.plot([1, 3, 6], [100 * table[(mode.value, k)] for k in (1, 3, 6)], "o-", label=mode.value)
ax.set_xlabel("MAPA")
ax.set_ylabel("mean gap to optimum (%)")
ax.set_xticks([1, 3, 6])
ax.legend()
ax.set_title(f"{ROCKS} rocks, {ROVERS} rovers, {len(SEEDS)} fields")
plt.show()

# %% [markdown]
# ## Gap by the number of rocks and rovers (OTnorm, MAPA 1)

# %%
for rocks in ROCK_SIZES:
    row = []
    for rovers in ROVER_SIZES:
        row.append(statistics.fmean(gap(s, rocks, rovers, "otnorm", 1) for s in SEEDS))
    cells = [f"{m} rovers {100 * g:5.2f}%" for m, g in zip(ROVER_SIZES, row, strict=True)]
    print(f"{rocks:>3} rocks: " + "  ".join(cells))

# %% [markdown]
# ## Gap by rover clustering (OTnorm, MAPA 1)
#
# The paper starts every rover within 5 m of the centre.  With clustered
# starts the optimum sends more rovers out (in petals) than the market does:
# once a route is long, handing its tail to an idle rover costs that rover the
# whole trip out, more than the seller saves, so no single-task exchange is
# profitable.  Spreading the rovers removes that difference in rovers used
# but not the gap: at the paper's scale (`SCALE = "paper"`, 10 fields) we
# measured 1.63% at radius 0, 1.61% at 5 m, 2.69% at 20 m and 1.89% at 50 m,
# with market and optimum then using as many rovers; there the loss is in how
# the tasks are split between routes that single-task trades cannot undo.

# %%
for radius in RADII:
    g = [gap(s, ROCKS, ROVERS, "otnorm", 1, radius) for s in SEEDS]
    used_opt = [sum(1 for r in optimum(s, ROCKS, ROVERS, radius)[1].routes.values() if r) for s in SEEDS]
    used_mkt = [
        sum(
            1
            for r in run_market(mars(s, ROCKS, ROVERS, cluster_radius=radius), "otnorm", 1, seed=s).plan.routes.values()
            if r
        )
        for s in SEEDS
    ]
    print(
        f"start radius {radius:>4.0f} m: mean gap {100 * statistics.fmean(g):5.2f}%  "
        f"rovers used: market {statistics.fmean(used_mkt):.1f}, optimum {statistics.fmean(used_opt):.1f}"
    )

# %% [markdown]
# ## The worst case, drawn: market routes over the optimal ones

# %%
worst = max(
    ((s, mode.value, mapa) for s in SEEDS for mode in MODES for mapa in (1, 3, 6)),
    key=lambda c: gap(c[0], ROCKS, ROVERS, c[1], c[2]),
)
s, mode, mapa = worst
p = mars(s, ROCKS, ROVERS)
market = run_market(p, mode, mapa, seed=s)
opt_cost, opt_plan = optimum(s, ROCKS, ROVERS)
fig, axes = plt.subplots(1, 2, figsize=(11, 5.5))
plot_plan(p, market.plan, ax=axes[0], title=f"market {mode} MAPA {mapa}: {market.cost():.1f} s")
plot_plan(p, opt_plan, ax=axes[1], title=f"proven optimum: {opt_cost:.1f} s")
plt.tight_layout()
plt.show()
print(f"worst case: field {s}, {mode} MAPA {mapa}, gap {100 * (market.cost() / opt_cost - 1):.2f}%")
