"""Parameter specifications: the allowed type and range of every sweep parameter.

A :class:`Param` normalises one value (``check(key, value)``) or raises ValueError naming the
config key, the value and the allowed range, so that a sweep is rejected before any work starts.
"""

from __future__ import annotations

import dataclasses
import math

__all__ = ["Param"]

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
