"""Tests of marsmarket.market.session: modes, quiescence, faults, determinism."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from marsmarket.bus.sim import Faults
from marsmarket.errors import InputError
from marsmarket.market import OPTRADER, MarketConfig, MarketMonitor, MarketSession, Mode, run_market
from marsmarket.problem import Problem, Rover, Task
from marsmarket.scenarios import mars
from marsmarket.scheduling.scheduler import SchedulerSpec
from marsmarket.verify.knowledge import told


def _all_once(problem: Problem, res) -> bool:  # type: ignore[no-untyped-def]
    done = sorted(t for seq in res.plan.routes.values() for t in seq)
    return done == sorted(t.id for t in problem.tasks if t.id not in res.unassigned)


@pytest.mark.parametrize("mapa", [1, 3, 6])
def test_nrta_holds_ceil_tasks_over_mapa_auctions(mapa: int) -> None:
    """NRTA on the 50-rock field holds exactly ceil(50 / MAPA) auctions (50, 17, 9)."""
    for seed in range(3):
        res = run_market(mars(seed), "nrta", mapa, seed=seed)
        assert res.auctions == math.ceil(50 / mapa)
        assert res.trades == 0 and res.quiescent


@pytest.mark.parametrize("mode", [m.value for m in Mode])
@pytest.mark.parametrize("mapa", [1, 3, 6])
def test_every_mode_allocates_every_task_once(mode: str, mapa: int) -> None:
    """Each mode reaches quiescence with each task on exactly one route and a balanced ledger; fault-free, each
    auction clears one round trip after its call (every callee answers), or at once when it calls nobody."""
    p = mars(1, rocks=20, rovers=4)
    s = MarketSession(p, mode, mapa, seed=1, keep_records=True)
    res = s.run()
    assert res.quiescent and res.ledger_balanced and _all_once(p, res)
    latency = s.config.latency
    spans = [r.closed_at - r.opened_at for r in s.records if r.closed_at is not None]
    assert len(spans) == res.auctions
    assert all(abs(span - (2 * latency if r.called else 0.0)) < 1e-9 for span, r in zip(spans, s.records, strict=True))
    assert res.auction_time >= sum(spans) - 1e-9


def test_same_seed_same_plan_bit_for_bit() -> None:
    """The same seed (and fault seed) gives the same plan and the same numbers."""
    f = Faults(loss=0.2, duplicate=0.1, reorder=True, seed=5)
    a = run_market(mars(2), "otnorm", 3, seed=2, faults=f).to_json()
    b = run_market(mars(2), "otnorm", 3, seed=2, faults=f).to_json()
    a.pop("market_wall_time"), b.pop("market_wall_time")
    assert a == b


#: What the session's property tests draw: every mode (the baseline too), MAPA 1-6 (the paper's 1, 3 and 6 and
#: those between), fields of 1-18 rocks and 1-6 rovers (the paper's 6).
MODES = st.sampled_from(list(Mode))
MAPAS = st.integers(1, 6)
ROCKS = st.integers(1, 18)
ROVERS = st.integers(1, 6)


@given(st.integers(0, 50), MODES, MAPAS, ROCKS, ROVERS)
def test_heavy_faults_still_allocate_every_task_exactly_once(
    seed: int, mode: Mode, mapa: int, rocks: int, rovers: int
) -> None:
    """With 30% loss, duplication and reordering every task ends on exactly one route."""
    p = mars(seed, rocks=rocks, rovers=rovers)
    res = run_market(p, mode, mapa, seed=seed, faults=Faults(loss=0.3, duplicate=0.3, reorder=True, seed=seed))
    assert res.quiescent and res.ledger_balanced and _all_once(p, res)


class _Ownership(MarketMonitor):
    """Checks after every delivered message that each task has exactly one owner."""

    def __init__(self) -> None:
        self.checks = 0

    def on_message(self, session, env) -> None:  # type: ignore[no-untyped-def]
        held: dict[str, list[str]] = {}
        for name, tasks in session.holdings().items():
            for t in tasks:
                held.setdefault(t, []).append(name)
        for award in session.in_flight():
            if award.task not in held:
                held.setdefault(award.task, []).append(f"in flight from {award.seller}")
        assert all(len(v) == 1 for v in held.values()), held
        assert set(held) == {t.id for t in session.problem.tasks}
        self.checks += 1


def test_ownership_is_unique_after_every_message_under_faults() -> None:
    """Every task has exactly one owner (or one in-flight award) after every delivery."""
    mon = _Ownership()
    run_market(
        mars(3, rocks=20, rovers=4),
        "otnorm",
        2,
        seed=3,
        faults=Faults(loss=0.3, duplicate=0.3, reorder=True, seed=3),
        monitor=mon,
    )
    assert mon.checks > 100


def test_trades_never_raise_the_total_cost() -> None:
    """Re-trading from the NRTA allocation only lowers the plan's cost (OTfirst vs NRTA, same awards)."""
    for seed in range(3):
        p = mars(seed)
        nrta = run_market(p, "nrta", 6, seed=seed)
        first = run_market(p, "otfirst", 6, seed=seed)
        assert first.cost() <= nrta.cost() + 1e-6


def test_unassignable_tasks_are_reported_and_left_with_the_optrader() -> None:
    """A task no rover can do stays with the OpTrader and is reported; the rest are done."""
    p = Problem(
        (Rover("r1", 0, 0, instruments=frozenset({"cam"})), Rover("r2", 5, 5)),
        (Task("a", 1, 1, instrument="cam"), Task("b", 2, 2, instrument="laser"), Task("c", 3, 3)),
    )
    # r2 carries everything, so make laser impossible for both
    p = Problem(
        (Rover("r1", 0, 0, instruments=frozenset({"cam"})), Rover("r2", 5, 5, instruments=frozenset())), p.tasks
    )
    res = run_market(p, "otnorm", 1)
    assert res.unassigned == ("b",) and res.quiescent
    assert res.plan.route("r1") and set(res.plan.route("r1")) == {"a", "c"}


def test_zero_tasks_is_quiescent_at_once() -> None:
    """A problem without tasks is quiescent after no auction."""
    res = run_market(Problem((Rover("r", 0, 0),), ()), "otnorm", 1)
    assert res.quiescent and res.auctions == 0 and res.cost() == 0.0


def test_insertion_scheduler_runs_the_same_protocol() -> None:
    """The insertion baseline scheduler also reaches a valid quiescent plan."""
    p = mars(4, rocks=20, rovers=3)
    res = run_market(p, "otnorm", 1, config=MarketConfig(scheduler=SchedulerSpec("insertion")))
    assert res.quiescent and _all_once(p, res) and res.scheduler == "insertion"


def test_bad_options_are_input_errors() -> None:
    """Impossible MAPA, seed, mode or reserved rover ids raise InputError."""
    p = mars(0, rocks=3, rovers=2)
    with pytest.raises(InputError, match="mapa"):
        MarketSession(p, "otnorm", 0)
    with pytest.raises(InputError, match="mode"):
        MarketSession(p, "fast", 1)
    with pytest.raises(InputError, match="seed"):
        MarketSession(p, "otnorm", 1, seed=-1)
    with pytest.raises(InputError, match="reserved"):
        MarketSession(Problem((Rover(OPTRADER, 0, 0),), ()), "otnorm", 1)
    with pytest.raises(InputError, match="auction_seconds"):
        MarketConfig(latency=5.0)


def test_award_to_a_dead_rover_blocks_quiescence() -> None:
    """An award stuck in flight to a killed rover blocks quiescence and names the task; revival finishes it."""
    p = mars(0, rocks=3, rovers=2)
    s = MarketSession(p, "otrand", 1, seed=0)
    s.kill("r1")
    res = s.run()
    if res.pending:  # the random awards picked the dead rover at least once
        assert not res.quiescent
        s.revive("r1")
        res = s.run()
    assert res.quiescent and not res.pending and _all_once(p, res)


def test_revive_does_not_multiply_resends() -> None:
    """Killing and reviving a seller repeatedly keeps a single resend chain per unacknowledged award."""
    p = mars(1, rocks=4, rovers=2)
    s = MarketSession(p, "nrta", 1, seed=1)
    s.kill("r1")
    s.step()  # the OpTrader awards to somebody; r1 is down, so an award to it stays in flight
    for _ in range(5):
        s.revive("r1")
        s.kill("r1")
    sent = s.bus.sent
    s.sim.run_until(s.sim.now + 10 * s.config.ack_timeout)
    per_award = max(1, len(s.in_flight()))
    assert s.bus.sent - sent <= 11 * per_award


def test_a_buyer_refuses_an_award_that_became_too_dear() -> None:
    """An award priced below the buyer's current cost is refused and its task goes back to the seller, refunded."""
    from marsmarket.market.messages import Award

    p = mars(2, rocks=6, rovers=2)
    s = MarketSession(p, "otnorm", 1, seed=2)
    task = p.tasks[0].id
    s.op._held.remove(task)  # the OpTrader sends it, as at a clearing, at a price below any real cost
    award = told(s.problem, Award("<optrader>#99", 1, s.op.name, "r1", task, 0.001))
    s.op.outbox[award.award] = award
    s.op.account.debit(award.award, task, "r1", award.price)
    s.bus.send(s.op.name, "r1", award)
    s.sim.run_until(1.0)
    assert task not in s.traders["r1"].holdings() and task in s.op.holdings()
    assert not s.op.outbox and s.ledger.balanced() and s.rejected == 1


@pytest.mark.parametrize("sync", ["round-robin", "async"])
def test_a_token_lost_with_its_crashed_holder_is_regenerated(sync: str) -> None:
    """A RoboTrader crashes while holding the token: the others regenerate it in a new epoch and trade on
    (blocked while it is down, since it still holds tasks); once it is back the market ends quiescent."""
    p = mars(4, rocks=12, rovers=3)
    s = MarketSession(p, "otnorm", 1, seed=4, config=MarketConfig(sync=sync))
    holder = None
    while holder is None and s.step():
        holder = next((r for r in s.robots if r.holding is not None and r.holdings()), None)
    assert holder is not None
    s.kill(holder.name)
    res = s.run()
    assert s.announced is not None and s.announced.epoch >= 1  # a new token, not the lost one
    assert not res.quiescent
    s.revive(holder.name)
    res = s.run()
    assert res.quiescent and _all_once(p, res) and res.ledger_balanced


@given(st.integers(0, 30), MODES, MAPAS, ROCKS, ROVERS)
def test_async_market_allocates_every_task_once_under_heavy_faults(
    seed: int, mode: Mode, mapa: int, rocks: int, rovers: int
) -> None:
    """Overlapping auctions under 30% loss, duplication and reordering: every task on exactly one route."""
    p = mars(seed, rocks=rocks, rovers=rovers)
    faults = Faults(loss=0.3, duplicate=0.3, reorder=True, seed=seed)
    res = run_market(p, mode, mapa, seed=seed, config=MarketConfig(sync="async"), faults=faults)
    assert res.quiescent and res.ledger_balanced and _all_once(p, res)


@pytest.mark.parametrize("mode", ["otrand", "otnorm", "nrta"])
def test_delays_far_above_the_ack_timeout_still_reach_quiescence(mode: str) -> None:
    """Round trips of up to 24 s against a 1 s ack timeout: the timers adapt, nobody live is skipped for
    ever, and the market ends quiescent (not blocked) with every task held once."""
    p = Problem(
        tuple(Rover(f"r{i}", 0.0, 0.0) for i in range(3)),
        tuple(Task(f"t{i}", 0.0, 0.0, 0.0) for i in range(5)),
    )
    cfg = MarketConfig(scheduler=SchedulerSpec("insertion"), max_rounds=200)
    res = MarketSession(p, mode, 1, 0, faults=Faults(loss=0.3, delay=12.0, seed=1), config=cfg).run()
    assert res.quiescent and not res.pending and _all_once(p, res)


def test_a_session_given_only_a_problem_runs_otnorm_at_mapa_1_seed_0_and_keeps_no_records() -> None:
    """The defaults are the paper's first setting (the same result as OTnorm, MAPA 1, seed 0 said
    explicitly), and no auction record is kept unless asked."""
    p = mars(0, rocks=10, rovers=3)
    s = MarketSession(p)
    res = s.run().to_json()
    explicit = MarketSession(p, "otnorm", 1, seed=0).run().to_json()
    res.pop("market_wall_time"), explicit.pop("market_wall_time")
    assert res == explicit and res["auctions"] > 0 and s.records == []


def test_a_session_not_yet_started_reports_that_nothing_happened() -> None:
    """Before the market opens: nothing announced, no auction, turn or round, not quiescent, and the
    OpTrader holds every task."""
    p = mars(0, rocks=5, rovers=2)
    s = MarketSession(p)
    res = s.result()
    assert s.announced is None and not s.done
    assert (res.auctions, res.turns, res.rounds, res.quiescent) == (0, 0, 0, False)
    assert sorted(s.op.holdings()) == sorted(p.task_index)


def test_run_market_sells_one_task_an_auction_unless_told() -> None:
    """run_market's default MAPA is 1 (the paper's one task per auction): the default run is the MAPA-1 run,
    auction for auction, and not the MAPA-2 one, which needs fewer auctions."""
    p = mars(0, rocks=8, rovers=3)
    default, one, two = run_market(p), run_market(p, mapa=1), run_market(p, mapa=2)
    assert (default.plan, default.auctions, default.turns) == (one.plan, one.auctions, one.turns)
    assert two.auctions < one.auctions


def test_a_step_runs_the_clock_to_the_next_auction_s_close_and_no_further() -> None:
    """Each step of a fault-free run closes exactly one auction, until the last, which closes none and ends it."""
    s = MarketSession(mars(0, rocks=8, rovers=3), "otnorm", 1)
    closed = []
    more = True
    while more:
        before = s.closed
        more = s.step()
        closed.append(s.closed - before)
    assert s.done and closed == [1] * (len(closed) - 1) + [0] and s.closed == len(closed) - 1 > 1


def test_a_step_says_the_run_is_over_when_the_clock_has_nothing_left_to_run() -> None:
    """With every trader crashed nothing is left to happen: step() reports the run over, though it never ended."""
    s = MarketSession(mars(0, rocks=8, rovers=3), "otnorm", 1)
    for name in list(s.traders):
        s.kill(name)
    assert s.step() is False and not s.done


def test_a_run_stopped_by_its_round_cap_reports_the_rounds_and_turns_the_token_made() -> None:
    """A run cut short by max_rounds (no quiescence announced) still counts what its token did: as many rounds
    as the cap, a turn for each trader in each."""
    for cap in (1, 3):
        s = MarketSession(mars(0, rocks=8, rovers=3), "otnorm", 1, config=MarketConfig(max_rounds=cap))
        result = s.run()
        assert not result.quiescent and s.announced is None
        assert (result.rounds, result.turns) == (cap, cap * (len(s.robots) + 1))


def test_a_run_reports_the_wall_time_it_took_not_more() -> None:
    """The result's wall time is the time the run took: at least 0 and at most the time measured around it."""
    import time

    s = MarketSession(mars(0, rocks=4, rovers=2), "otnorm", 1)
    t0 = time.perf_counter()
    result = s.run()
    assert 0.0 <= result.wall_time <= time.perf_counter() - t0
