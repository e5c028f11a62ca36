"""Tests of marsmarket.stack.trace through a mission: poses at the fixed rate, routes and their costs, the header."""

from __future__ import annotations

import itertools
import json
import math
from functools import cache
from pathlib import Path

import pytest

from marsmarket.errors import InputError
from marsmarket.formats.trace import TraceFile, parse_trace, read_trace
from marsmarket.market import MarketResult
from marsmarket.scenarios import mars
from marsmarket.stack import MissionOptions, MissionReport, plan_and_execute
from marsmarket.stack.trace import write_trace
from marsmarket.verify.missions import check_trace


@cache
def _mission() -> tuple[MarketResult, MissionReport, TraceFile]:
    opts = MissionOptions(kill=(("r4", 30.0),))
    res, rep = plan_and_execute(mars(0, rocks=16, rovers=4), "otrand", 1, 0, options=opts)
    return res, rep, parse_trace(rep.trace.lines())


def test_header_names_the_scenario_and_the_mission() -> None:
    """The header holds the planned scenario and the mission's mode, seed, rates and faults."""
    _, rep, tf = _mission()
    scenario, mission = tf.header["scenario"], tf.header["mission"]
    assert [t["id"] for t in scenario["tasks"]] == [t.id for t in rep.problem.tasks]
    assert (mission["mode"], mission["mapa"], mission["seed"], mission["pose_rate"]) == ("otrand", 1, 0, 2.0)
    assert mission["faults"]["kill"] == [["r4", 30.0]] and mission["craters"] == []


def test_poses_at_two_hertz_from_quiescence_until_the_end() -> None:
    """Pose lines come every 0.5 s of simulated time from the start of execution; a dead rover drops out."""
    _, rep, tf = _mission()
    t0 = next(e["t"] for e in tf.events if e["event"] == "quiescent")
    times = [e["t"] for e in tf.of("pose")]
    assert times[0] == t0 and all(abs((b - a) - 0.5) < 1e-6 for a, b in itertools.pairwise(times[:-1]))
    assert times[-1] - times[-2] <= 0.5 + 1e-9 and times[-1] >= rep.mission_time
    death = tf.of("death")[0]
    assert all(("r4" in e["rovers"]) == (e["t"] <= death["t"]) for e in tf.of("pose"))
    last = [e for e in tf.of("pose") if "r4" in e["rovers"]][-1]["rovers"]["r4"]
    assert last[:2] == pytest.approx([death["x"], death["y"]], abs=0.1)


def test_headings_follow_the_direction_of_travel() -> None:
    """Between two pose lines a moving rover's displacement points along its heading, unless its route changed in
    between (a re-plan while driving turns it there: with auctions that clear as soon as the bids are in, a
    re-auction after a death can re-route a rover within one pose period)."""
    _, _, tf = _mission()
    poses = tf.of("pose")
    routes = tf.of("route")
    checked = 0
    for a, b in itertools.pairwise(poses):
        for r, (x1, y1, _) in a["rovers"].items():
            replanned = any(e["rover"] == r and a["t"] < e["t"] <= b["t"] for e in routes)
            if r in b["rovers"] and not replanned:
                x2, y2, h = b["rovers"][r]
                if math.hypot(x2 - x1, y2 - y1) > 0.3:  # driving, not turning at a rock
                    d = math.degrees(math.atan2(y2 - y1, x2 - x1))
                    assert abs((d - h + 180) % 360 - 180) < 30
                    checked += 1
    assert checked > 100


def test_route_costs_add_up_to_the_plan_at_quiescence() -> None:
    """Each rover's last route before quiescence is its planned route, and the costs add up to the plan's."""
    res, _, tf = _mission()
    t0 = next(e["t"] for e in tf.events if e["event"] == "quiescent")
    last: dict[str, dict] = {}  # type: ignore[type-arg]
    for e in tf.of("route"):
        if e["t"] <= t0:
            last[e["rover"]] = e
    assert {r: tuple(e["tasks"]) for r, e in last.items() if e["tasks"]} == {
        r: seq for r, seq in res.plan.routes.items() if seq
    }
    assert sum(e["cost"] for e in last.values()) == pytest.approx(res.cost(), abs=1e-5)


def test_trace_checks_pass_and_catch_a_broken_trace() -> None:
    """verify's trace rules hold for a real mission; a pose line moved off the grid is reported."""
    _, rep, tf = _mission()
    executed = rep.to_json()
    assert check_trace(executed, tf) == []
    lines = rep.trace.lines()
    i = next(i for i, line in enumerate(lines) if '"event":"pose"' in line)
    j = next(j for j in range(i + 1, len(lines)) if '"event":"pose"' in lines[j])
    bad = json.loads(lines[j])
    bad["t"] = round(bad["t"] - 0.2, 6)
    lines[j] = json.dumps(bad)
    assert "pose_rate" in {v.kind for v in check_trace(executed, parse_trace(lines))}


def test_fifty_rock_trace_stays_small(tmp_path: Path) -> None:
    """The 50-rock, 6-rover mission with a rover death writes a trace of well under a few MB."""
    _, rep = plan_and_execute(mars(0), seed=0, options=MissionOptions(kill=(("r5", 100.0),)))
    write_trace(rep.trace, tmp_path / "t.jsonl")
    size = (tmp_path / "t.jsonl").stat().st_size
    assert size < 1_000_000 and read_trace(tmp_path / "t.jsonl").kinds()["pose"] > 500


def test_pose_rate_must_divide_the_control_rate() -> None:
    """A pose rate that is not a whole fraction of the control rate is refused."""
    with pytest.raises(InputError, match="pose_rate: must divide the control rate"):
        MissionOptions(pose_rate=3.0)
    assert MissionOptions(pose_rate=5.0).pose_rate == 5.0
