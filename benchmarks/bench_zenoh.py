"""Benchmark of the team as processes over Zenoh on 127.0.0.1 (``marsmarket fleet``), against the sim bus.

Run: ``python benchmarks/bench_zenoh.py [--seeds 10] [--fault-runs 20] [--only plan,faults,attack,cpu] [--keep DIR]``.

* ``plan``: for each seed, the 50 rocks x 6 rovers field in round-robin mode
  over Zenoh with ``--auction-seconds 0.05`` and ``marsmarket run`` (the sim
  bus): same plan or not, cost difference, and the Zenoh run's wall time,
  messages per second, p50 / p99 one-way latency, CPU time and peak memory
  of every process (from ``wait4``).
* ``faults``: a smaller field executed (``--execute``) with a rover
  SIGKILLed while trading, SIGKILLed while executing, SIGKILLed while
  executing and started again a second later (``--restart``, from its
  journal), and SIGSTOPped for longer than the heartbeat timeout while
  executing: tasks done once, lost, unfinished, done twice, rovers that
  really died, declarations of death (a rover stopped or starved of CPU is
  declared dead by mistake and rejoins), and the mission check.
* ``cpu``: the 200 rocks x 10 rovers field (``--cpu-rocks``, ``--cpu-rovers``),
  ``--auction-seconds 0.05``, over Zenoh (11 processes) and in one process
  (``marsmarket run``): same plan, wall time, CPU summed over the processes
  and of each, their start-up (interpreter and imports), messages, bytes,
  and CPU per message (with and without start-up), against the in-process
  market's CPU.
* ``attack``: ``fleet --attack 2500`` (10,000 hostile messages: intruder,
  forger, replay, garbage): refused by reason, accepted.

Every run is a ``marsmarket`` subprocess; its JSON is parsed.  Measures and
prints; asserts nothing.  The machine's other load shows in the timings.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from typing import Any

PY = [sys.executable, "-m", "marsmarket"]


def _cli(*argv: str) -> dict[str, Any]:
    p = subprocess.run([*PY, *argv, "--json", "-q"], capture_output=True, text=True)
    lines = p.stdout.strip().splitlines()
    if not lines:
        return {"error": p.stderr.strip()[-300:], "status": p.returncode}
    out: dict[str, Any] = json.loads(lines[-1])
    out["status"] = p.returncode
    return out


def _q(values: list[float], q: float) -> float:
    return statistics.quantiles(values, n=100)[int(q) - 1] if len(values) > 1 else values[0]


def plan(seeds: range, rocks: int, rovers: int) -> None:
    print(f"== plan: {rocks} rocks x {rovers} rovers, round robin, zenoh --auction-seconds 0.05 vs sim bus (run)")
    print("seed  same-plan  cost-sim   cost-zenoh  diff%   auctions  wall-s  msgs   msg/s  p50-ms  p99-ms  rejected")
    field = ["--rocks", str(rocks), "--rovers", str(rovers)]
    procs: list[dict[str, Any]] = []
    same = 0
    for s in seeds:
        sim = _cli("run", *field, "--seed", str(s))
        z = _cli("fleet", *field, "--seed", str(s), "--auction-seconds", "0.05", "--timeout", "900")
        if "routes" not in z:
            print(f"{s:4d}  zenoh run failed: {z.get('error')}")
            continue
        eq = z["routes"] == sim["routes"]
        same += eq
        diff = 100.0 * (z["cost"] - sim["cost"]) / sim["cost"]
        lat, msgs = z["latency"], z["messages"]["agent_delivered"]
        print(f"{s:4d}  {eq!s:9}  {sim['cost']:9.2f}  {z['cost']:9.2f}  {diff:+6.3f}  {z['auctions']:8d}"
              f"  {z['market_wall_time']:6.2f}  {msgs:5d}  {z['messages_per_second']:6.0f}  {lat['p50_ms']:6.2f}"
              f"  {lat['p99_ms']:6.2f}  {z['rejected_messages']:8d}")  # fmt: skip
        procs += z["processes"]
    print(f"same plan in {same} of {len(seeds)} seeds")
    print("per process over all seeds (CPU = user + system, s; peak RSS, MB):")
    print("role      n   cpu-median  cpu-max  rss-median  rss-max")
    for role in ("optrader", "rover"):
        ps = [p for p in procs if p.get("role") == role and "cpu_user" in p]
        if not ps:
            continue
        cpu = [p["cpu_user"] + p["cpu_system"] for p in ps]
        rss = [p["max_rss_kb"] / 1024 for p in ps]
        print(f"{role:8} {len(ps):3d}  {statistics.median(cpu):10.2f}  {max(cpu):7.2f}  {statistics.median(rss):10.1f}"
              f"  {max(rss):7.1f}")  # fmt: skip


def faults(runs: int, rocks: int, rovers: int, speed: float, keep: str | None = None) -> None:
    print(f"== faults: {rocks} rocks x {rovers} rovers executed at --speed {speed:g}, r3 killed / paused, {runs} seeds")
    print("case              runs  success  all-done-once  lost  unfinished  done-twice  deaths  declared  wall-s-med")
    field = ["--rocks", str(rocks), "--rovers", str(rovers), "--execute", "--speed", str(speed),
             "--auction-seconds", "0.1", "--timeout", "900"]  # fmt: skip
    names = ("kill trading", "kill executing", "restart executing", "pause executing")
    rows: dict[str, list[dict[str, Any]]] = {name: [] for name in names}
    for s in range(runs):
        base = _cli("fleet", *field, "--seed", str(s))
        if "executed" not in base:
            print(f"seed {s}: nominal run failed: {base.get('error')}")
            continue
        quiet = base["auction_time"]
        ex_at = quiet + 0.3 * base["executed"]["executed_makespan"]
        cases = {
            "kill trading": ["--kill", f"r3@{0.4 * quiet:.3f}"],
            "kill executing": ["--kill", f"r3@{ex_at:.3f}"],
            "restart executing": ["--kill", f"r3@{ex_at:.3f}", "--restart", f"r3@{ex_at + 1:.3f}"],
            "pause executing": ["--pause", f"r3@{ex_at:.3f}+8"],  # 8 s > the 5 s heartbeat timeout
        }
        for name, extra in cases.items():
            if keep:  # every run's trace, to look into a failed one
                extra = [*extra, "--trace", os.path.join(keep, f"{name.replace(' ', '-')}-{s}.jsonl")]
            rows[name].append(_cli("fleet", *field, "--seed", str(s), *extra))
    for name, rs in rows.items():
        ok = [r for r in rs if "executed" in r]
        ex = [r["executed"] for r in ok]
        once = sum(1 for e in ex if e["completions"] and all(n == 1 for n in e["completions"].values())
                   and not e["lost_tasks"] and not e["unfinished"])  # fmt: skip
        wall = statistics.median([r["team_wall_time"] for r in ok]) if ok else float("nan")
        print(f"{name:17} {len(rs):4d}  {sum(e['success'] for e in ex):7d}  {once:13d}"
              f"  {sum(len(e['lost_tasks']) for e in ex):4d}  {sum(len(e['unfinished']) for e in ex):10d}"
              f"  {sum(len(e['done_twice']) for e in ex):10d}  {sum(len(e['deaths']) for e in ex):6d}"
              f"  {sum(len(e['declared_dead']) for e in ex):8d}  {wall:10.1f}")  # fmt: skip
        for r in rs:
            if "executed" not in r or not r["executed"]["success"] or r["executed"]["done_twice"]:
                e = r.get("executed", {})
                print(f"   failed: seed {r.get('seed')} status {r.get('status')} {r.get('error', '')}"
                      f" lost {e.get('lost_tasks')} unfinished {e.get('unfinished')} twice {e.get('done_twice')}"
                      f" disagreements {e.get('trace_disagreements')}")  # fmt: skip


def _cpu_of(argv: list[str]) -> tuple[dict[str, Any], float]:
    """A ``marsmarket`` subprocess's JSON and the CPU time (user + system, s) it and its children used."""
    before = os.times()
    out = _cli(*argv)
    after = os.times()
    return out, (after.children_user - before.children_user) + (after.children_system - before.children_system)


def cpu(rocks: int, rovers: int) -> None:
    print(f"== cpu: {rocks} rocks x {rovers} rovers, --auction-seconds 0.05, zenoh ({rovers + 1} processes)"
          " vs one process")  # fmt: skip
    field = ["--rocks", str(rocks), "--rovers", str(rovers), "--seed", "0"]
    _, bare = _cpu_of(["run", "--rocks", "2", "--rovers", "1"])  # the interpreter, the imports, a trivial market
    sim, sim_cpu = _cpu_of(["run", *field])  # the plan does not depend on --auction-seconds (run refuses 0.05)
    z = _cli("fleet", *field, "--auction-seconds", "0.05", "--timeout", "1800")
    if "routes" not in z:
        print(f"zenoh run failed: {z.get('error')}")
        return
    c = z["cpu"]
    same, sim_cost = z["routes"] == sim.get("routes"), sim.get("cost", float("nan"))
    print(f"same plan as run: {same} (cost {z['cost']:.2f} / {sim_cost:.2f})")
    print(f"in-process: {sim_cpu:.2f} s CPU, of which start-up about {bare:.2f} s; market {sim_cpu - bare:.2f} s")
    print(f"zenoh: wall {z['team_wall_time']:.1f} s (auctions to quiescence {z['auction_time']:.1f} s), "
          f"CPU summed {c['total']:.2f} s, start-up {c['startup']:.2f} s")  # fmt: skip
    budget = 3 * (sim_cpu - bare) + c["startup"]
    print(f"budget 3 x in-process market + start-up = {budget:.2f} s; used {c['total'] / budget:.2f} of it")
    m = z["messages"]
    print(f"messages {m['sent']} ({m['agent_sent']} the agents'), bytes {m['bytes_sent']}, "
          f"CPU per message {c['per_message_us']:.0f} us net of start-up"
          f" ({c['per_message_gross_us']:.0f} gross)")  # fmt: skip
    print("process     cpu-s  startup-s  sent  delivered  wakeups  rss-MB")
    for p in z["processes"]:
        used = p.get("cpu_user", 0.0) + p.get("cpu_system", 0.0)
        msgs = p.get("messages", {})
        rss = p.get("max_rss_kb", 0) / 1024
        print(f"{p['agent']:10} {used:6.2f}  {p.get('startup_cpu', float('nan')):9.2f}  {msgs.get('sent', 0):5d}"
              f"  {msgs.get('delivered', 0):9d}  {p.get('wakeups', 0):7d}  {rss:6.1f}")  # fmt: skip


def attack(rocks: int, rovers: int) -> None:
    print(f"== attack: fleet --attack 2500 ({rocks} rocks x {rovers} rovers): 10,000 hostile messages")
    out = _cli("fleet", "--rocks", str(rocks), "--rovers", str(rovers), "--auction-seconds", "0.05",
               "--attack", "2500", "--timeout", "900")  # fmt: skip
    sim = _cli("run", "--rocks", str(rocks), "--rovers", str(rovers))
    a = out.get("attack", {})
    print(f"sent {a.get('sent')}")
    print(f"refused {a.get('refused')}")
    sent, refused = a.get("sent_total", 0), a.get("refused_total", 0)
    same = out.get("routes") == sim.get("routes")
    print(f"sent {sent}, refused {refused}, accepted at most {max(0, sent - refused)}; "
          f"every process reported: {a.get('all_processes_reported')}; exit {out.get('status')}; "
          f"plan as the sim bus: {same}; flood took {a.get('seconds', 0):.2f} s")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--rocks", type=int, default=50)
    ap.add_argument("--rovers", type=int, default=6)
    ap.add_argument("--fault-runs", type=int, default=20)
    ap.add_argument("--fault-rocks", type=int, default=12)
    ap.add_argument("--fault-rovers", type=int, default=4)
    ap.add_argument("--speed", type=float, default=15.0)
    ap.add_argument("--cpu-rocks", type=int, default=200)
    ap.add_argument("--cpu-rovers", type=int, default=10)
    ap.add_argument("--only", default="plan,faults,attack,cpu")
    ap.add_argument("--keep", metavar="DIR", help="write every fault run's trace here")
    a = ap.parse_args()
    t0 = time.perf_counter()
    only = set(a.only.split(","))
    if "plan" in only:
        plan(range(a.seeds), a.rocks, a.rovers)
    if "faults" in only:
        if a.keep:
            os.makedirs(a.keep, exist_ok=True)
        faults(a.fault_runs, a.fault_rocks, a.fault_rovers, a.speed, a.keep)
    if "attack" in only:
        attack(a.rocks, a.rovers)
    if "cpu" in only:
        cpu(a.cpu_rocks, a.cpu_rovers)
    print(f"(benchmark wall time {time.perf_counter() - t0:.0f} s on a shared 2-core machine)")


if __name__ == "__main__":
    main()
