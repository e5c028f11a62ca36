"""The constrained model on the command line: the day generator, bad input, infeasible tasks, the market's refusal."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from marsmarket.cli import main
from marsmarket.io import load_scenario
from marsmarket.scenarios import SOL, constrain, mars

DAY = ["--rocks", "6", "--rovers", "2", "--windows", "3600", "--shift", str(SOL), "--return", "--capacity", "4"]
REFUSAL = "this command cannot honour it yet (plan it with `run` or `solve`, check a plan with `verify`)"
METRIC = "this command cannot honour it yet (plan it with `solve`, check a plan with `verify`)"


def _day(tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str = "day.toml") -> Path:
    out = tmp_path / name
    assert main(["scenario", "mars", "--seed", "3", *DAY, "-o", str(out)]) == 0
    capsys.readouterr()
    return out


def test_scenario_mars_writes_a_rover_day_deterministically(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`scenario mars --windows --shift --return --capacity` writes the field of `constrain(mars(seed))`: lit
    windows of the given length within the shift, a return to the lander at the centre, one tube per rock;
    the same seed gives the same file, byte for byte."""
    a, b = _day(tmp_path, capsys, "a.toml"), _day(tmp_path, capsys, "b.toml")
    assert a.read_bytes() == b.read_bytes()
    p = load_scenario(a)
    assert p == constrain(mars(3, rocks=6, rovers=2), 3, windows=3600, shift=SOL, returns=True, capacity=4)
    assert all(r.shift == (0.0, SOL) and r.end == (50.0, 50.0) and r.capacity == 4.0 for r in p.rovers)
    assert all(t.window is not None and t.window[0] >= 0 and t.window[1] <= SOL for t in p.tasks)
    assert [(t.x, t.y) for t in p.tasks] == [(t.x, t.y) for t in mars(3, rocks=6, rovers=2).tasks]
    assert tomllib.loads(a.read_text())["tasks"][0]["demand"] == 1.0


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "{f}", "--execute"],
        ["compare", "{f}"],
        ["fleet", "{f}"],
        ["keys", "{d}/team", "--scenario", "{f}"],
    ],
)
def test_market_commands_refuse_a_constrained_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    """run --execute, compare, fleet and keys exit 2 on a constrained scenario with one line naming the
    file and the field they cannot honour yet, and write nothing (`run` plans it: test_constrained_run.py)."""
    f = _day(tmp_path, capsys)
    assert main([a.format(f=f, d=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err == f"marsmarket: error: {f}: tasks[0].window: {REFUSAL}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["day.toml"]


def test_sweep_and_the_dimacs_metric_are_refused_too(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A sweep over a constrained scenario file, and `run --metric dimacs` on the Mars field: exit 2, field named."""
    _day(tmp_path, capsys)
    spec = tmp_path / "sweep.toml"
    spec.write_text('scenarios = [{file = "day.toml"}]\nmodes = ["otnorm"]\nmapa = [1]\n')
    assert main(["sweep", str(spec), "-o", str(tmp_path / "rows.csv")]) == 2
    assert "day.toml: tasks[0].window: this command cannot honour" in capsys.readouterr().err
    assert not (tmp_path / "rows.csv").exists()
    assert main(["run", "--rocks", "5", "--rovers", "2", "--metric", "dimacs"]) == 2
    assert capsys.readouterr().err == f"marsmarket: error: mars: metric: {METRIC}\n"


BASE = """
[[rovers]]
id = "r1"
x = 0.0
y = 0.0
shift = [0.0, 100.0]
capacity = 2
[[tasks]]
id = "a"
x = 3.0
y = 4.0
window = [0.0, 50.0]
demand = 1
"""


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("window = [0.0, 50.0]", "window = [60.0, 50.0]", "tasks[0].window: open 60 is after close 50"),
        ("demand = 1", "demand = -1", "tasks[0].demand: must be a number in [0, 1e9], got -1"),
        ("shift = [0.0, 100.0]", "shift = [100.0, 0.0]", "rovers[0].shift: start 100 is after end 0"),
    ],
)
@pytest.mark.parametrize("command", ["verify", "solve"])
def test_malformed_constraints_exit_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, message: str, command: str
) -> None:
    """A window that opens after it closes, a negative demand, a shift that ends before it starts: exit 2, one
    stderr line naming the file and the field, no traceback."""
    f, plan = tmp_path / "bad.toml", tmp_path / "p.json"
    f.write_text(BASE.replace(old, new))
    plan.write_text('{"routes": {"r1": ["a"]}}')
    argv = ["verify", str(plan), "--scenario", str(f)] if command == "verify" else ["solve", str(f)]
    assert main(argv) == 2
    assert capsys.readouterr().err == f"marsmarket: error: {f}: {message}\n"


def test_vrplib_window_that_opens_after_it_closes_names_the_node(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A VRPLIB TIME_WINDOW_SECTION row with open > close exits 2 naming the file, the section and the node."""
    f, plan = tmp_path / "w.vrp", tmp_path / "p.json"
    f.write_text(
        "NAME : w\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 3 4\n3 6 8\n"
        "TIME_WINDOW_SECTION\n1 0 100\n2 0 50\n3 70 60\nDEPOT_SECTION\n1\n-1\nEOF\n"
    )
    plan.write_text('{"routes": {"r1": ["node-2", "node-3"]}}')
    assert main(["verify", str(plan), "--scenario", str(f)]) == 2
    assert capsys.readouterr().err == f"marsmarket: error: {f}: TIME_WINDOW_SECTION node 3: open 70 is after close 60\n"


@pytest.mark.parametrize(
    ("task", "why"),
    [
        ('id = "heavy"\nx = 1.0\ny = 1.0\ndemand = 3', "its demand 3 exceeds every capable rover's capacity"),
        ('id = "far"\nx = 90.0\ny = 0.0\nwindow = [0.0, 60.0]', "no rover can start it by its window's close (60 s)"),
    ],
)
def test_an_infeasible_task_exits_1_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], task: str, why: str
) -> None:
    """A task whose demand exceeds every capacity, or whose window no rover can reach: verify exits 1 with an
    ``infeasible`` violation naming the task and why."""
    f, plan = tmp_path / "inf.toml", tmp_path / "p.json"
    f.write_text(BASE + "[[tasks]]\n" + task + "\n")
    plan.write_text('{"routes": {"r1": ["a"]}}')
    assert main(["verify", str(plan), "--scenario", str(f), "--json"]) == 1
    found = json.loads(capsys.readouterr().out)["violations"]
    assert [(v["kind"], v["task"]) for v in found] == [("infeasible", task.split('"')[1])]
    assert why in found[0]["message"]


def test_verify_reports_each_schedule_and_every_broken_constraint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """verify's JSON has each rover's arrival, wait, start and finish per task; a late, overloaded, overlong
    route is reported by window, shift and capacity at once; a claimed cost is checked under the objective."""
    f, plan = tmp_path / "s.toml", tmp_path / "p.json"
    top = 'objective = "makespan"\n'
    rover = BASE.replace("shift = [0.0, 100.0]", 'shift = [10.0, 20.0]\nend = "return"')
    f.write_text(top + rover + '[[tasks]]\nid = "b"\nx = 3.0\ny = 0.0\nwindow = [0.0, 14.0]\ndemand = 2\n')
    plan.write_text('{"routes": {"r1": ["a", "b"]}, "claimed_cost": 24.0}')
    assert main(["verify", str(plan), "--scenario", str(f), "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["schedule"]["r1"]["tasks"] == [
        {"task": "a", "arrival": 15.0, "wait": 0.0, "start": 15.0, "finish": 15.0},
        {"task": "b", "arrival": 19.0, "wait": 0.0, "start": 19.0, "finish": 19.0},
    ]
    assert d["schedule"]["r1"]["end_time"] == 22.0 and d["schedule"]["r1"]["load"] == 3.0
    assert (d["objective"], d["objective_value"]) == ("makespan", 22.0)
    assert [v["kind"] for v in d["violations"]] == ["window", "shift", "capacity", "claimed_cost"]
