"""Boundary checks: bad input raises ValueError naming the parameter, its value and the range.

:class:`Param` describes one parameter (type, default, bounds, choices, unit) and checks a value
against it; :data:`sandfish.scenario.FIELDS` and the sweep kinds are tables of them.
"""

from __future__ import annotations

import dataclasses
import math
import numbers

import numpy as np

__all__ = ["check_in_range", "check_positive", "check_choice", "check_surface", "Param",
           "Z_SURFACE_MAX"]

#: The farthest a bed's free surface may lie from the world origin, m. The depth laws are
#: measured over centimetres (rod drags to 7.6 cm, the paper's figure S1); a surface metres away
#: is a unit mistake (millimetres read as metres), and far enough (hypothesis found 4.9e304 m)
#: the stress times a facet's area overflows to inf.
Z_SURFACE_MAX = 10.0


def _fmt_interval(lo, hi, lo_open, hi_open) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open or math.isinf(hi) else "]"
    left = "(" if lo_open or math.isinf(lo) else left
    return f"{left}{lo:g}, {hi:g}{right}"


def check_in_range(name: str, value, lo: float = -math.inf, hi: float = math.inf, *,
                   lo_open: bool = False, hi_open: bool = False, unit: str = "") -> np.ndarray:
    """Return ``value`` as a float array after checking every element lies in the interval.

    Raises ValueError such as ``a_over_lambda must lie in (0, 1), got 1.2``; a boolean (which
    numpy would read as 0 or 1) is not a number here.
    """
    try:
        raw = np.asarray(value)
        if raw.dtype == np.bool_:
            raise TypeError
        arr = raw.astype(float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    suffix = f" {unit}" if unit else ""
    bad = ~np.isfinite(arr)
    bad |= (arr <= lo) if lo_open else (arr < lo)
    bad |= (arr >= hi) if hi_open else (arr > hi)
    if np.any(bad):
        first = arr[bad].ravel()[0] if arr.ndim else arr.item()
        raise ValueError(f"{name} must lie in {_fmt_interval(lo, hi, lo_open, hi_open)}{suffix}, "
                         f"got {first:g}")
    return arr


def check_surface(z_surface) -> float:
    """``z_surface`` (m, world z of the bed's free surface) as a float in [-:data:`Z_SURFACE_MAX`,
    :data:`Z_SURFACE_MAX`]; ValueError naming it for anything else (booleans, non-numbers,
    NaN and infinities included)."""
    if (isinstance(z_surface, (bool, np.bool_)) or not isinstance(z_surface, numbers.Real)
            or not math.isfinite(z_surface)):
        raise ValueError(f"z_surface must be a finite height in m, got {z_surface!r}")
    return float(check_in_range("z_surface", z_surface, -Z_SURFACE_MAX, Z_SURFACE_MAX, unit="m"))


def check_positive(name: str, value, high: float = math.inf, allow_zero: bool = False, *,
                   unit: str = "") -> float:
    """Return ``value`` as float after checking it is finite, > 0 (or >= 0) and <= ``high``."""
    arr = check_in_range(name, value, 0.0, high, lo_open=not allow_zero, unit=unit)
    return float(arr) if arr.ndim == 0 else arr


def check_choice(name: str, value, choices) -> str:
    """Return ``value`` if it is one of ``choices``; otherwise raise naming the allowed values."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(str, choices))}, got {value!r}")
    return value


_TYPES = ("float", "int", "str", "bool")


@dataclasses.dataclass(frozen=True)
class Param:
    """One parameter of a point kind.

    Attributes:
      type: "float", "int", "str" or "bool".
      default: the value used when neither base nor grid gives one (``None``: resolved by the
        kind from the other parameters, or optional where ``optional`` is true).
      lo, hi: closed bounds for numbers (``lo_open`` / ``hi_open`` make them open).
      choices: the allowed strings.
      optional: ``None`` is an allowed value (e.g. "the model's default depth").
      unit: shown in error messages and docs.
      doc: one line.
    """

    type: str
    default: object = None
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()
    optional: bool = False
    unit: str = ""
    doc: str = ""

    def __post_init__(self):
        if self.type not in _TYPES:
            raise ValueError(f"Param.type must be one of {', '.join(_TYPES)}, got {self.type!r}")

    def allowed(self) -> str:
        """The allowed values in words, for error messages and the docs."""
        if self.type == "str":
            text = "one of " + ", ".join(map(str, self.choices))
        elif self.type == "bool":
            text = "true or false"
        else:
            left = "(" if self.lo_open or math.isinf(self.lo) else "["
            right = ")" if self.hi_open or math.isinf(self.hi) else "]"
            kind = "an integer" if self.type == "int" else "a number"
            text = f"{kind} in {left}{self.lo:g}, {self.hi:g}{right}"
            if self.unit:
                text += f" {self.unit}"
        return text + (" (or omitted)" if self.optional else "")

    def check(self, key: str, value):
        """Return ``value`` normalised to the parameter's type; ValueError naming ``key``."""
        if value is None and self.optional:
            return None

        def bad():
            return ValueError(f"{key} must be {self.allowed()}, got {value!r}")

        if self.type == "bool":
            if not isinstance(value, bool):
                raise bad()
            return value
        if self.type == "str":
            if not isinstance(value, str) or value not in self.choices:
                raise bad()
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad()
        if self.type == "int":
            if isinstance(value, float) and not value.is_integer():
                raise bad()
            value = int(value)
        else:
            value = float(value)
        if not math.isfinite(value):
            raise bad()
        below = value <= self.lo if self.lo_open else value < self.lo
        above = value >= self.hi if self.hi_open else value > self.hi
        if below or above:
            raise bad()
        return value
