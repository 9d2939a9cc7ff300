"""Type and range checks shared by parameter dataclasses, robot cards and command-line options.

Each check says in one line which field is wrong, what it holds and what it must be; callers
wrap that reason in the error type of their input (a card's file, an option's name).
"""

from __future__ import annotations

import dataclasses
import datetime
import difflib
import math
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from lerobot_xekbc.errors import ParameterError


@dataclass(frozen=True)
class Bound:
    """The range of a number: ``minimum <= v`` (or ``above < v``) and ``v <= maximum``."""

    minimum: float | None = None
    above: float | None = None
    maximum: float | None = None

    def holds(self, value: float) -> bool:
        """Whether ``value`` lies in the range."""
        return (
            (self.minimum is None or value >= self.minimum)
            and (self.above is None or value > self.above)
            and (self.maximum is None or value <= self.maximum)
        )

    def describe(self) -> str:
        """The range as text, e.g. '>= 0 and <= 1'."""
        parts = [
            f"{sign} {value if isinstance(value, int) else f'{value:g}'}"
            for sign, value in (("> ", self.above), (">=", self.minimum), ("<=", self.maximum))
            if value is not None
        ]
        return " and ".join(part.replace(">  ", "> ") for part in parts)


ANY = Bound()
AT_LEAST_0 = Bound(minimum=0)
AT_LEAST_1 = Bound(minimum=1)
POSITIVE = Bound(above=0)
FRACTION = Bound(minimum=0, maximum=1)


def kind_of(value: object) -> str:
    """How a value reads in an error message: the string 'abc', the integer 5, a list of 3 items."""
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, numbers.Integral):
        return f"the integer {value}"
    if isinstance(value, numbers.Real):
        return f"the number {value}"
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return f"the string {text!r}"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)} item{'s' if len(value) != 1 else ''}"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, (datetime.date, datetime.time)):
        return f"the date/time {value.isoformat()}"
    if value is None:
        return "nothing"
    return f"a {type(value).__name__}"


def number_problem(value: object, bound: Bound = ANY, integer: bool = False) -> str | None:
    """Why ``value`` is not a finite number (an integer if ``integer``) in ``bound``; None if it is."""
    need = ("an integer" if integer else "a finite number") + (
        f" {bound.describe()}" if bound.describe() else ""
    )
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return f"must be {need}, not {kind_of(value)}"
    if integer and not isinstance(value, numbers.Integral):
        return f"must be {need}, not {kind_of(value)}"
    if not math.isfinite(float(value)):
        return f"must be {need}, not {value}"
    if not bound.holds(float(value)):
        return f"must be {need}"
    return None


def closest_hint(key: str, valid: Iterable[str]) -> str:
    """ "; did you mean 'home'?" when one of ``valid`` is close to ``key``, else an empty string."""
    match = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.6)
    return f"; did you mean '{match[0]}'?" if match else ""


def unknown_key_reason(key: str, valid: Iterable[str]) -> str:
    """The message for a key nobody reads: the closest valid key, or the list of them."""
    valid = list(valid)
    hint = closest_hint(key, valid)
    return f"unknown key '{key}'" + (hint if hint else f"; valid keys are: {', '.join(valid)}")


_INTEGER_FIELD = {"float": False, "int": True}


def check_fields(obj: object, bounds: Mapping[str, Bound]) -> None:
    """Check every bool, int and float field of dataclass ``obj`` for its type, finiteness and bound.

    Fields missing from ``bounds`` are only checked for type and finiteness, so new fields are
    covered before anyone decides their range.
    """
    owner = type(obj).__name__
    for item in dataclasses.fields(obj):  # type: ignore[arg-type]
        annotation = item.type if isinstance(item.type, str) else getattr(item.type, "__name__", "")
        if annotation not in _INTEGER_FIELD and annotation != "bool":
            continue
        value = getattr(obj, item.name)
        if annotation == "bool":
            reason = None if isinstance(value, bool) else f"must be true or false, not {kind_of(value)}"
        else:
            reason = number_problem(value, bounds.get(item.name, ANY), integer=_INTEGER_FIELD[annotation])
        if reason is not None:
            raise ParameterError(f"{owner}.{item.name} = {value!r}: {reason}", item.name, reason)


def check_option(option: str, value: object, bound: Bound, integer: bool = False) -> None:
    """Refuse a command-line option value outside ``bound``, naming the option: '--fps 0: must be ...'."""
    if value is None:
        return
    reason = number_problem(value, bound, integer=integer)
    if reason is not None:
        raise ParameterError(f"{option} {value}: {reason}", option, reason)
