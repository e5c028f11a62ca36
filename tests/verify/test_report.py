"""Tests of marsmarket.verify.verify_files: the JSON shape, the summary, bad files as InputError."""

from __future__ import annotations

import inspect
import json
from pathlib import Path

import pytest

from marsmarket.errors import InputError
from marsmarket.io import save_scenario
from marsmarket.market import MarketConfig, run_market
from marsmarket.plan import Plan
from marsmarket.plan_files import save_plan
from marsmarket.problem import Problem, Rover, Task
from marsmarket.scenarios import mars
from marsmarket.verify import report, verify_files
from marsmarket.verify.certify import certify

#: A round cap, so that a broken market cannot hang the suite.
BOUNDED = MarketConfig(max_rounds=300)


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path]:
    p = mars(2, rocks=8, rovers=3)
    save_scenario(p, tmp_path / "s.toml")
    plan = run_market(p, "otnorm", 1, seed=2, config=BOUNDED).plan
    save_plan(plan, tmp_path / "p.json", {"claimed_cost": plan.cost(p)})
    return tmp_path / "p.json", tmp_path / "s.toml"


def test_valid_plan_file_json_shape(files: tuple[Path, Path]) -> None:
    """A valid plan gives exactly valid, violations, cost, travel, objective, its value and the schedule; exit 0."""
    rep = verify_files(*files)
    out = rep.to_json()
    keys = ["valid", "violations", "cost", "travel", "objective", "objective_value", "schedule"]
    assert list(out) == keys and out["valid"] is True and out["violations"] == []
    assert out["objective"] == "minsum" and out["objective_value"] == out["cost"]
    assert rep.exit_status == 0 and "valid" in rep.summary()
    json.dumps(out, allow_nan=False)


def test_certify_adds_bound_gap_and_proof(files: tuple[Path, Path]) -> None:
    """With certify the JSON also has bound, gap, proven_optimal (finite or null)."""
    out = verify_files(*files, certify=True).to_json()
    assert {"bound", "gap", "proven_optimal"} <= set(out)
    assert out["bound"] <= out["cost"] + 1e-6 and 0.0 <= out["gap"] < 1.0
    json.dumps(out, allow_nan=False)


def test_invalid_plan_lists_violations(files: tuple[Path, Path], tmp_path: Path) -> None:
    """A broken plan is invalid, exit status 1, each violation with kind/message/task/rover."""
    _, scenario = files
    bad = tmp_path / "bad.json"
    save_plan(Plan({"r1": ["rock-01", "rock-01"], "zz": []}), bad, {"claimed_cost": 3.0})
    rep = verify_files(bad, scenario, certify=True)
    out = rep.to_json()
    assert out["valid"] is False and rep.exit_status == 1 and out["cost"] is None
    assert {"unknown_rover", "duplicate_task", "missing_task"} <= {v["kind"] for v in out["violations"]}
    assert all(list(v) == ["kind", "message", "task", "rover"] for v in out["violations"])
    assert out["proven_optimal"] is False
    assert len(rep.summary().splitlines()) == 2 + len(out["violations"])


def test_bad_files_are_input_errors_naming_the_file(files: tuple[Path, Path], tmp_path: Path) -> None:
    """A missing, broken or wrongly typed plan or scenario file is an InputError naming it."""
    plan, scenario = files
    broken = tmp_path / "broken.json"
    broken.write_text('{"routes": ')
    typed = tmp_path / "typed.json"
    typed.write_text('{"routes": {"r1": []}, "claimed_cost": "cheap"}')
    for args in [
        (tmp_path / "nope.json", scenario),
        (plan, tmp_path / "nope.toml"),
        (broken, scenario),
        (typed, scenario),
    ]:
        with pytest.raises(InputError) as info:
            verify_files(*args)
        msg = str(info.value)
        assert "\n" not in msg and (str(args[0]) in msg or str(args[1]) in msg)
    with pytest.raises(InputError, match="claimed_cost"):
        verify_files(typed, scenario)


def test_violations_are_one_line_and_carried_by_their_exception() -> None:
    """A violation's message is collapsed to one line; InvariantViolation carries it and prints it."""
    from marsmarket.verify import InvariantViolation
    from marsmarket.verify.violations import Violation

    v = Violation("ledger", "paid 3\n  received\t2 ", task="t", rover="r")
    assert v.message == "paid 3 received 2" and str(v) == "ledger: paid 3 received 2"
    exc = InvariantViolation(v)
    assert exc.violation is v and str(exc) == str(v)


def test_a_plan_made_on_another_scenario_warns_or_under_strict_is_invalid(files: tuple[Path, Path]) -> None:
    """A plan whose scenario key names another scenario is valid with one warning; under strict it is invalid
    with a scenario violation; a plan naming its own scenario is valid and silent either way."""
    from marsmarket.verify import verify_plan

    p = mars(2, rocks=8, rovers=3)
    plan = run_market(p, "otnorm", 1, seed=2, config=BOUNDED).plan
    other, own = {"scenario": "mars-77"}, {"scenario": p.name}
    lax = verify_plan(p, plan, other)
    assert lax.valid and len(lax.warnings) == 1 and "mars-77" in lax.warnings[0] and "warning: " in lax.summary()
    assert lax.to_json()["warnings"] == list(lax.warnings)
    strict = verify_plan(p, plan, other, strict=True)
    assert not strict.valid and [v.kind for v in strict.violations] == ["scenario"] and not strict.warnings
    for s in (False, True):
        quiet = verify_plan(p, plan, own, strict=s)
        assert quiet.valid and not quiet.warnings and not quiet.violations


def test_a_report_is_its_verdict_whatever_the_file(files: tuple[Path, Path]) -> None:
    """The same plan checked from a file and in memory gives equal reports (the source is only a label); by
    default no certificate is made and the summary says valid."""
    from marsmarket.plan_files import load_plan
    from marsmarket.verify import verify_plan

    from_file = verify_files(*files)
    plan, extra = load_plan(files[0])
    in_memory = verify_plan(mars(2, rocks=8, rovers=3), plan, extra)
    assert from_file == in_memory and from_file.source != in_memory.source
    assert in_memory.certificate is None and in_memory.bound is None and not in_memory.proven_optimal
    assert in_memory.summary().startswith("plan: valid, cost ")


def test_the_reports_bound_gap_and_proof_are_its_certificates(files: tuple[Path, Path]) -> None:
    """A certified report's bound, gap and proof are its certificate's; an uncertified one has none."""
    rep = verify_files(*files, certify=True)
    cert = rep.certificate
    assert cert is not None and (rep.bound, rep.gap, rep.proven_optimal) == (cert.bound, cert.gap, cert.proven_optimal)
    plain = verify_files(*files)
    assert (plain.bound, plain.gap) == (None, None) and plain.proven_optimal is False


def test_a_certificate_asked_for_without_a_budget_gets_the_budget_certify_defaults_to(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """verify_plan and verify_files, asked to certify with no time_limit, hand certify the budget certify
    itself defaults to: the entry points agree on one default."""
    budgets: list[float | None] = []
    monkeypatch.setattr(report, "certify", lambda problem, plan, *, time_limit: budgets.append(time_limit))
    p = Problem((Rover("r", 0, 0),), (Task("a", 3, 4),))
    (tmp_path / "p.json").write_text(json.dumps({"routes": {"r": ["a"]}}))
    report.verify_plan(p, Plan({"r": ["a"]}), certify_plan=True)
    verify_files(tmp_path / "p.json", p, certify=True)
    default = inspect.signature(certify).parameters["time_limit"].default
    assert budgets == [default, default] and default == 10.0


def test_the_report_s_travel_is_the_plan_s_route_travel_and_unknown_without_every_route() -> None:
    """travel is the sum of the routes' travel times when every route is known, and None when one is not."""
    from marsmarket.verify.report import verify_plan

    p = Problem((Rover("r1", 0, 0, speed=2.0), Rover("r2", 9, 0)), (Task("a", 3, 4), Task("b", 9, 2)))
    rep = verify_plan(p, Plan({"r1": ["a"], "r2": ["b"]}))
    assert rep.travel == pytest.approx(5.0 / 2.0 + 2.0)
    assert verify_plan(p, Plan({"r1": ["a", "b"], "zz": []})).travel is None


def test_the_summary_shows_the_travel_for_a_constrained_scenario_or_a_vrplib_cost_claim_only() -> None:
    """The summary line gives the travel beside the cost for a constrained scenario (alone enough) or a plan
    claiming a VRPLIB Cost, not for a plain euclidean one; a report made by hand shows none unless told."""
    from marsmarket.verify.report import VerifyReport, verify_plan

    plain = Problem((Rover("r1", 0, 0),), (Task("a", 3, 4),))
    shifted = Problem((Rover("r1", 0, 0, shift=(0, 100)),), (Task("a", 3, 4),))
    assert shifted.constrained and shifted.metric == "euclidean" and not plain.constrained
    plan = Plan({"r1": ["a"]})
    assert "travel" not in verify_plan(plain, plan).summary()
    assert "(travel 5 s)" in verify_plan(shifted, plan).summary()
    assert "(travel 5 s)" in verify_plan(plain, plan, {"vrplib_cost": 5}).summary()
    assert "travel" not in VerifyReport(True, (), 5.0, travel=5.0).summary()
