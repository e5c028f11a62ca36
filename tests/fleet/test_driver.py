"""marsmarket fleet: the team as processes on 127.0.0.1, the same plan as the sim bus, real kills and pauses.

Every run here is bounded by the fleet's own ``--timeout`` (the driver then
stops every process it started); each test also checks that every process
the driver started is gone when it returns.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest

from marsmarket.cli import main
from marsmarket.formats.trace import read_trace

SMALL = ["--rocks", "6", "--rovers", "3", "--auction-seconds", "0.1", "--timeout", "120"]
#: A market that still trades at 0.3 s (auctions close when the bids are in: 6 rocks are quiescent in about
#: 0.4 s of wall, 20 in about 1.5 s), so a fault at 0.3 s lands during trading, not after quiescence.
TRADING = ["--rocks", "20", "--rovers", "3", "--auction-seconds", "0.1", "--timeout", "120"]
MISSION = ["--rocks", "5", "--rovers", "3", "--auction-seconds", "0.1", "--execute", "--speed", "15",
           "--timeout", "180"]  # fmt: skip
FAST_WATCH = ["--heartbeat-period", "0.5", "--heartbeat-timeout", "2"]  # a death noticed within 2 s


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict[str, Any]]:
    code = main([*argv, "--json", "-q"])
    out = capsys.readouterr().out
    return code, json.loads(out.strip().splitlines()[-1])


def _gone(result: dict[str, Any]) -> None:
    """No process of the run is left (each was stopped and reaped by its id)."""
    pids = [p["pid"] for p in result["processes"]]
    assert len(pids) == len(set(pids)) >= 2
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def _held_once(result: dict[str, Any], tasks: int) -> None:
    held = [t for route in result["routes"].values() for t in route]
    assert len(held) == len(set(held)) == tasks


@pytest.mark.parametrize("seed", [4])
def test_fleet_ends_with_the_sim_plan_in_round_robin(capsys: pytest.CaptureFixture[str], seed: int) -> None:
    """Same scenario and seed, round robin: the Zenoh fleet and the in-process market end with the same plan."""
    code, fleet = _json(capsys, "fleet", *SMALL, "--seed", str(seed))
    assert code == 0 and fleet["transport"] == "zenoh" and fleet["quiescent"]
    _, sim = _json(capsys, "run", "--rocks", "6", "--rovers", "3", "--seed", str(seed))
    assert fleet["routes"] == sim["routes"] and fleet["cost"] == sim["cost"]
    assert fleet["rejected_messages"] == 0 and fleet["messages"]["agent_delivered"] > 0
    assert {p["role"] for p in fleet["processes"]} == {"optrader", "rover"} and len(fleet["processes"]) == 4
    assert all(p.get("exit") == 0 for p in fleet["processes"])
    # each wall time named for what it measures: the market to quiescence (mission time over --speed) within the
    # team's run from the first process's start; no unnamed `wall_time`
    assert fleet["market_wall_time"] == pytest.approx(fleet["auction_time"] / fleet["scale"])
    assert 0 < fleet["market_wall_time"] < fleet["team_wall_time"]
    assert not {"wall_time", "fleet_wall_time", "total_cost"} & set(fleet)
    _gone(fleet)


def test_fleet_of_a_scenario_with_instruments_whatever_each_process_s_hash_seed() -> None:
    """`fleet examples/field.toml` with PYTHONHASHSEED=random (the driver and every process it starts hash strings
    with their own seed; the field's rovers carry instrument sets): every rover joins and the run ends with run's
    plan and cost. The scenario digest that compared reprs of frozensets refused a rover at random here
    (benchmarks/bench_fleet_hashseed.py repeats it 20 times)."""
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONHASHSEED": "random"}
    py = [sys.executable, "-m", "marsmarket"]
    field = str(root / "examples" / "field.toml")
    fleet = subprocess.run([*py, "fleet", field, "--timeout", "300", "--json", "-q"], capture_output=True, env=env,
                           timeout=600)  # fmt: skip
    assert fleet.returncode == 0, fleet.stderr.decode()
    out = json.loads(fleet.stdout)
    ref = json.loads(subprocess.run([*py, "run", field, "--json"], capture_output=True, check=True).stdout)
    assert out["routes"] == ref["routes"] and out["cost"] == ref["cost"] and out["quiescent"]
    _gone(out)


def test_fleet_with_a_team_directory_uses_its_keys_and_leaves_it_as_it_was(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """fleet --team TEAM_DIR: the processes sign with the team's keys and start from agent files the driver writes
    from its own scenario (in its temporary directory); TEAM_DIR is left byte for byte as keys wrote it."""
    team = tmp_path / "team"
    assert main(["keys", str(team), "--rocks", "6", "--rovers", "3", "--seed", "4", "-q"]) == 0
    before = {p.name: p.read_bytes() for p in team.iterdir()}
    code, fleet = _json(capsys, "fleet", *SMALL, "--seed", "4", "--team", str(team))
    assert code == 0 and fleet["quiescent"] and fleet["rejected_messages"] == 0
    _, sim = _json(capsys, "run", "--rocks", "6", "--rovers", "3", "--seed", "4")
    assert fleet["routes"] == sim["routes"]
    assert {p.name: p.read_bytes() for p in team.iterdir()} == before
    _gone(fleet)


def test_kill_during_trading_resells_its_tasks(capsys: pytest.CaptureFixture[str]) -> None:
    """A rover SIGKILLed while the market trades: the survivors hold every task, each once."""
    code, out = _json(capsys, "fleet", *TRADING, "--seed", "2", "--kill", "r2@0.3", *FAST_WATCH)
    assert code == 0 and out["quiescent"] and not out["unallocated"]
    assert [f["fault"] for f in out["faults_applied"]] == ["kill"]
    assert out["routes"]["r2"] == [] and "r2" in out["not_reported"]
    _held_once(out, 20)
    _gone(out)


def test_kill_during_execution_every_task_done_once(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """A rover SIGKILLed while driving: its tasks are done by the others, every task exactly once; the trace
    is a whole mission trace (the one reader takes it, its end record is there) with the death in it."""
    trace = tmp_path / "fleet.jsonl"
    code, out = _json(capsys, "fleet", *MISSION, "--seed", "3", "--kill", "r2@15", "--trace", str(trace))
    ex = out["executed"]
    assert code == 0 and ex["success"] and ex["deaths"] == ["r2"]
    assert not ex["lost_tasks"] and not ex["unfinished"] and ex["done_twice"] == []
    assert sorted(ex["completions"]) == sorted(f"rock-{i:02d}" for i in range(1, 6))
    tf = read_trace(trace)
    assert tf.ended and tf.header["mission"]["mode"] == out["mode"] and len(tf.header["scenario"]["tasks"]) == 5
    assert [e["rover"] for e in tf.of("death")] == ["r2"] and len(tf.of("complete")) == 5
    _gone(out)


def test_pause_during_execution_every_task_done_once(capsys: pytest.CaptureFixture[str]) -> None:
    """A rover SIGSTOPped long enough to be declared dead, then continued: no task is lost or done twice."""
    code, out = _json(capsys, "fleet", *MISSION, "--seed", "3", "--pause", "r2@15+12")
    ex = out["executed"]
    assert code == 0 and ex["success"], ex
    assert [f["fault"] for f in out["faults_applied"]] == ["pause", "continue"]
    assert not ex["lost_tasks"] and not ex["unfinished"] and ex["done_twice"] == []
    assert ex["deaths"] == []  # declared dead (by mistake) or not, it never died
    _gone(out)


def test_a_restarted_rover_rejoins_from_its_journal(capsys: pytest.CaptureFixture[str]) -> None:
    """Killed while trading and started again at once: it rejoins with its journal, nothing held twice."""
    code, out = _json(capsys, "fleet", *TRADING, "--seed", "2", "--kill", "r2@0.3", "--restart", "r2@0.8")
    assert code == 0 and out["quiescent"] and not out["unallocated"]
    r2 = [p for p in out["processes"] if p["agent"] == "r2"]
    assert len(r2) == 2 and r2[0]["exit"] == "SIGKILL"
    assert r2[1].get("restored") and r2[1].get("exit") == 0
    _held_once(out, 20)
    _gone(out)


def test_a_rover_killed_while_executing_and_restarted_does_every_task_once(capsys: pytest.CaptureFixture[str]) -> None:
    """Killed while driving and started again with its journal: it rejoins (dropping what was sold again if it
    was declared dead meanwhile), the mission succeeds and every task is completed exactly once."""
    slower = [*MISSION[: MISSION.index("--speed")], "--speed", "5", *MISSION[MISSION.index("--speed") + 2 :]]
    # at --speed 5 the mission outlasts the new process's start-up (a few wall seconds on a loaded machine)
    code, out = _json(capsys, "fleet", *slower, "--seed", "3", "--kill", "r2@15", "--restart", "r2@16")
    ex = out["executed"]
    assert code == 0 and ex["success"], ex
    assert [f["fault"] for f in out["faults_applied"]] == ["kill", "restart"]
    r2 = [p for p in out["processes"] if p["agent"] == "r2"]
    assert len(r2) == 2 and r2[0]["exit"] == "SIGKILL" and r2[1].get("restored") and r2[1]["exit"] == 0
    assert ex["completions"] == dict.fromkeys(ex["completions"], 1)
    assert sorted(ex["completions"]) == sorted(f"rock-{i:02d}" for i in range(1, 6))
    assert not ex["lost_tasks"] and not ex["unfinished"] and ex["deaths"] == []
    _gone(out)


def test_hostile_messages_are_all_refused_and_the_plan_is_unchanged(capsys: pytest.CaptureFixture[str]) -> None:
    """10,000 messages from an intruder, a forger, a replayer and garbage: none accepted, same plan, counts given."""
    code, out = _json(capsys, "fleet", *SMALL, "--seed", "1", "--attack", "2500")
    a = out["attack"]
    assert code == 0 and out["quiescent"] and "error" not in a
    assert a["sent_total"] == 10_000 == a["refused_total"] and a["all_processes_reported"]
    r, sent = a["refused"], a["sent"]
    assert r["unknown-sender"] >= sent["intruder"] and r["bad-signature"] >= sent["forger"]
    assert r["replay"] == sent["replay"] and r["undecodable"] == 0
    _, sim = _json(capsys, "run", "--rocks", "6", "--rovers", "3", "--seed", "1")
    assert out["routes"] == sim["routes"]
    _gone(out)


@pytest.mark.parametrize(
    ("argv", "field"),
    [(["--kill", "r9@1"], "--kill"), (["--pause", "r1@3"], "--pause"), (["--kill", "r1@3", "--transport", "sim"],
     "--transport"), (["--heartbeat-timeout", "1"], "--heartbeat-timeout")],
)  # fmt: skip
def test_bad_fleet_options_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str], field: str) -> None:
    """A fault that names no rover, a pause without a duration, faults on the sim bus: one line, status 2."""
    assert main(["fleet", "--rocks", "3", "--rovers", "2", *argv]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err and len(err.strip().splitlines()) <= 2


def _children(pid: int) -> set[int]:
    out: set[int] = set()
    for tid in os.listdir(f"/proc/{pid}/task"):
        with open(f"/proc/{pid}/task/{tid}/children") as fh:
            out |= {int(c) for c in fh.read().split()}
    return out


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


def _wait_children(pid: int, n: int) -> set[int]:
    """The child processes of ``pid`` once there are ``n`` of them and each runs its agent (at most a minute).

    A child forked but not yet exec'd still shows its parent's command line, so the count alone could find a
    rover that does not say it is one yet.
    """
    kids: set[int] = set()
    for _ in range(600):
        kids = _children(pid)
        agents = [k for k in kids if b"\0rover\0" in _cmdline(k) or b"\0optrader\0" in _cmdline(k)]
        if len(kids) == n and len(agents) == n:
            break
        time.sleep(0.1)
    return kids


def _assert_gone(kids: set[int]) -> None:
    """Every one of ``kids`` has exited (waiting at most 10 s)."""
    for _ in range(100):
        if not any(_alive(k) for k in kids):
            break
        time.sleep(0.1)
    assert not [k for k in kids if _alive(k)]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_ctrl_c_stops_every_process_it_started(tmp_path: Path) -> None:
    """SIGINT to a running fleet: it exits 130 and none of the processes it started is left."""
    # at real time (--speed 1): still running when it is stopped
    argv = [sys.executable, "-m", "marsmarket", "fleet", "--rocks", "6", "--rovers", "3", "--execute",
            "--speed", "1", "-q"]  # fmt: skip
    fleet = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=tmp_path)
    try:
        kids = _wait_children(fleet.pid, 4)  # until the OpTrader and the three rovers run
        assert len(kids) == 4
        time.sleep(1.0)
        fleet.send_signal(signal.SIGINT)
        _, err = fleet.communicate(timeout=60)
        assert fleet.returncode == 130 and b"interrupted" in err
        _assert_gone(kids)
    finally:
        if fleet.poll() is None:
            fleet.kill()
            fleet.wait()


def test_a_marsmarket_folder_in_the_working_directory_does_not_replace_the_agents(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Run from inside another checkout (a ``marsmarket`` folder here): the agents are still this installation's."""
    shadow = tmp_path / "marsmarket"
    shadow.mkdir()
    (shadow / "__init__.py").write_text("")
    (shadow / "__main__.py").write_text('raise SystemExit("not the installed marsmarket")\n')
    monkeypatch.chdir(tmp_path)
    code, out = _json(capsys, "fleet", *SMALL, "--seed", "1")
    assert code == 0 and out["quiescent"] and not out["unallocated"]
    _gone(out)


def test_swap_contracts_end_with_the_sim_plan_over_zenoh(capsys: pytest.CaptureFixture[str]) -> None:
    """--contracts swap reaches every process: the Zenoh fleet ends with the in-process plan (a field with swaps)."""
    argv = ["--rocks", "8", "--rovers", "3", "--mapa", "3", "--seed", "3", "--contracts", "swap"]
    code, fleet = _json(capsys, "fleet", *argv, "--auction-seconds", "0.1", "--timeout", "120")
    assert code == 0 and fleet["quiescent"] and fleet["contracts"] == "swap"
    _, sim = _json(capsys, "run", *argv)
    _, paper = _json(capsys, "run", *argv[:-2])
    assert fleet["routes"] == sim["routes"] != paper["routes"] and fleet["rejected_messages"] == 0
    _gone(fleet)


FAST = ["--rocks", "4", "--rovers", "2", "--auction-seconds", "0.1", "--speed", "20", "--timeout", "120"]


def _started_under(folder: Path) -> list[int]:
    """The live processes whose command line names ``folder`` (the agents of a run whose files are there)."""
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit() and int(entry) != os.getpid():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as fh:
                    if str(folder).encode() in fh.read() and _alive(int(entry)):
                        pids.append(int(entry))
            except OSError:  # gone meanwhile
                continue
    return pids


def test_a_rover_that_dies_at_start_up_ends_the_run_naming_it(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Rover r2's process cannot import Zenoh and exits at once: the fleet stops at once with one line naming r2
    and its own last line, the status of a failed run, no --trace written and none of its processes left."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(
        'import sys\nif sys.argv[1:3] == ["rover", "--config"] and sys.argv[3].endswith("rover-r2.toml"):\n'
        '    sys.modules["zenoh"] = None\n'
    )
    monkeypatch.setenv("PYTHONPATH", str(site))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # the agents' files, named on their command lines
    trace = tmp_path / "fleet.jsonl"
    code = main(["fleet", *FAST, "--trace", str(trace), "--json", "-q"])
    captured = capsys.readouterr()
    assert code == 1 and json.loads(captured.out) == {"error": json.loads(captured.out)["error"], "status": 1}
    mine = [line for line in captured.err.splitlines() if "fleet:" in line]
    assert mine == [
        "marsmarket: error: fleet: rover r2 exited with status 1 at start-up: internal error: ModuleNotFoundError: "
        "import of zenoh halted; None in sys.modules (--debug shows the traceback)"
    ]
    assert not trace.exists() and "Traceback" not in captured.err
    assert _started_under(tmp_path) == []


@pytest.mark.parametrize(("restart", "code"), [([], 1), (["--restart", "r2@40"], 0)])
def test_with_every_rover_killed_the_run_ends_unless_one_is_due_back(
    capsys: pytest.CaptureFixture[str], restart: list[str], code: int
) -> None:
    """Every rover SIGKILLed: the run ends failed (stopped no-rovers, every task undone) instead of auctioning to
    --timeout; a --restart still to come keeps it waiting, and the restarted rover then does every task."""
    status, out = _json(capsys, "fleet", *FAST, "--seed", "1", "--kill", "r1@0.2", "--kill", "r2@0.2", *restart)
    assert status == code
    if restart:
        assert out["quiescent"] and out["stopped"] == "done" and out["routes"]["r1"] == []
        _held_once(out, 4)
    else:
        assert out["stopped"] == "no-rovers" and not out["quiescent"]
        assert out["undone"] == [f"rock-{i:02d}" for i in range(1, 5)]
    _gone(out)


def test_a_rover_killed_by_someone_else_ends_the_run_naming_it(tmp_path: Path) -> None:
    """Rover r2's process SIGKILLed by another process than the fleet (no --kill): the fleet stops every process and
    exits 1 with one line saying r2 was killed by SIGKILL while the mission ran."""
    # at real time (--speed 1): still running when it is stopped
    argv = [sys.executable, "-m", "marsmarket", "fleet", "--rocks", "4", "--rovers", "2", "--execute",
            "--speed", "1", "-q"]  # fmt: skip
    fleet = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=tmp_path)
    try:
        kids = _wait_children(fleet.pid, 3)  # until the OpTrader and the two rovers run
        r2 = [k for k in kids if b"/rover-r2.toml\0" in Path(f"/proc/{k}/cmdline").read_bytes()]
        assert len(r2) == 1
        time.sleep(3.0)  # the market opens (its events show the mission time of the death)
        os.kill(r2[0], signal.SIGKILL)
        _, err = fleet.communicate(timeout=60)
        lines = err.decode().strip().splitlines()
        assert fleet.returncode == 1 and len(lines) == 1, lines
        assert lines[0].startswith("marsmarket: error: fleet: rover r2 was killed by SIGKILL at ")
        _assert_gone(kids)
    finally:
        if fleet.poll() is None:
            fleet.kill()
            fleet.wait()


def test_a_run_stopped_before_any_message_is_a_failed_run_in_valid_json(capsys: pytest.CaptureFixture[str]) -> None:
    """--timeout 0.001: the OpTrader stops as the market opens; the result is valid JSON (a latency not measured
    is null, not NaN), stopped "timeout", every task undone, exit 1."""
    code, out = _json(capsys, "fleet", *FAST, "--timeout", "0.001")
    assert code == 1 and out["stopped"] == "timeout" and not out["quiescent"]
    lat = out["latency"]  # none measured, as a rule (the market stops 1 ms after it opens): null, never NaN
    assert (lat["p50_ms"] is None) == (lat["count"] == 0) and out["auction_time"] >= 0.0
    assert out["undone"] == [f"rock-{i:02d}" for i in range(1, 5)]
    _gone(out)


@pytest.mark.slow  # the pause must outlast Zenoh's 10 s lease: 15 wall seconds
def test_every_rover_paused_past_its_session_s_lease_rejoins(capsys: pytest.CaptureFixture[str]) -> None:
    """Both rovers SIGSTOPped for 15 wall seconds: their sessions lapse (no rover present), yet the OpTrader waits
    for the pauses' ends and the rovers, continued, wait for the OpTrader to be back in sight: the market ends
    quiescent with every task held once."""
    code, out = _json(capsys, "fleet", *FAST, "--pause", "r1@0.2+300", "--pause", "r2@0.2+300")
    assert code == 0 and out["quiescent"] and out["stopped"] == "done"
    _held_once(out, 4)
    _gone(out)
