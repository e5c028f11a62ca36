"""`marsmarket run` on constrained scenarios: feasible routes, allocation reported, what is not feasible refused."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from marsmarket.cli import main
from marsmarket.io import load_scenario
from marsmarket.plan_files import load_plan
from marsmarket.timing import route_violations


def _write(tmp_path: Path, capsys: pytest.CaptureFixture[str], *opts: str) -> Path:
    out = tmp_path / "day.toml"
    base = ["scenario", "mars", "--seed", "0", "--rocks", "30", "--rovers", "4", "-o", str(out)]
    assert main([*base, *opts]) == 0
    capsys.readouterr()
    return out


def test_run_plans_a_tight_day_with_feasible_routes_and_names_what_it_left(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """On a day too tight for every rock, `run --json` reports allocated and unallocated tasks with a reason
    each (exit 1: the plan is incomplete), every route meets its windows, shift and return, and the plan
    file names the same unallocated tasks."""
    f = _write(tmp_path, capsys, "--windows", "60", "--shift", "300", "--return")
    plan = tmp_path / "plan.json"
    assert main(["run", str(f), "--json", "-o", str(plan)]) == 1
    out = json.loads(capsys.readouterr().out)
    p = load_scenario(f)
    assert out["quiescent"] and out["allocated"] + len(out["unallocated"]) == p.n_tasks
    assert 0 < out["allocated"] < p.n_tasks and out["allocation_rate"] == out["allocated"] / p.n_tasks
    assert sorted(out["unallocated_reasons"]) == sorted(out["unallocated"])
    assert all(why.startswith("no rover") for why in out["unallocated_reasons"].values())
    routes = load_plan(plan)[0].to_indices(p)
    assert all(route_violations(p, k, r) == [] for k, r in enumerate(routes))
    assert json.loads(plan.read_text())["unallocated"] == out["unallocated_reasons"]


def test_run_allocates_every_rock_of_a_loose_day_and_exits_0(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A day with wide windows and a long shift: every rock allocated, exit 0, `verify` accepts the plan."""
    f = _write(tmp_path, capsys, "--windows", "3000", "--shift", "4000", "--return", "--capacity", "10")
    plan = tmp_path / "plan.json"
    assert main(["run", str(f), "--json", "-o", str(plan)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["allocated"] == 30 and out["unallocated"] == [] and out["allocation_rate"] == 1.0
    assert main(["verify", str(plan), "--scenario", str(f)]) == 0


@pytest.mark.parametrize(
    ("opts", "field"),
    [
        (["--contracts", "swap"], "contracts: swap"),
        (["--clearing", "combinatorial", "--mapa", "2"], "clearing: combinatorial"),
        (["--sync", "async"], "sync: async"),
        (["--mode", "otrand"], "mode: otrand"),
        (["--loss", "0.1"], "faults: message faults"),
    ],
)
def test_run_refuses_in_one_line_what_it_cannot_keep_feasible(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], opts: list[str], field: str
) -> None:
    """Swap contracts, combinatorial clearing, overlapping auctions, random awards and message faults on a
    constrained scenario: exit 2, one line naming the file and the option, nothing written."""
    f = _write(tmp_path, capsys, "--windows", "600", "--shift", "900")
    plan = tmp_path / "plan.json"
    assert main(["run", str(f), *opts, "-o", str(plan)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"marsmarket: error: {f}: {field}") and err.count("\n") == 1
    assert "not yet under windows, shifts, end points or capacities" in err
    assert not plan.exists()


def test_run_refuses_an_objective_it_does_not_plan(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A makespan scenario: `run` exits 2 naming the objective."""
    f = tmp_path / "m.toml"
    f.write_text('objective = "makespan"\n[[rovers]]\nid = "r"\nx = 0.0\ny = 0.0\nend = "return"\n'
                 '[[tasks]]\nid = "a"\nx = 1.0\ny = 1.0\n')  # fmt: skip
    assert main(["run", str(f)]) == 2
    assert capsys.readouterr().err.startswith(f"marsmarket: error: {f}: objective: makespan: not yet")
