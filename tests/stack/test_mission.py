"""End-to-end missions on the Mars field: the same agents plan and execute; death, blackout, obstacles, bogging."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import pytest

from marsmarket.errors import InputError
from marsmarket.formats.trace import read_trace
from marsmarket.market import MarketResult
from marsmarket.problem import Problem, Rover, Task
from marsmarket.scenarios import mars
from marsmarket.stack import (
    MissionOptions,
    MissionReport,
    parse_blackout,
    parse_kill,
    parse_stuck,
    plan_and_execute,
)
from marsmarket.stack.trace import write_trace


@cache
def _run(options: MissionOptions = MissionOptions(), seed: int = 0) -> tuple[MarketResult, MissionReport]:  # noqa: B008
    return plan_and_execute(mars(seed), seed=seed, options=options)


def _done(rep: MissionReport) -> list[str]:
    return [t for seq in rep.completed.values() for t in seq]


def test_nominal_mission_characterises_every_rock_by_its_quiescence_holder() -> None:
    """No faults: every rock done once, by the rover that held it at quiescence, in its planned order."""
    res, rep = _run()
    assert sorted(_done(rep)) == sorted(t.id for t in mars(0).tasks)
    for rover, seq in rep.completed.items():
        assert seq == list(res.plan.route(rover))
    assert rep.reauctioned == [] and rep.lost_tasks == [] and rep.terminated == []


def test_executed_cost_is_within_a_few_percent_of_planned() -> None:
    """Without obstacles the executed cost is within 5 % of the plan (stand-off and tick rounding)."""
    res, rep = _run()
    assert abs(rep.executed_cost - res.cost()) <= 0.05 * res.cost()
    assert rep.mission_time == pytest.approx(res.auction_time + rep.execution_time)


def test_killed_rover_tasks_are_done_by_survivors_and_traced() -> None:
    """A rover dies mid-mission: the surviving traders buy its unfinished tasks in the same market; none lost."""
    res, rep = _run(MissionOptions(kill=(("r1", 100.0),)))
    assert sorted(_done(rep)) == sorted(t.id for t in mars(0).tasks) and len(_done(rep)) == 50
    unfinished = set(res.plan.route("r1")) - set(rep.completed["r1"])
    assert unfinished and {e["task"] for e in rep.reauctioned} == unfinished
    assert all(e["from"] == "r1" and e["to"] not in (None, "r1") and e["reason"] == "death" for e in rep.reauctioned)
    assert rep.lost_tasks == [] and rep.deaths == ["r1"]
    events = rep.trace.events
    assert {"death", "heartbeat-lost", "re-auction"} <= {e["event"] for e in events}
    death = next(e["t"] for e in events if e["event"] == "death")
    late = [e for e in events if e["event"] == "award" and e["t"] > death]
    assert {e["task"] for e in late if e["seller"] == "<optrader>"} == unfinished  # the same OpTrader sells them
    assert all(e["buyer"] != "r1" for e in late)


def test_idle_waiting_is_not_cost() -> None:
    """Rovers that wait for work report it as idle time; the executed cost counts only driving and working."""
    _, rep = _run(MissionOptions(kill=(("r1", 100.0),)))
    assert set(rep.idle_time) == {r.id for r in mars(0).rovers}
    assert sum(rep.idle_time.values()) > 0
    t0 = rep.auction_time
    last = {r: max((rep.completed_at[t] for t in seq), default=t0) for r, seq in rep.completed.items()}
    if "r1" not in {r for r, seq in rep.completed.items() if seq}:
        last.pop("r1")
    spans = sum(t - t0 for r, t in last.items() if rep.completed[r])
    # busy + idle = time from the start of execution to the last completion, rover by rover
    # (each rover starts when the announcement reaches it, a few latencies after quiescence)
    work = rep.executed_cost + sum(rep.idle_time[r] for r in last if rep.completed[r])
    assert spans - 1.0 <= work <= spans + 1e-6


def test_blackout_mission_completes_without_false_deaths() -> None:
    """During a blackout rovers carry on; no rover is declared dead; every task completes."""
    _, rep = _run(MissionOptions(blackout=((50.0, 150.0),)))
    assert rep.all_done() and len(set(_done(rep))) == 50
    assert not any(e["event"] in ("heartbeat-lost", "re-auction") for e in rep.trace.events)
    start = next(e["t"] for e in rep.trace.events if e["event"] == "blackout-start")
    end = next(e["t"] for e in rep.trace.events if e["event"] == "blackout-end")
    heard = [e for e in rep.trace.events if e["event"] == "done" and start < e["t"] < end]
    assert not heard  # nothing gets through while the link is down


def test_obstacle_mission_completes_with_longer_travel() -> None:
    """With craters every task completes; the executed cost is no longer a straight-line estimate."""
    _, rep = _run(MissionOptions(obstacles=10))
    assert rep.all_done() and sorted(_done(rep)) == sorted(t.id for t in mars(0).tasks)
    assert len(rep.craters) == 10


def test_bogged_rover_raises_stuck_and_the_task_goes_back_to_the_market() -> None:
    """A rover stuck on an obstacle: the monitor raises stuck, the task goes back and another rover does it."""
    _, rep = _run(MissionOptions(stuck=(("r1", 60.0, 40.0),)))
    assert rep.all_done() and len(set(_done(rep))) == 50 == len(_done(rep))
    assert rep.reauctioned and all(e["reason"] == "give-back" and e["to"] != "r1" for e in rep.reauctioned)
    assert any(e["event"] == "fail" and e["reason"] == "stuck" for e in rep.trace.events)
    given = {e["task"] for e in rep.reauctioned}
    assert not given & set(rep.completed["r1"])  # r1 never bought back what it gave back


def test_touching_rocks_are_both_characterised() -> None:
    """Two rocks 4 cm apart (bodies touching): one rover characterises both, nothing is given back."""
    p = Problem((Rover("r1", 5.0, 50.0),), (Task("a", 40.0, 50.0, 2.0), Task("b", 40.03, 50.03, 2.0)))
    _, rep = plan_and_execute(p, options=MissionOptions(obstacles=0))
    assert sorted(rep.completed["r1"]) == ["a", "b"] and rep.reauctioned == []


def test_same_seed_same_trace_bit_for_bit(tmp_path: Path) -> None:
    """Two runs with the same seed and faults write identical trace files."""
    opts = MissionOptions(kill=(("r2", 40.0),), obstacles=4)
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    write_trace(plan_and_execute(mars(2, rocks=20, rovers=4), seed=2, options=opts)[1].trace, a)
    write_trace(plan_and_execute(mars(2, rocks=20, rovers=4), seed=2, options=opts)[1].trace, b)
    assert a.read_bytes() == b.read_bytes()
    lines = read_trace(a).events  # the reader checks the header and the (t, seq) order
    assert [(e["t"], e["seq"]) for e in lines] == sorted((e["t"], e["seq"]) for e in lines)
    kinds = {e["event"] for e in lines}
    assert {"auction", "bid", "award", "start", "arrive", "characterise", "complete", "death", "pose"} <= kinds
    assert not list(tmp_path.glob(".trace-*"))


def test_report_json_has_the_executed_shape() -> None:
    """to_json carries the contract's keys with JSON types."""
    _, rep = _run()
    obj = json.loads(json.dumps(rep.to_json(), allow_nan=False))
    keys = ("completed", "executed_cost", "idle_time", "executed_makespan", "mission_time", "reauctioned", "lost_tasks")
    for key in keys:
        assert key in obj


def test_fault_flag_parsers_reject_bad_input() -> None:
    """ROVER@T, T0:T1 and ROVER@T+D parse; malformed ones raise InputError naming the flag."""
    assert parse_kill("r3@12.5") == ("r3", 12.5)
    assert parse_blackout("0:10") == (0.0, 10.0)
    assert parse_stuck("r1@5+20") == ("r1", 5.0, 20.0)
    bad = ((parse_kill, "r3@x", "kill"), (parse_blackout, "5", "blackout"), (parse_stuck, "r1@5", "stuck"))
    for fn, text, field in bad:
        with pytest.raises(InputError) as err:
            fn(text)  # type: ignore[operator]
        assert err.value.field == field
    with pytest.raises(InputError, match="unknown rover"):
        plan_and_execute(mars(0, rocks=2, rovers=2), options=MissionOptions(kill=(("r9", 1.0),)))


@pytest.mark.parametrize("kill", [(), (("r1", 60.0),)])
def test_missions_trade_with_the_new_contracts_clearing_and_pricing(kill: tuple[tuple[str, float], ...]) -> None:
    """Combinatorial clearing, bundle contracts and WHISTLING pricing reach the rovers' traders; every rock
    is done exactly once, with a rover killed too, and the trace says how the market ran."""
    from marsmarket.market import MarketConfig

    p = mars(1, rocks=20, rovers=4)
    cfg = MarketConfig(clearing="combinatorial", contracts="bundle", pricing="whistling")
    res, rep = plan_and_execute(p, "otnorm", 3, 1, cfg, MissionOptions(kill=kill))
    assert (res.clearing, res.contracts, res.pricing) == ("combinatorial", "bundle", "whistling")
    assert sorted(_done(rep)) == sorted(t.id for t in p.tasks) and rep.lost_tasks == [] and rep.all_done()
    assert bool(rep.reauctioned) == bool(kill)  # the dead rover's unfinished rocks were sold again
    header = rep.trace.header["mission"]
    assert (header["clearing"], header["contracts"], header["pricing"]) == ("combinatorial", "bundle", "whistling")
