"""Tests of the solve and compare subcommands (marsmarket.cli.solve)."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import pytest

from marsmarket.cli import main

TSPLIB = Path(__file__).resolve().parents[1] / "data" / "tsplib"


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict]:  # type: ignore[type-arg]
    code = main(list(argv))
    out, _ = capsys.readouterr()
    return code, json.loads(out)


def test_solve_json_contract(capsys: pytest.CaptureFixture[str]) -> None:
    """`solve --json` reports status, cost, bound, gap, routes, runtime and method; exact is proven."""
    code, d = _run(capsys, "solve", "--rocks", "10", "--rovers", "3", "--json")
    assert code == 0 and {"status", "cost", "bound", "gap", "routes", "runtime", "method"} <= set(d)
    assert d["status"] == "optimal" and d["gap"] == pytest.approx(0.0, abs=1e-6)
    assert sorted(t for r in d["routes"].values() for t in r) == [f"rock-{i:02d}" for i in range(1, 11)]


@pytest.mark.parametrize("method", ["ssi", "routing"])
def test_solve_peers(capsys: pytest.CaptureFixture[str], method: str) -> None:
    """Peer methods give a feasible plan without an optimality claim."""
    code, d = _run(capsys, "solve", "--rocks", "8", "--method", method, "--time-limit", "0.5", "--json")
    assert code == 0 and d["status"] == "feasible" and d["method"] == method


def test_solve_minmax(capsys: pytest.CaptureFixture[str]) -> None:
    """`solve --objective minmax` proves the makespan optimum."""
    code, d = _run(capsys, "solve", "--rocks", "7", "--rovers", "2", "--objective", "minmax", "--json")
    assert code == 0 and d["status"] == "optimal" and d["sense"] == "minmax"


def test_solve_tsplib_eil51(capsys: pytest.CaptureFixture[str]) -> None:
    """`solve eil51.tsp` gives TSPLIB's published optimum, 426."""
    code, d = _run(capsys, "solve", str(TSPLIB / "eil51.tsp"), "--json")
    assert code == 0 and d["cost"] == 426 and d["status"] == "optimal" and len(d["tour"]) == 51


def test_solve_tsplib_routes_name_the_tour_as_scenario_tsplib_does(capsys: pytest.CaptureFixture[str]) -> None:
    """`solve X.tsp --json` gives the tour in `routes` as rover r1's `city-N` tasks; closed, it costs `cost`."""
    from marsmarket.formats.tsplib import tsplib_scenario

    code, d = _run(capsys, "solve", str(TSPLIB / "eil51.tsp"), "--json")
    problem = tsplib_scenario(TSPLIB / "eil51.tsp")
    route = d["routes"]["r1"]
    assert code == 0 and list(d["routes"]) == [r.id for r in problem.rovers]
    assert sorted(route) == sorted(t.id for t in problem.tasks)
    assert route == [f"city-{c}" for c in d["tour"] if c != 1] and d["tour"][0] == 1
    xy = {t.id: (t.x, t.y) for t in problem.tasks} | {"city-1": (problem.rovers[0].x, problem.rovers[0].y)}
    stops = ["city-1", *route, "city-1"]
    length = sum(round(math.dist(xy[a], xy[b])) for a, b in itertools.pairwise(stops))
    assert length == d["cost"]


def test_compare_json_rows(capsys: pytest.CaptureFixture[str]) -> None:
    """`compare --json` gives rows with method, cost, gap and time, including the exact optimum."""
    code, d = _run(capsys, "compare", "--rocks", "8", "--rovers", "3", "--routing-seconds", "0.3", "--json")
    assert code == 0 and d["gap_to"] == "optimum"
    assert {r["method"] for r in d["rows"]} >= {"market-otnorm", "ssi", "routing", "exact"}
    assert all({"method", "cost", "gap", "time"} <= set(r) for r in d["rows"])


def test_bad_tsplib_file_exits_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """A TSPLIB file with another edge weight type exits 2 naming the field."""
    f = tmp_path / "x.tsp"
    f.write_text(
        "NAME: x\nTYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: GEO\nNODE_COORD_SECTION\n1 0 0\n2 1 1\n3 2 2\nEOF\n"
    )
    assert main(["solve", str(f)]) == 2
    assert "EDGE_WEIGHT_TYPE" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["solve", "--time-limit", "0"], ["compare", "--routing-seconds", "-1"]])
def test_non_positive_time_limits_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    """Time limits must be positive: 0 or negative exit 2 with the error line and a usage line."""
    assert main([*argv, "--rocks", "3"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2 and argv[1] in lines[0]
    assert lines[1].startswith("marsmarket: usage: marsmarket ")


def test_compare_on_an_infeasible_scenario_reports_rows(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """compare on a scenario with a task nobody can do gives rows marked infeasible and exits 1 (the one rule)."""
    f = tmp_path / "s.json"
    f.write_text(
        json.dumps(
            {
                "rovers": [{"id": "r", "x": 0, "y": 0, "instruments": []}],
                "tasks": [{"id": "a", "x": 1, "y": 1, "instrument": "drill"}, {"id": "b", "x": 2, "y": 2}],
            }
        )
    )
    code, d = _run(capsys, "compare", str(f), "--routing-seconds", "0.2", "--json")
    rows = {r["method"]: r for r in d["rows"]}
    assert code == 1 and rows["ssi"]["status"] == "infeasible" and rows["exact"]["status"] == "infeasible"


def test_solve_tsplib_time_limit_gives_feasible_tour(capsys: pytest.CaptureFixture[str]) -> None:
    """`solve pr76.tsp --time-limit` reports a tour (never length -1) with its bound and gap."""
    code, d = _run(capsys, "solve", str(TSPLIB / "pr76.tsp"), "--time-limit", "0.5", "--json")
    assert code == 0 and d["status"] in ("feasible", "optimal") and len(d["tour"]) == 76
    assert d["bound"] <= 108159 <= d["cost"] and d["gap"] == pytest.approx((d["cost"] - d["bound"]) / d["bound"])


def test_solve_tsplib_plot_writes_the_tour(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """`solve eil51.tsp --plot F.png` writes a PNG of the tour."""
    out = tmp_path / "tour.png"
    code, _ = _run(capsys, "solve", str(TSPLIB / "eil51.tsp"), "--plot", str(out), "--json")
    assert code == 0 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_solve_tsplib_refuses_minmax(capsys: pytest.CaptureFixture[str]) -> None:
    """`--objective minmax` on a .tsp file exits 2 with one line naming the option, not silently ignored."""
    assert main(["solve", str(TSPLIB / "eil51.tsp"), "--objective", "minmax"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--objective" in err


def _day(tmp_path: Path, *options: str) -> str:
    """A constrained Mars day written by ``scenario mars`` (8 rocks, 2 rovers)."""
    out = tmp_path / "day.toml"
    assert main(["scenario", "mars", "--rocks", "8", "--rovers", "2", *options, "-o", str(out)]) == 0
    return str(out)


@pytest.mark.parametrize("objective", ["minsum", "makespan", "weighted"])
def test_solve_a_constrained_scenario_proves_its_optimum(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, objective: str
) -> None:
    """`solve` on a scenario with windows, a shift, a return and capacities proves the optimum under each objective,
    and `verify` finds the plan valid at that cost."""
    day = _day(tmp_path, "--windows", "3000", "--shift", "20000", "--return", "--capacity", "5")
    capsys.readouterr()
    code, d = _run(capsys, "solve", day, "--objective", objective, "--json")
    assert code == 0 and d["status"] == "optimal" and d["sense"] == objective
    assert d["gap"] == pytest.approx(0.0, abs=1e-12)
    served = [t for r in d["routes"].values() for t in r]
    assert len(served) == len(set(served)) == 8
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps({"routes": d["routes"]}))
    code, v = _run(capsys, "verify", str(plan), "--scenario", day, "--json")
    assert code == 0 and v["valid"] is True


@pytest.mark.parametrize("method", ["routing", "ssi", "pyvrp"])
def test_solve_a_constrained_scenario_with_a_peer(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, method: str
) -> None:
    """Each peer plans a constrained scenario (min-sum) and reports a feasible plan."""
    day = _day(tmp_path, "--windows", "4000", "--shift", "20000", "--return", "--capacity", "6")
    capsys.readouterr()
    code, d = _run(capsys, "solve", day, "--method", method, "--time-limit", "1", "--json")
    assert code == 0 and d["status"] == "feasible" and d["bound"] is None


def test_solve_an_infeasible_scenario_names_the_task_and_exits_1(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A task heavier than every rover's capacity: `solve` exits 1, status infeasible, the task named."""
    path = tmp_path / "heavy.toml"
    path.write_text(
        '[[rovers]]\nid = "r"\nx = 0\ny = 0\ncapacity = 1\n\n'
        '[[tasks]]\nid = "ok"\nx = 1\ny = 0\ndemand = 1\n\n'
        '[[tasks]]\nid = "heavy"\nx = 2\ny = 0\ndemand = 3\n'
    )
    code, d = _run(capsys, "solve", str(path), "--json")
    assert code == 1 and d["status"] == "infeasible" and "'heavy'" in d["message"] and "'ok'" not in d["message"]


def test_solve_refuses_minmax_on_a_timed_scenario(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """`--objective minmax` is today's untimed min-max: on a scenario with windows it exits 2 with one line."""
    day = _day(tmp_path, "--windows", "3000")
    capsys.readouterr()
    assert main(["solve", day, "--objective", "minmax"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "makespan" in err


@pytest.mark.parametrize("method", ["tessi", "tessiduo"])
def test_solve_tessi_json_reports_the_allocation_and_verifies(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, method: str
) -> None:
    """`solve --method tessi --json` on a constrained day: every task allocated (`allocated`, empty `unallocated`),
    a feasible plan that `verify` finds valid at the printed cost."""
    day = _day(tmp_path, "--windows", "4000", "--shift", "20000", "--return", "--capacity", "6")
    capsys.readouterr()
    code, d = _run(capsys, "solve", day, "--method", method, "--json")
    assert code == 0 and d["status"] == "feasible" and d["method"] == method and d["sense"] == "minsum"
    assert d["allocated"] == 8 and d["unallocated"] == {} and d["bound"] is None
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps({"routes": d["routes"], "claimed_cost": d["cost"]}))
    code, v = _run(capsys, "verify", str(plan), "--scenario", day, "--json")
    assert code == 0 and v["valid"] is True


def test_solve_tessi_names_what_it_leaves_and_exits_1(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """A day too short for every rock: tessi prints the partial plan, each task it left with the reason, exit 1."""
    path = tmp_path / "short.toml"
    path.write_text(
        '[[rovers]]\nid = "r"\nx = 0\ny = 0\nshift = [0, 20]\n\n'
        '[[tasks]]\nid = "a"\nx = 10\ny = 0\n\n'
        '[[tasks]]\nid = "b"\nx = 0\ny = 12\n\n'
        '[[tasks]]\nid = "far"\nx = 40\ny = 0\n'
    )
    code, d = _run(capsys, "solve", str(path), "--method", "tessi", "--json")
    assert code == 1 and d["status"] == "infeasible" and d["cost"] is None
    assert d["routes"] == {"r": ["a"]} and d["allocated"] == 1
    assert set(d["unallocated"]) == {"b", "far"} and "shift" in d["unallocated"]["far"]
    assert main(["solve", str(path), "--method", "tessi"]) == 1
    out = capsys.readouterr().out
    assert "tessi: infeasible" in out and "unallocated 'b': fits no rover's route" in out


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["solve", str(TSPLIB / "eil51.tsp"), "--method", "tessi"], "--method"),
        (["--objective", "minmax"], "objective"),
    ],
)
def test_solve_tessi_refuses_what_it_cannot_plan(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, argv: list[str], field: str
) -> None:
    """TeSSI on a TSPLIB tour, or with the untimed min-max on a windowed day: one line naming the option, exit 2."""
    if argv[0] != "solve":
        argv = ["solve", _day(tmp_path, "--windows", "3000"), "--method", "tessi", *argv]
        capsys.readouterr()
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and field in err
