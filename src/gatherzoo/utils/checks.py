"""Checks of user input: one owner for every "expected ..." message of the package.

Each check returns the value it accepted (converted where that is the point: ``number``
returns a float) and raises ``error`` (``ValueError`` unless the caller names its own
subclass, such as ``ScenarioError`` or ``OptionError``) with one message form::

    {field} {value!r}: expected {what}

``field`` names the thing as the user wrote it (``"episodes"``, ``"--processes"``,
``"scenario field 'n_agents' ="``); it is empty where the caller's context names it already
(an argparse ``type`` function, whose error argparse prefixes with ``argument --flag:``), and
the message is then ``{value!r}: expected {what}``. A ``bool`` is never an integer or a
number here, although Python counts it as one.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from typing import Literal, NoReturn, TypeVar, overload

__all__ = ["fail", "integer", "integer_pair", "is_integer", "number", "one_of"]

T = TypeVar("T")


def fail(field: str, value: object, what: str, error: type[Exception] = ValueError) -> NoReturn:
    """Raise ``error`` with the package's message form."""
    raise error(f"{field} {value!r}: expected {what}" if field else f"{value!r}: expected {what}")


def is_integer(value: object) -> bool:
    """Whether ``value`` is an integer: Python's or numpy's, never a bool."""
    return (not isinstance(value, bool) and isinstance(value, int)) or _is_numpy_int(value)


def integer_pair(value: object) -> tuple[int, int] | None:
    """``value`` as two Python ints if it holds exactly two integers (:func:`is_integer`),
    such as a ``(row, col)`` cell; None otherwise, for the caller to say what it expected."""
    try:
        items = list(value)  # type: ignore[call-overload]
    except TypeError:
        return None
    if len(items) != 2 or not all(is_integer(x) for x in items):
        return None
    return int(items[0]), int(items[1])


def _bounds(low: float | None, high: float | None, *, strict_low: bool = False) -> str:
    if low is not None and high is not None:
        return f" in [{low}, {high}]" if not strict_low else f" in ({low}, {high}]"
    if low is not None:
        return f" > {low}" if strict_low else f" >= {low}"
    if high is not None:
        return f" <= {high}"
    return ""


@overload
def integer(
    field: str,
    value: object,
    *,
    low: int | None = ...,
    high: int | None = ...,
    optional: Literal[False] = False,
    error: type[Exception] = ...,
) -> int: ...
@overload
def integer(
    field: str,
    value: object,
    *,
    low: int | None = ...,
    high: int | None = ...,
    optional: bool,
    error: type[Exception] = ...,
) -> int | None: ...
def integer(
    field: str,
    value: object,
    *,
    low: int | None = None,
    high: int | None = None,
    optional: bool = False,
    error: type[Exception] = ValueError,
) -> int | None:
    """``value`` if it is an integer (numpy's too, not a bool) within ``[low, high]``; None
    passes when ``optional``."""
    if value is None and optional:
        return None
    if is_integer(value):
        v: int = int(value)  # type: ignore[call-overload]
        if (low is None or v >= low) and (high is None or v <= high):
            return v
    what = "an integer" + _bounds(low, high)
    fail(field, value, f"None or {what}" if optional else what, error)


def _is_numpy_int(value: object) -> bool:
    import numpy as np

    return isinstance(value, np.integer)


@overload
def number(
    field: str,
    value: object,
    *,
    low: float | None = ...,
    high: float | None = ...,
    positive: bool = ...,
    finite: bool = ...,
    optional: Literal[False] = False,
    error: type[Exception] = ...,
) -> float: ...
@overload
def number(
    field: str,
    value: object,
    *,
    low: float | None = ...,
    high: float | None = ...,
    positive: bool = ...,
    finite: bool = ...,
    optional: bool,
    error: type[Exception] = ...,
) -> float | None: ...
def number(
    field: str,
    value: object,
    *,
    low: float | None = None,
    high: float | None = None,
    positive: bool = False,
    finite: bool = True,
    optional: bool = False,
    error: type[Exception] = ValueError,
) -> float | None:
    """``value`` as a float if it is a real number (not a bool, not NaN; finite unless
    ``finite=False``) within ``[low, high]``, or above 0 when ``positive``; None passes when
    ``optional``."""
    if value is None and optional:
        return None
    if positive:
        low = 0 if low is None else low
    ok = (not isinstance(value, bool) and isinstance(value, int | float)) or _is_numpy_real(value)
    if ok:
        v = float(value)  # type: ignore[arg-type]
        if not math.isnan(v) and (math.isfinite(v) or not finite):
            above = low is None or (v > low if positive else v >= low)
            if above and (high is None or v <= high):
                return v
    what = ("a finite number" if finite else "a number") + _bounds(low, high, strict_low=positive)
    fail(field, value, f"None or {what}" if optional else what, error)


def _is_numpy_real(value: object) -> bool:
    import numpy as np

    return isinstance(value, np.integer | np.floating)


def one_of(field: str, value: T, choices: Collection[T], error: type[Exception] = ValueError) -> T:
    """``value`` if it is one of ``choices`` (listed in the message in their given order)."""
    try:
        if value in choices:
            return value
    except TypeError:  # an unhashable value asked of a set
        pass
    fail(field, value, f"one of {list(choices)}", error)
