"""The one number validator: every number marsmarket reads goes through here.

Files (scenarios, plans, regions), command-line options and constructors
(:class:`~marsmarket.problem.Rover`, ``MarketConfig``, ``Faults``, ...)
check their numbers with :func:`number` / :func:`integer`, or
:func:`parse_number` / :func:`parse_integer` for text.  A number that is not
one, is not finite, is too large for Python to convert (a 400-digit integer)
or lies outside the allowed range is refused with one
:class:`~marsmarket.errors.InputError` whose message says the whole range:
``must be an integer >= 1, got -1``.
"""

from __future__ import annotations

import math
import numbers

from marsmarket.errors import InputError

__all__ = ["MAX_MAGNITUDE", "integer", "number", "parse_integer", "parse_number"]

#: Largest accepted magnitude of a coordinate, speed, duration or field size
#: (unless a caller says otherwise).  Beyond it distances lose all precision
#: and squares overflow, so it is bad input.
MAX_MAGNITUDE = 1e9


def _fmt(x: float) -> str:
    """A number as the user wrote it: an integer exactly, a float short when that is exact, else in full."""
    if isinstance(x, numbers.Integral) and not isinstance(x, bool):
        return str(int(x))
    x = float(x)
    short = f"{x:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")
    if not math.isfinite(x) or float(short) == x:
        return short
    return str(int(x)) if x.is_integer() and abs(x) < 2**63 else repr(x)


def _range(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    if low is not None and high is not None:
        return f"in {'(' if low_open else '['}{_fmt(low)}, {_fmt(high)}{')' if high_open else ']'}"
    if low is not None:
        return f"{'>' if low_open else '>='} {_fmt(low)}"
    if high is not None:
        return f"{'<' if high_open else '<='} {_fmt(high)}"
    return ""


def _shown(value: object) -> str:
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 133:  # over 40 digits
        return f"an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits"
    if isinstance(value, float | int) and not isinstance(value, bool):
        return _fmt(value)
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _expect(
    low: float | None, high: float | None, low_open: bool, high_open: bool, magnitude: float, integral: bool
) -> tuple[str, float | None, float | None]:
    """The ``must be ...`` text and the effective bounds."""
    lo = low if low is not None else (-magnitude if math.isfinite(magnitude) else None)
    hi = high if high is not None else (magnitude if math.isfinite(magnitude) else None)
    allowed = _range(lo, hi, low_open and low is not None, high_open and high is not None)
    return f"must be {'an integer' if integral else 'a number'} {allowed}".rstrip(), lo, hi


def number(
    value: object,
    field: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    magnitude: float = MAX_MAGNITUDE,
    integral: bool = False,
) -> float:
    """``value`` as a finite float within the range, or an :class:`InputError` naming ``field``.

    Parameters
    ----------
    value
        An int or float (numpy scalars too); bools and strings are refused.
    field
        The name the error gives, e.g. ``"rovers[2].speed"`` or ``"--delay"``.
    low, high
        Bounds; ``low_open`` / ``high_open`` exclude them.
    magnitude
        Largest accepted absolute value when no bound says more
        (:data:`MAX_MAGNITUDE`; ``math.inf`` for none).
    integral
        Whether the number must be an integer (its message then says so).

    Examples
    --------
    >>> number(3, "x")
    3.0
    >>> number(0, "speed", low=0, low_open=True)
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: speed: must be a number in (0, 1e9], got 0
    >>> number(10**400, "claimed_cost", magnitude=math.inf)
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: claimed_cost: must be a finite number, got an integer of about 401 digits
    """

    def fail(got: str, finite: bool = False) -> InputError:  # the text only when it is needed (a hot path)
        want = _expect(low, high, low_open, high_open, magnitude, integral)[0]
        return InputError(f"{want.replace('a number', 'a finite number', 1) if finite else want}, got {got}",
                          field=field)  # fmt: skip

    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise fail(f"{type(value).__name__} {_shown(value)}")
    if integral and not isinstance(value, numbers.Integral):
        raise fail(_shown(value))
    try:
        x = float(value)
    except (OverflowError, ValueError):
        x = math.inf
    if not math.isfinite(x):
        raise fail(_shown(value), finite=True)
    lo = low if low is not None else (-magnitude if math.isfinite(magnitude) else None)
    hi = high if high is not None else (magnitude if math.isfinite(magnitude) else None)
    low_open, high_open = low_open and low is not None, high_open and high is not None
    too_low = lo is not None and (x <= lo if low_open else x < lo)
    too_high = hi is not None and (x >= hi if high_open else x > hi)
    if too_low or too_high:
        raise fail(_shown(value))
    return x


def integer(value: object, field: str, *, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an int within ``[low, high]``, or an :class:`InputError` naming ``field``.

    Examples
    --------
    >>> integer(-1, "--mapa", low=1)
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: --mapa: must be an integer >= 1, got -1
    """
    number(value, field, low=low, high=high, magnitude=math.inf, integral=True)
    return int(value)  # type: ignore[call-overload]


def parse_number(
    text: str,
    field: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    magnitude: float = MAX_MAGNITUDE,
) -> float:
    """:func:`number` of the text ``text`` (an option's value).

    Examples
    --------
    >>> parse_number("2.5", "--delay", low=0)
    2.5
    >>> parse_number("fast", "--delay", low=0)
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: --delay: must be a number in [0, 1e9], got 'fast'
    """
    bounds = {"low": low, "high": high, "low_open": low_open, "high_open": high_open, "magnitude": magnitude}
    try:
        value = float(text) if len(text) <= 400 else math.inf
    except ValueError:
        want = _expect(low, high, low_open, high_open, magnitude, False)[0]
        raise InputError(f"{want}, got {_shown(text)}", field=field) from None
    return number(value, field, **bounds)  # type: ignore[arg-type]


def parse_integer(text: str, field: str, *, low: int | None = None, high: int | None = None) -> int:
    """:func:`integer` of the text ``text`` (an option's value).

    Examples
    --------
    >>> parse_integer("0", "--mapa", low=1)
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: --mapa: must be an integer >= 1, got 0
    """
    stripped = text.strip()
    digits = stripped[1:] if stripped[:1] in "+-" else stripped
    if not digits.isdigit() or not digits.isascii():
        want = _expect(low, high, False, False, math.inf, True)[0]
        raise InputError(f"{want}, got {_shown(text)}", field=field)
    if len(digits) > 30:
        want = _expect(low, high, False, False, math.inf, True)[0]
        raise InputError(f"{want}, got an integer of {len(digits.lstrip('0'))} digits", field=field)
    return integer(int(stripped), field, low=low, high=high)
