"""``marsmarket fleet``: a team on loopback, one operating-system process per agent, faults for real.

The driver writes every agent's file from the scenario
(:mod:`marsmarket.fleet.agentfiles`, as ``marsmarket keys`` does), starts
the OpTrader's process (the team's router, on a free port of 127.0.0.1)
and one process per rover, each from its own file with its own key of a
throwaway team (or of ``--team``), reads the OpTrader's progress events
(the epoch: mission time 0), applies the faults at their mission times
(``kill``: SIGKILL; ``pause``: SIGSTOP, then SIGCONT; ``restart``: a new
process for the rover, with its journal), and returns the OpTrader's
result with what the driver measured of every process (CPU time, peak
memory, exit status, from ``wait4``).

Every process it started is stopped by its id when the run ends, also on
an error, SIGINT or SIGTERM (SIGCONT first if it is paused, then SIGTERM,
SIGKILL after a grace period, and reaped); each child also asks the kernel
to kill it should the driver itself die (``PR_SET_PDEATHSIG``).  A child
that dies by itself (not by a ``kill`` fault) ends the run at once
(:class:`~marsmarket.fleet.child.FleetError`, naming it and its last line
on standard error); the OpTrader's ``--returning`` file tells it a rover
is due back, so a team with no rover present waits for it.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from marsmarket.bus.keys import TEAM_FILE, key_filename, load_team
from marsmarket.errors import InputError
from marsmarket.fleet.agentfiles import write_agent_files, write_team_files
from marsmarket.fleet.child import Child, FleetError, exit_text
from marsmarket.fleet.report import cpu_summary
from marsmarket.formats.trace import parse_trace
from marsmarket.market.turns import OPTRADER
from marsmarket.problem import Problem

if TYPE_CHECKING:
    from marsmarket.fleet.probe import Attacker

__all__ = ["Fault", "FleetSpec", "free_port", "parse_fault", "run_fleet"]

log = logging.getLogger("marsmarket")


@dataclass(frozen=True)
class Fault:
    """A fault applied by the driver at mission time ``at`` (s after the market opens)."""

    kind: str  # kill, pause, restart
    rover: str
    at: float
    duration: float = 0.0


def parse_fault(kind: str, text: str) -> Fault:
    """``ROVER@T`` (kill, restart) or ``ROVER@T+D`` (pause).

    Examples
    --------
    >>> parse_fault("pause", "r3@2.5+4")
    Fault(kind='pause', rover='r3', at=2.5, duration=4.0)
    >>> parse_fault("kill", "r3")
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: --kill: must be ROVER@T (e.g. r3@10), got 'r3'
    """
    from marsmarket.validate import parse_number

    rover, sep, rest = str(text).rpartition("@")
    form = "ROVER@T+D (e.g. r3@10+5)" if kind == "pause" else "ROVER@T (e.g. r3@10)"
    t, plus, d = rest.partition("+")
    if not sep or not rover.strip() or (kind == "pause") != bool(plus):
        raise InputError(f"must be {form}, got {text!r}", field=f"--{kind}")
    at = parse_number(t, f"--{kind}", low=0.0, high=1e7)
    duration = parse_number(d, f"--{kind}", low=0.0, low_open=True, high=1e7) if plus else 0.0
    return Fault(kind, rover.strip(), at, duration)


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port on ``host`` that nothing listens on now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


@dataclass
class FleetSpec:
    """What to start: the scenario (every agent file is written from it), the OpTrader's options, the faults."""

    problem: Problem
    op_args: list[str] = field(default_factory=list)
    faults: list[Fault] = field(default_factory=list)
    team_dir: str | None = None
    tls: str | None = None
    host: str = "127.0.0.1"
    timeout: float = 3600.0
    verbose: int = 0
    attacker: Attacker | None = None  # a security check (Flood: ``--attack N``)
    execute: bool = False
    port: int | None = None  # the OpTrader's port on ``host`` (default: a free one)


def _reader(stream: Any, sink: list[bytes]) -> None:
    for chunk in iter(lambda: stream.read(65536), b""):
        sink.append(chunk)


class _Fleet:
    def __init__(self, spec: FleetSpec, tmp: str) -> None:
        self.spec = spec
        self.tmp = tmp
        self.children: list[Child] = []
        self.rovers: dict[str, Child] = {}
        self.applied: list[dict[str, Any]] = []
        names = [r.id for r in spec.problem.rovers]
        for f in spec.faults:
            if f.rover not in names:
                raise InputError(f"unknown rover id {f.rover!r}", field=f"--{f.kind}")
        if spec.team_dir is None:  # a throwaway team: keys, team file and agent files, as marsmarket keys writes
            self.team_dir = os.path.join(tmp, "team")
            self.configs = write_team_files(self.team_dir, spec.problem)
        else:  # the team's keys; its agent files written here from this scenario (TEAM_DIR is left as it is)
            self.team_dir = spec.team_dir
            team = load_team(os.path.join(spec.team_dir, TEAM_FILE))
            self.configs = write_agent_files(os.path.join(tmp, "agents"), spec.problem, team)
        self.port = spec.port or free_port(spec.host)
        self.trace = os.path.join(tmp, "trace.jsonl")
        self.returning = os.path.join(tmp, "returning")
        self.awaited: set[str] = set()  # restarted (or continued) rovers the OpTrader has not yet seen join again
        self.present: set[str] = set()  # the agents the OpTrader sees present (its here / gone events)
        # -P: the agents are this installation's, never a ``marsmarket`` folder in the working directory
        self.python = [sys.executable, "-P", "-m", "marsmarket"]
        self.common = ["--tls", spec.tls] if spec.tls else []
        self.quiet = [] if spec.verbose else ["-q"]
        self.hold = os.path.join(tmp, "hold") if spec.attacker is not None else None
        self.attack: dict[str, Any] = {}
        self._attacker: threading.Thread | None = None
        self.epoch: float | None = None  # mission time 0 (wall clock) and the time scale, from the OpTrader
        self.scale: float | None = None
        self.ending = False  # the OpTrader has decided the run's end: the rovers leave, by themselves

    def start_rover(self, rover: str) -> Child:
        argv = [*self.python, "rover", "--config", self.configs[rover], *self.common,
                "--connect", f"tcp/{self.spec.host}:{self.port}",
                "--key", os.path.join(self.team_dir, key_filename(rover)),
                "--journal", os.path.join(self.tmp, f"{key_filename(rover)}.journal"),
                "--events", self.events_file(rover), *self.quiet]  # fmt: skip
        child = Child(rover, argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
        self.children.append(child)
        self.rovers[rover] = child
        return child

    def events_file(self, rover: str) -> str:
        """Where the rover's processes append their trace events (every life of it, killed or not)."""
        return os.path.join(self.tmp, f"{key_filename(rover)}.events")

    def run(self) -> dict[str, Any]:
        spec = self.spec
        started = time.perf_counter()
        pending = sorted(self._steps(), key=lambda s: s[0])
        self._returning(pending)
        op, r_fd = self._start_optrader()
        out: list[bytes] = []
        reader = threading.Thread(target=_reader, args=(op.popen.stdout, out), daemon=True)
        reader.start()
        if spec.attacker is not None:  # on the router before any rover: it may see (and replay) everything
            self._attacker = threading.Thread(target=self._attack, args=(spec.attacker,), daemon=True)
            spec.attacker.connect(f"tcp/{spec.host}:{self.port}", self._names())
            self._attacker.start()
        for r in spec.problem.rovers:
            self.start_rover(r.id)
        try:
            self._watch(op, r_fd, pending)
        finally:
            os.close(r_fd)
        reader.join(timeout=10.0)
        if self._attacker is not None:
            self._attacker.join(timeout=10.0)
        result = self._result(op, out)
        for c in self.children:
            if not c.wait(5.0):
                c.stop()
        self._streamed(result)
        self._deaths(result)
        result["team_wall_time"] = time.perf_counter() - started
        result["faults_applied"] = self.applied
        if spec.attacker is not None:
            result["attack"] = self._attack_report(result)
        self._merge_processes(result)
        return result

    def _start_optrader(self) -> tuple[Child, int]:
        """The OpTrader's process, and the read end of the pipe its progress events come on."""
        spec = self.spec
        r_fd, w_fd = os.pipe()
        try:
            argv = [*self.python, "optrader", "--config", self.configs[OPTRADER], *self.common,
                    "--listen", f"tcp/{spec.host}:{self.port}",
                    "--key", os.path.join(self.team_dir, key_filename(OPTRADER)), "--events-fd", str(w_fd),
                    "--trace", self.trace, "--returning", self.returning, *spec.op_args, "--json",
                    *self.quiet]  # fmt: skip
            if self.hold is not None:
                with open(self.hold, "w"):
                    pass
                argv += ["--hold", self.hold]
            op = Child(OPTRADER, argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, pass_fds=(w_fd,))
            self.children.append(op)
        finally:
            os.close(w_fd)
        return op, r_fd

    def _now(self) -> float | None:
        """Mission time (s), once the OpTrader has fixed the epoch."""
        return None if self.epoch is None or self.scale is None else (time.time() - self.epoch) * self.scale

    def _watch(self, op: Child, events: int, pending: list[tuple[float, str, Fault]]) -> None:
        """Follow the OpTrader's events and apply the faults at their mission times until it exits.

        Asleep between things to do: it waits on the events pipe and the processes' pidfds (one becomes
        readable when its process exits) until the next fault is due."""
        deadline = time.monotonic() + self.spec.timeout
        buffered, open_pipe = b"", True
        while not op.poll():
            mono = time.monotonic()
            if mono > deadline:
                raise FleetError(f"the run did not finish within {self.spec.timeout:g} s (--timeout)")
            now = self._now()
            wait = deadline - mono
            if pending and now is not None and self.scale is not None:
                wait = min(wait, max(0.0, (pending[0][0] - now) / self.scale))
            fds = [c.pidfd for c in self.children if c.pidfd is not None] + ([events] if open_pipe else [])
            ready, _, _ = select.select(fds, [], [], wait)
            if events in ready:
                data = os.read(events, 65536)
                open_pipe = bool(data)  # the OpTrader closed it: it is exiting
                *lines, buffered = (buffered + data).split(b"\n")
                for line in lines:
                    if line.strip():
                        self._event(json.loads(line), pending)
            for c in self.children:
                if c.pidfd is not None and c.pidfd in ready:
                    c.poll()
            now = self._now()
            if not self.ending:
                self._check_rovers(op, now)
            while now is not None and pending and pending[0][0] <= now:
                _, what, fault = pending.pop(0)
                self._apply(what, fault, now)
                self._returning(pending)

    def _event(self, ev: dict[str, Any], pending: list[tuple[float, str, Fault]]) -> None:
        """One progress event of the OpTrader: the epoch, the run's end, an agent here or gone."""
        kind = ev.get("event")
        if kind == "start":
            self.epoch, self.scale = float(ev["epoch"]), float(ev["scale"])
        self.ending = self.ending or kind == "end"
        if kind in ("here", "gone"):
            (self.present.add if kind == "here" else self.present.discard)(ev["agent"])
        if kind == "here" and ev["agent"] in self.awaited:
            self.awaited.discard(ev["agent"])  # a restarted (or continued) rover has joined again
            self._returning(pending)

    def _result(self, op: Child, out: list[bytes]) -> dict[str, Any]:
        """The OpTrader's result (its last line on standard output) with its trace file's events."""
        text = b"".join(out).decode("utf-8", "replace").strip().splitlines()
        if op.status is None or os.waitstatus_to_exitcode(op.status) not in (0, 1) or not text:
            raise self._died(op, self._now())
        result: dict[str, Any] = json.loads(text[-1])
        if "error" in result:  # its own error object (--json): it failed, and said why on standard error too
            raise self._died(op, self._now())
        with open(self.trace, encoding="utf-8") as fh:  # the OpTrader's trace file: header, events, end record
            result["trace"] = [dict(e) for e in parse_trace(fh.read().splitlines(), self.trace).events]
        return result

    def _died(self, child: Child, now: float | None) -> FleetError:
        """The error of a process that died by itself: who, how, when, and its last line on standard error."""
        who = "the OpTrader" if child.agent == OPTRADER else f"rover {child.agent}"
        how = exit_text(child.status) if child.status is not None and child.status >= 0 else "failed"
        when = "at start-up" if now is None or now <= 0.0 else f"at mission time {now:.1f} s"
        words = child.last_words()
        code = os.waitstatus_to_exitcode(child.status) if child.status is not None and child.status >= 0 else 1
        return FleetError(f"{who} {how} {when}" + (f": {words}" if words else ""), status=2 if code == 2 else 1)

    def _check_rovers(self, op: Child, now: float | None) -> None:
        """A rover's process that died by itself (not by a ``--kill``) ends the run: the others are stopped
        (unless the OpTrader, ending, let it go: it then exits within a moment, with the run's result)."""
        for child in self.rovers.values():
            if child.failed() and not op.wait(1.0):
                raise self._died(child, now)

    def _returning(self, pending: list[tuple[float, str, Fault]]) -> None:
        """The OpTrader's ``--returning`` file exists while a rover is due back (a restart or a pause's end to
        come, a restarted or continued process not yet joined again)."""
        if self.awaited or any(what in ("restart", "continue") for _, what, _ in pending):
            if not os.path.exists(self.returning):
                with open(self.returning, "w"):
                    pass
        else:
            with contextlib.suppress(FileNotFoundError):
                os.remove(self.returning)

    def _names(self) -> list[str]:
        """Every bus name of the team (what a hostile client attacks)."""
        from marsmarket.fleet.control import control_name
        from marsmarket.stack.interfaces import exec_address

        rovers = [r.id for r in self.spec.problem.rovers]
        names = [OPTRADER, control_name(OPTRADER), *rovers, *map(control_name, rovers)]
        if self.spec.execute:
            names += [exec_address(r) for r in rovers]
        return names

    def _attack(self, attacker: Attacker) -> None:
        """The security check's thread: the attack, then the run may end."""
        try:
            self.attack = attacker.attack()
        except Exception as exc:
            log.exception("the security check failed")
            self.attack = {"error": f"{type(exc).__name__}: {exc}"}
        finally:
            if self.hold is not None:
                with contextlib.suppress(FileNotFoundError):
                    os.remove(self.hold)

    def _attack_report(self, result: dict[str, Any]) -> dict[str, Any]:
        """What the hostile client sent and what the agents refused, by reason."""
        from marsmarket.bus.session import DROP_REASONS

        reasons = (*DROP_REASONS, "misaddressed", "undecodable")
        refused = dict.fromkeys(reasons, 0)
        for p in result.get("processes", []):
            for r in reasons:
                refused[r] += int(p.get("messages", {}).get(r, 0))
        out = dict(self.attack)
        sent = sum(out.get("sent", {}).values())
        out.update(refused=refused, sent_total=sent, refused_total=sum(refused.values()),
                   all_processes_reported=not result.get("not_reported"))  # fmt: skip
        return out

    def _streamed(self, result: dict[str, Any]) -> None:
        """The trace gains what the rovers' processes recorded and could not report (a killed process)."""
        from marsmarket.fleet.node import read_stream

        trace = result.setdefault("trace", [])
        have = {json.dumps(e, sort_keys=True) for e in trace}
        for r in self.spec.problem.rovers:
            for e in read_stream(self.events_file(r.id)):
                key = json.dumps(e, sort_keys=True)
                if key not in have:
                    have.add(key)
                    trace.append(e)
        executed = result.get("executed")
        if executed is not None:  # a task a killed rover completed counts too (its result never reached anyone)
            executed["completions"] = dict(Counter(e["task"] for e in trace if e.get("event") == "complete"))

    def _deaths(self, result: dict[str, Any]) -> None:
        """A killed rover's death goes into the trace (a ``crash`` instead when a new process rejoined for it)."""
        rejoined = {p["agent"] for p in result.get("processes", []) if p.get("restored")}
        trace = result.setdefault("trace", [])
        for f in self.applied:
            if f["fault"] == "kill":
                kind = "crash" if f["rover"] in rejoined else "death"
                rover = f["rover"]
                trace.append({"t": round(f["t"], 6), "seq": -1, "event": kind, "rover": rover, "reason": "SIGKILL"})
        trace.sort(key=lambda e: (e["t"], e.get("event", "")))

    def _steps(self) -> list[tuple[float, str, Fault]]:
        steps = []
        for f in self.spec.faults:
            steps.append((f.at, f.kind, f))
            if f.kind == "pause":
                steps.append((f.at + f.duration, "continue", f))
        return steps

    def _apply(self, what: str, fault: Fault, now: float) -> None:
        child = self.rovers.get(fault.rover)
        if what == "restart":
            if child is not None and "SIGKILL" in child.signalled:
                child.wait(10.0)  # killed a moment ago: the kernel may not have torn it down yet
            if child is not None and not child.poll():
                log.warning("--restart %s@%g: its process still runs; not restarted", fault.rover, fault.at)
                return
            self.start_rover(fault.rover)
            self.awaited.add(fault.rover)
        elif child is None or child.poll():
            return
        elif what == "kill":
            child.signal(signal.SIGKILL)
        elif what == "pause":
            child.signal(signal.SIGSTOP)
            child.paused = True
        elif what == "continue":
            child.signal(signal.SIGCONT)
            child.paused = False
            if fault.rover not in self.present:  # its session lapsed while it was stopped: it reconnects
                self.awaited.add(fault.rover)
        self.applied.append({"fault": what, "rover": fault.rover, "t": now})

    def _merge_processes(self, result: dict[str, Any]) -> None:
        reported = {p["pid"]: p for p in result.get("processes", [])}
        merged = []
        for c in self.children:
            entry = dict(reported.get(c.pid, {"agent": c.agent, "role": "optrader" if c.agent == OPTRADER else "rover",
                                               "reported": False}))  # fmt: skip
            entry.update(c.describe())
            merged.append(entry)
        result["processes"] = merged
        result["cpu"] = cpu_summary(merged, int(result.get("messages", {}).get("sent", 0)))

    def stop_all(self) -> None:
        for c in self.children:
            if c.paused:
                c.signal(signal.SIGCONT)
                c.paused = False
            if not c.poll():
                c.mute()
                c.signal(signal.SIGTERM)
        for c in self.children:
            c.stop()


def run_fleet(spec: FleetSpec) -> dict[str, Any]:
    """Run the team of ``spec`` as processes on loopback; every process is stopped when it returns or raises."""
    tmp = tempfile.mkdtemp(prefix="marsmarket-fleet-")
    fleet: _Fleet | None = None
    try:
        fleet = _Fleet(spec, tmp)
        return fleet.run()
    finally:
        if fleet is not None:
            fleet.stop_all()
            if spec.attacker is not None:
                spec.attacker.close()
            if fleet.hold is not None:  # never leave the OpTrader waiting (it is stopped anyway)
                with contextlib.suppress(FileNotFoundError):
                    os.remove(fleet.hold)
        shutil.rmtree(tmp, ignore_errors=True)
