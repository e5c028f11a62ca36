"""Helpers every subcommand shares: the parser, option types, options, limits, output.

Command modules import what they need from here; nothing is passed in.
Every message on stderr has the form ``marsmarket: KIND: text`` (:func:`say`).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any, NoReturn

from marsmarket.errors import InputError
from marsmarket.output import commit_outputs
from marsmarket.validate import parse_integer, parse_number

if TYPE_CHECKING:  # the top parser imports this module: it stays free of numpy and the market
    from marsmarket.problem import Problem

__all__ = [
    "LIMITS",
    "MARKET_COMMANDS",
    "WHISTLING_OPTIONS",
    "Parser",
    "StdoutError",
    "UsageError",
    "add_common_options",
    "add_field_options",
    "add_market_options",
    "check_files",
    "check_size",
    "emit",
    "escape",
    "given",
    "int_type",
    "load_problem",
    "market_config",
    "nonneg_int",
    "number",
    "number_type",
    "pos_int",
    "pos_seconds",
    "progress",
    "progress_bar",
    "say",
    "wants_note",
    "wants_progress",
    "whistling_json",
    "whistling_params",
]


#: Largest problem each command accepts (tasks, rovers) on a 24 GiB machine;
#: checked before anything large is allocated (README, "Size limits").
LIMITS: dict[str, tuple[int, int]] = {
    "run": (2000, 100),  # the market peaks at 121 MB at 1000 x 50 and 238 MB at 2000 x 100 (598 s CPU)
    "execute": (1000, 100),  # the mission is not measured beyond 1000 x 50
    "keys": (2000, 100),  # a team file for what `run` can plan
    "rover": (2000, 100),
    "optrader": (2000, 100),
    "table1": (2000, 100),
    "compare": (500, 50),  # it runs OR-Tools routing too
    "routing": (500, 50),  # solve --method routing / pyvrp: 2000 x 200 was killed at 23 GB
    "solve": (2000, 200),  # 2000 x 200 exact peaks at 1.0 GB in 10 s; a MIP run adds at most MIP_MEMORY_MB
    "certify": (2000, 200),
    "verify": (20000, 1000),  # the Problem's own limit: 3.4 GB of distances
    "scenario": (20000, 1000),
}


class UsageError(InputError):
    """Bad command-line arguments: the error line is followed by a usage line."""


class StdoutError(Exception):
    """Standard output cannot be written (closed, full, a broken pipe)."""


class _Formatter(argparse.HelpFormatter):
    """Help that shows every option's default (unless it is None or a flag's False)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        hidden = default is None or default is False or default == argparse.SUPPRESS  # 0 is shown: 0 == False
        if "%(default)" in text or hidden or not action.option_strings:
            return text
        if isinstance(default, int | float | str) and not isinstance(default, bool):
            return f"{text} (default: %(default)s)"
        return text


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2), defaults in the help, no abbreviated options."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        text = " ".join(message.split())
        field = "arguments"
        if text.startswith("argument ") and ": " in text:
            field, text = text[len("argument ") :].split(": ", 1)
            field = field.split("/")[-1]
        raise UsageError(text, field=field)

    def short_usage(self) -> str:
        """``usage: PROG [options] POSITIONALS`` on one line, with where to find the rest."""
        parts = [self.prog]
        for action in self._actions:
            if action.option_strings and action.required:
                parts.append(f"{action.option_strings[0]} {action.metavar or action.dest.upper()}")
        parts.append("[options]")
        for action in self._actions:
            if not action.option_strings:
                name = action.metavar or ("COMMAND" if action.dest == "command" else action.dest.upper())
                parts.append(f"[{name}]" if action.nargs == "?" else str(name))
        return f"usage: {' '.join(parts)} (see '{self.prog} --help')"


def add_common_options(p: argparse.ArgumentParser, top: bool = False) -> None:
    """``-v``, ``-q`` and ``--debug`` (on the top parser and, without defaults, on every command)."""
    hide: dict[str, Any] = {} if top else {"default": argparse.SUPPRESS}
    p.add_argument(
        "-v", "--verbose", action="count", help="log what happens (-v: progress and solver logs, -vv: debug)", **hide
    )
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but --json output and errors", **hide)
    p.add_argument("--debug", action="store_true", help="show the traceback of an internal error", **hide)


def say(kind: str, message: str) -> None:
    """Write ``marsmarket: KIND: message`` on one stderr line (never raises)."""
    line = f"marsmarket: {kind}: {' '.join(escape(message).split())}\n"
    with contextlib.suppress(Exception):
        sys.stderr.write(line)
        sys.stderr.flush()


def escape(text: str) -> str:
    r"""``text`` with every unprintable character escaped, line breaks kept.

    Examples
    --------
    >>> escape("mars\x1b[2J\nnext")
    'mars\\x1b[2J\nnext'
    """
    return "\n".join("".join(c if c.isprintable() else repr(c)[1:-1] for c in line) for line in text.split("\n"))


def int_type(low: int | None = None, high: int | None = None) -> Callable[[str], int]:
    """An argparse type: an integer in ``[low, high]`` (through :func:`marsmarket.validate.parse_integer`)."""

    def convert(text: str) -> int:
        try:
            return parse_integer(text, "", low=low, high=high)
        except InputError as exc:
            raise argparse.ArgumentTypeError(exc.problem) from None

    convert.__name__ = "integer"
    return convert


def number_type(**bounds: Any) -> Callable[[str], float]:
    """An argparse type: a number within ``bounds`` (through :func:`marsmarket.validate.parse_number`)."""

    def convert(text: str) -> float:
        try:
            return parse_number(text, "", **bounds)
        except InputError as exc:
            raise argparse.ArgumentTypeError(exc.problem) from None

    convert.__name__ = "number"
    return convert


#: Common option types.
nonneg_int = int_type(low=0)
pos_int = int_type(low=1)
number = number_type()
pos_seconds = number_type(low=0.0, low_open=True, high=1e7)


def check_files(args: argparse.Namespace, outputs: Sequence[tuple[str, str | None]]) -> None:
    """Refuse, before any work, outputs that cannot be written, are an input or share a path."""
    from marsmarket.output import check_outputs

    inputs = [
        (option, getattr(args, attr, None))
        for attr, option in (("scenario", "scenario"), ("plan", "plan"), ("region", "--region"), ("file", "FILE"))
        if getattr(args, attr, None) not in (None, "mars")
    ]
    check_outputs(outputs, inputs)


def _write_stdout(text: str) -> None:
    try:
        if sys.stdout is None:
            raise StdoutError("standard output is closed")
        sys.stdout.write(text)
    except (OSError, ValueError) as exc:
        raise StdoutError(getattr(exc, "strerror", None) or str(exc)) from None


def emit(args: argparse.Namespace, obj: dict[str, Any], text: str) -> None:
    """Put the command's staged outputs in place, then print ``obj`` as one JSON line with ``--json``, else ``text``.

    ``text`` is escaped; nothing is printed with ``-q``.  The outputs go first
    (:func:`marsmarket.output.commit_outputs`), so a command never reports a
    file it then fails to write.
    """
    commit_outputs()
    if getattr(args, "json", False):
        _write_stdout(json.dumps(obj, allow_nan=False, default=_json_default) + "\n")
    elif not getattr(args, "quiet", False):
        _write_stdout(escape(text.rstrip("\n")) + "\n")


def _json_default(x: object) -> object:
    if hasattr(x, "item"):
        return x.item()  # numpy scalars
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def check_size(command: str, tasks: int, rovers: int, where: str = "scenario") -> None:
    """Refuse a problem larger than :data:`LIMITS` allows for ``command`` (before the work)."""
    max_tasks, max_rovers = LIMITS[command]
    for count, limit, what in ((tasks, max_tasks, "tasks"), (rovers, max_rovers, "rovers")):
        if count > limit:
            raise InputError(f"{count} {what} is more than `{command}` supports ({limit} {what})", field=where)


#: Commands that plan with the market or run the rover stack: they refuse another metric, and all but
#: ``run`` a constrained scenario (windows, shifts, ends, capacities, another objective); ``run`` refuses
#: the options its market cannot honour under constraints (:mod:`marsmarket.market.constrained`).
MARKET_COMMANDS = frozenset({"run", "execute", "keys", "rover", "optrader", "table1", "compare"})


def load_problem(args: argparse.Namespace, command: str, constraints: bool = False) -> Problem:
    """The scenario named on the command line (TOML/JSON, a VRPLIB ``.vrp``, a Solomon ``.txt``), or the built-in
    Mars field, with the distance convention of ``--metric`` when given.

    Within ``command``'s size limits (:data:`LIMITS`), checked before the problem is built.  A command of
    :data:`MARKET_COMMANDS` refuses a scenario the market cannot plan yet
    (:func:`marsmarket.constraints.market_refusal`): one line naming the file and the field; with
    ``constraints`` (``run`` in-process) only another metric is refused here.
    """
    from dataclasses import replace

    from marsmarket.constraints import market_refusal
    from marsmarket.io import check_in_field, load_scenario
    from marsmarket.scenarios import mars

    source = getattr(args, "scenario", None)
    metric = getattr(args, "metric", None)
    max_tasks, max_rovers = LIMITS[command]
    if source in (None, "mars"):
        check_size(command, args.rocks, args.rovers, where="--rocks" if args.rocks > max_tasks else "--rovers")
        problem = check_in_field(mars(args.seed, rocks=args.rocks, rovers=args.rovers))
        problem = problem if metric is None else replace(problem, metric=metric)
    else:
        problem = load_scenario(source, max_tasks=max_tasks, max_rovers=max_rovers, metric=metric)
    refusal = market_refusal(problem, source or "mars", not constraints) if command in MARKET_COMMANDS else None
    if refusal is not None:
        raise refusal
    return problem


def given(args: argparse.Namespace, option: str) -> bool:
    """Whether ``option`` was on the command line (not just its default); ``main`` keeps the words in ``args.argv``.

    Examples
    --------
    >>> given(argparse.Namespace(argv=["run", "--rovers=3"]), "--rovers")
    True
    >>> given(argparse.Namespace(argv=["run"]), "--rovers")
    False
    """
    return any(a == option or a.startswith(option + "=") for a in getattr(args, "argv", ()))


def add_field_options(p: argparse.ArgumentParser, metric: bool = True) -> None:
    """``--seed``, ``--rocks``, ``--rovers`` (and ``--metric`` unless ``metric`` is false)."""
    p.add_argument(
        "--seed", type=int_type(low=0, high=2**63 - 1), default=0, help="seed of the Mars field and the market"
    )
    p.add_argument("--rocks", type=nonneg_int, default=50, help="rocks of the built-in Mars field")
    p.add_argument("--rovers", type=pos_int, default=6, help="rovers of the built-in Mars field")
    if not metric:
        return
    p.add_argument(
        "--metric",
        choices=["euclidean", "dimacs", "round"],
        default=None,
        help="distances: euclidean (unrounded), dimacs (truncated to 0.1, the published Solomon optima's) or round "
        "(TSPLIB's nearest integer); default: what the scenario file says, else euclidean",
    )


def add_market_options(p: argparse.ArgumentParser, mode: bool = True) -> None:
    """The market's options (``--mode`` and ``--mapa`` only when ``mode``)."""
    from marsmarket.market.modes import CONTRACTS, Mode

    if mode:
        p.add_argument("--mode", default="otnorm", choices=[m.value for m in Mode], help="auction mode (README, Modes)")
        p.add_argument("--mapa", type=int_type(low=1, high=10_000), default=1, help="most awards per OpTrader auction")
    p.add_argument("--epsilon", type=number_type(low=0.0, high=1e9), default=0.01, help="bid markup epsilon, s")
    p.add_argument(
        "--auction-seconds",
        type=number_type(low=0.0, low_open=True, high=1e9),
        default=8.0,
        help="simulated time per auction, s",
    )
    p.add_argument(
        "--scheduler",
        choices=["whistling", "insertion"],
        default="whistling",
        help="rover scheduler (insertion: the cheapest-insertion baseline)",
    )
    p.add_argument(
        "--iterations", type=int_type(low=0, high=1_000_000), default=16, help="WHISTLING samples per reschedule"
    )
    p.add_argument(
        "--heuristic",
        choices=["nearest-next", "savings"],
        default="nearest-next",
        help="WHISTLING's constructive heuristic (savings: open-path Clarke-Wright savings)",
    )
    p.add_argument(
        "--bias", default="poly:6", help="WHISTLING's bias function: poly:P (h**P) or exp:R (exp(R (h - 1)))"
    )
    p.add_argument(
        "--stop",
        default=None,
        help="WHISTLING's stopping rule instead of --iterations: samples:N, no-improvement:K, seconds:S "
        "(wall clock: the plan then depends on the machine), comma-joined: the first that fires",
    )
    p.add_argument(
        "--sync",
        choices=["round-robin", "async"],
        default="round-robin",
        help="round-robin: one auction at a time, in turns (the paper's experiment); "
        "async: overlapping auctions under the paper's rules",
    )
    p.add_argument(
        "--clearing",
        choices=["paper", "combinatorial"],
        default="paper",
        help="OpTrader clearing: paper (one task per bidder) or combinatorial (bundle bids, exact winner "
        "determination)",
    )
    p.add_argument(
        "--contracts",
        choices=list(CONTRACTS),
        default="single",
        help="RoboTrader contracts: single tasks (the paper's), also bundles of two adjacent tasks, also swaps "
        "of one task each between two rovers, also pair contracts (two rovers re-split their routes), or all",
    )
    p.add_argument(
        "--pricing",
        choices=["insertion", "whistling"],
        default="insertion",
        help="how schedulers price bids and reserves: cheapest insertion / splice, or their WHISTLING search "
        "(needs --scheduler whistling)",
    )


def market_config(args: argparse.Namespace) -> Any:
    """The :class:`~marsmarket.market.modes.MarketConfig` of the market options (an impossible
    combination is an :class:`InputError` naming the option)."""
    from marsmarket.market.modes import MarketConfig
    from marsmarket.scheduling.scheduler import SchedulerSpec

    spec = SchedulerSpec(args.scheduler, whistling_params(args))
    try:
        return MarketConfig(
            epsilon=args.epsilon,
            auction_seconds=args.auction_seconds,
            scheduler=spec,
            sync=args.sync,
            clearing=args.clearing,
            contracts=args.contracts,
            pricing=args.pricing,
        )
    except InputError as exc:  # name the option, not the library's field
        raise InputError(exc.problem, field=f"--{(exc.field or 'arguments').replace('_', '-')}") from None


#: The options that set WHISTLING's search (refused with another scheduler: they would change nothing).
WHISTLING_OPTIONS = ("--iterations", "--heuristic", "--bias", "--stop")


def whistling_json(args: argparse.Namespace) -> dict[str, Any] | None:
    """The WHISTLING settings a run used, as given (``None`` with another scheduler), for ``--json``.

    Examples
    --------
    >>> whistling_json(argparse.Namespace(scheduler="whistling", iterations=16, heuristic="savings",
    ...                                   bias="poly:6", stop=None))
    {'iterations': 16, 'heuristic': 'savings', 'bias': 'poly:6', 'stop': None}
    >>> whistling_json(argparse.Namespace(scheduler="insertion")) is None
    True
    """
    if args.scheduler != "whistling":
        return None
    iterations = None if args.stop is not None else args.iterations
    return {"iterations": iterations, "heuristic": args.heuristic, "bias": args.bias, "stop": args.stop}


def whistling_params(args: argparse.Namespace) -> Any:
    """The :class:`~marsmarket.scheduling.whistling.WhistlingParams` of ``--iterations``, ``--heuristic``,
    ``--bias`` and ``--stop`` (a bad value is an :class:`InputError` naming the option).

    Examples
    --------
    >>> a = argparse.Namespace(scheduler="whistling", iterations=16, heuristic="savings", bias="exp:8",
    ...                        stop="no-improvement:4")
    >>> p = whistling_params(a)
    >>> p.heuristic.name, p.bias, p.stop
    ('savings', Exponential(rate=8.0), NoImprovement(k=4))
    >>> whistling_params(argparse.Namespace(scheduler="whistling", iterations=16, heuristic="nearest-next",
    ...                                     bias="poly:99", stop=None))
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: --bias: 'poly:99': bias exponent: must be a number in [0, 64], got 99.0
    """
    from marsmarket.scheduling.heuristics import HEURISTICS, parse_bias
    from marsmarket.scheduling.stop import parse_stop
    from marsmarket.scheduling.whistling import WhistlingParams

    def named(option: str, parse: Callable[[str], Any], text: str) -> Any:
        try:
            return parse(text)
        except InputError as exc:
            raise InputError(exc.problem, field=option) from None

    if args.scheduler != "whistling":
        for option in WHISTLING_OPTIONS:
            if given(args, option):
                raise InputError(f"is an option of WHISTLING and changes nothing with --scheduler {args.scheduler}",
                                 field=option)  # fmt: skip
    bias = named("--bias", parse_bias, args.bias)
    if args.stop is not None and given(args, "--iterations"):
        raise InputError("is a stopping rule instead of --iterations: give one of them (samples:N for a count)",
                         field="--stop")  # fmt: skip
    stop = None if args.stop is None else named("--stop", parse_stop, args.stop)
    return WhistlingParams(iterations=args.iterations, heuristic=HEURISTICS[args.heuristic], bias=bias, stop=stop)


_UNUSED = {
    "clearing": "combinatorial clearing needs bundle bids: --mapa 2 or more and a mode whose OpTrader awards by bids",
    "contracts": "the RoboTraders hold no auctions in this mode",
    "pricing": "nobody prices a bid in this mode",
}


def check_applies(args: argparse.Namespace, config: Any) -> None:
    """Refuse a market option that would change nothing in this run's ``--mode`` at its ``--mapa``.

    Examples
    --------
    >>> from marsmarket.market.modes import MarketConfig
    >>> check_applies(argparse.Namespace(mode="otnorm", mapa=3, clearing="combinatorial"),
    ...               MarketConfig(clearing="combinatorial"))
    >>> try:
    ...     check_applies(argparse.Namespace(mode="otnorm", mapa=1, clearing="combinatorial"),
    ...                   MarketConfig(clearing="combinatorial"))
    ... except InputError as exc:
    ...     print(exc.field)
    --clearing
    """
    from marsmarket.market.modes import Mode

    unused = config.unused_in(Mode.parse(args.mode), args.mapa)
    if unused:
        name = unused[0]
        raise InputError(
            f"{getattr(args, name)} changes nothing in mode {args.mode} at MAPA {args.mapa} ({_UNUSED[name]})",
            field=f"--{name}",
        )


def wants_note(args: argparse.Namespace) -> bool:
    """A note on stderr (what a long run will take) is for people: never with ``--json`` or ``-q``.

    Examples
    --------
    >>> wants_note(argparse.Namespace(json=False)), wants_note(argparse.Namespace(json=True))
    (True, False)
    """
    return not (getattr(args, "json", False) or getattr(args, "quiet", False))


def wants_progress(args: argparse.Namespace) -> bool:
    """Progress is drawn on a terminal's stderr only, never with ``--json``, ``-q`` or ``--no-progress``."""
    if getattr(args, "json", False) or getattr(args, "quiet", False) or getattr(args, "no_progress", False):
        return False
    try:
        return sys.stderr is not None and sys.stderr.isatty()
    except (OSError, ValueError):
        return False


def progress_bar(args: argparse.Namespace, label: str) -> tuple[Callable[[int, int], None], Callable[[], None]]:
    """A ``(update(done, total), close())`` pair drawing a bar on a terminal only (:func:`wants_progress`)."""
    if not wants_progress(args):
        return (lambda done, total: None), (lambda: None)
    from rich.console import Console
    from rich.progress import Progress

    bar = Progress(console=Console(stderr=True), transient=True)
    bar.start()
    task = bar.add_task(label, total=None)

    def update(done: int, total: int) -> None:
        bar.update(task, completed=done, total=total)

    return update, bar.stop


@contextlib.contextmanager
def progress(args: argparse.Namespace, label: str, seconds: float | None = None) -> Iterator[None]:
    """A spinner with the elapsed time (against ``seconds``, a time limit, when given) on a terminal only."""
    if not wants_progress(args):
        yield
        return
    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    columns = [SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn()]
    if seconds is not None:
        columns.append(TextColumn(f"(limit {seconds:g} s)"))
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        bar.add_task(label, total=None)
        yield
