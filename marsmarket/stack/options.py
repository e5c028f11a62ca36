"""Options of a mission run, and the parsers of the command's fault flags.

Times of faults are seconds after execution starts (quiescence), so
``--kill r2@100`` kills rover r2 100 s into the mission's execution,
whatever the auction time was.  Trace times are mission times (from the
first auction).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from marsmarket.errors import InputError
from marsmarket.problem import Problem, Task
from marsmarket.stack.executive import ExecutiveParams
from marsmarket.stack.tasks import RetryPolicy
from marsmarket.validate import integer, number, parse_number

__all__ = ["MissionOptions", "parse_blackout", "parse_kill", "parse_radio", "parse_stuck"]


def _time(text: str, field_name: str) -> float:
    return parse_number(text, field_name, low=0.0, high=1e7)


def parse_kill(text: str) -> tuple[str, float]:
    """Parse ``ROVER@T`` (kill rover ROVER T s after execution starts).

    Examples
    --------
    >>> parse_kill("r2@120")
    ('r2', 120.0)
    >>> parse_kill("r2")
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: kill: must be ROVER@T (e.g. r2@120), got 'r2'
    """
    rover, sep, t = str(text).rpartition("@")
    if not sep or not rover.strip():
        raise InputError(f"must be ROVER@T (e.g. r2@120), got {text!r}", field="kill")
    return rover.strip(), _time(t, "kill")


def parse_blackout(text: str) -> tuple[float, float]:
    """Parse ``T0:T1`` (no communication from T0 to T1 s after execution starts).

    Examples
    --------
    >>> parse_blackout("50:120")
    (50.0, 120.0)
    >>> parse_blackout("9:3")
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: blackout: must have T0 < T1, got '9:3'
    """
    a, sep, b = str(text).partition(":")
    if not sep:
        raise InputError(f"must be T0:T1 (e.g. 50:120), got {text!r}", field="blackout")
    t0, t1 = _time(a, "blackout"), _time(b, "blackout")
    if not t0 < t1:
        raise InputError(f"must have T0 < T1, got {text!r}", field="blackout")
    return t0, t1


def parse_radio(text: str) -> tuple[str, float, float]:
    """Parse ``ROVER@T0:T1`` (the rover's radio is off from T0 to T1 s after execution starts).

    The rover goes on working; it hears nothing and nobody hears it, so the
    OpTrader may declare it dead by mistake (and hear it again afterwards).

    Examples
    --------
    >>> parse_radio("r2@30:120")
    ('r2', 30.0, 120.0)
    >>> parse_radio("r2@30")
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: radio: must be ROVER@T0:T1 (e.g. r2@30:120), got 'r2@30'
    """
    rover, sep, window = str(text).rpartition("@")
    a, colon, b = window.partition(":")
    if not sep or not colon or ":" in b or "@" in rover or "," in rover or not rover.strip():
        raise InputError(f"must be ROVER@T0:T1 (e.g. r2@30:120), got {text!r}", field="radio")
    t0, t1 = _time(a, "radio"), _time(b, "radio")
    if not t0 < t1:
        raise InputError(f"must have T0 < T1, got {text!r}", field="radio")
    return rover.strip(), t0, t1


def parse_stuck(text: str) -> tuple[str, float, float]:
    """Parse ``ROVER@T+D`` (rover bogged on an obstacle from T for D s).

    Examples
    --------
    >>> parse_stuck("r3@40+30")
    ('r3', 40.0, 30.0)
    """
    rover, sep, rest = str(text).rpartition("@")
    t, plus, d = rest.partition("+")
    if not sep or not plus or not rover.strip():
        raise InputError(f"must be ROVER@T+D (e.g. r3@40+30), got {text!r}", field="stuck")
    return rover.strip(), _time(t, "stuck"), _time(d, "stuck")


@dataclass(frozen=True)
class MissionOptions:
    """What to execute and which faults to inject (all seeded by the mission's seed).

    Parameters
    ----------
    kill
        ``(rover, T)``: the rover dies T s after execution starts.
    blackout
        ``(T0, T1)`` windows without any communication.
    radio
        ``(rover, T0, T1)``: that rover's radio is off from T0 to T1 (it works on, unheard).
    stuck
        ``(rover, T, D)``: the rover is bogged on an obstacle from T for D s.
    obstacles
        Number of craters placed on the field (seeded).
    hidden
        Rocks that exist but are not tasks (a survey discovers them).
    survey
        Ids of survey waypoints (navigate-only tasks).
    sensor_range
        Rock sensor range, m (survey).
    region
        The polygon of a characterise-region request (for the trace; the
        tasks are already decomposed).
    control_rate
        Behaviour loop rate, Hz.
    pose_rate
        Rate of the trace's ``pose`` lines, Hz of simulated time; the
        control rate must be a whole multiple of it.
    heartbeat_period, heartbeat_timeout
        Rovers report every period; silence longer than the timeout (while
        other rovers are heard) is a death.  10 s: under 20% message loss a
        live rover loses ten reports in a row about once in 10^7 windows (a
        rover declared dead by mistake drops its tasks and rejoins).
    max_time
        Safety cap on execution time, s.
    confirm
        Rovers count a completion only once the OpTrader has recorded it
        (:class:`~marsmarket.stack.confirm.ConfirmingRover`; the OpTrader
        acknowledges every report): a rover declared dead before its report
        arrived never counts a task sold again (a networked team always
        confirms).

    Examples
    --------
    >>> MissionOptions(kill=(("r2", 100.0),)).control_rate
    10.0
    >>> MissionOptions(control_rate=0)
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: control_rate: must be a number in (0, 1000], got 0
    """

    kill: tuple[tuple[str, float], ...] = ()
    blackout: tuple[tuple[float, float], ...] = ()
    radio: tuple[tuple[str, float, float], ...] = ()
    stuck: tuple[tuple[str, float, float], ...] = ()
    obstacles: int = 0
    hidden: tuple[Task, ...] = ()
    survey: frozenset[str] = frozenset()
    sensor_range: float = 5.0
    region: tuple[tuple[float, float], ...] = ()
    control_rate: float = 10.0
    pose_rate: float = 2.0
    heartbeat_period: float = 1.0
    heartbeat_timeout: float = 10.0
    executive: ExecutiveParams = field(default_factory=ExecutiveParams)
    retry: RetryPolicy = field(default_factory=RetryPolicy)
    max_time: float = 50_000.0
    confirm: bool = False

    def __post_init__(self) -> None:
        number(self.control_rate, "control_rate", low=0.0, low_open=True, high=1000.0)
        number(self.pose_rate, "pose_rate", low=0.0, low_open=True, high=self.control_rate)
        ratio = self.control_rate / self.pose_rate
        if abs(ratio - round(ratio)) > 1e-9:
            rate = f"the control rate ({self.control_rate:g} Hz)"
            raise InputError(f"must divide {rate} a whole number of times, got {self.pose_rate:g}", field="pose_rate")
        integer(self.obstacles, "obstacles", low=0, high=1000)
        if not self.heartbeat_timeout > 2 * self.heartbeat_period > 0:
            raise InputError("must be more than two heartbeat periods", field="heartbeat_timeout")
        number(self.sensor_range, "sensor_range", low=0.0, low_open=True)
        for t0, t1 in self.blackout:
            if not 0 <= t0 < t1:
                raise InputError(f"must have 0 <= T0 < T1, got {t0}:{t1}", field="blackout")
        for _, t0, t1 in self.radio:
            if not 0 <= t0 < t1:
                raise InputError(f"must have 0 <= T0 < T1, got {t0}:{t1}", field="radio")

    def check(self, problem: Problem) -> None:
        """Check the rover names against ``problem``.

        Examples
        --------
        >>> from marsmarket.problem import Rover
        >>> MissionOptions(kill=(("r9", 1.0),)).check(Problem((Rover("r1", 0, 0),), ()))
        Traceback (most recent call last):
            ...
        marsmarket.errors.InputError: kill: unknown rover 'r9' (rovers: r1)
        """
        names = problem.rover_index
        named = (
            ("kill", [k[0] for k in self.kill]),
            ("stuck", [s[0] for s in self.stuck]),
            ("radio", [r[0] for r in self.radio]),
        )
        for what, items in named:
            for r in items:
                if r not in names:
                    raise InputError(f"unknown rover {r!r} (rovers: {', '.join(names)})", field=what)
