"""The paper's numbers (Maladen et al. 2011) from ``sandfish/data/paper_targets.toml``.

One entry per number: :func:`target` ``("rft.eta_lp_flat")`` gives a :class:`Target` with the
value, the paper's error (``None`` where it gives none), the unit (SI where physical; ``"1"``
dimensionless, ``"bl"`` body lengths, ``"%"``, ``"deg"``), the section / figure / table it comes
from and a short text. REPRODUCTION.md, the figures and the tests read the paper's numbers from
here, so each is typed once. The file is read through :mod:`importlib.resources` (it ships
inside the package).
"""

from __future__ import annotations

import dataclasses
import functools
import tomllib
from fractions import Fraction
from importlib import resources

__all__ = ["Target", "target", "all_targets", "TARGETS_FILE"]

TARGETS_FILE = "data/paper_targets.toml"  # inside the sandfish package
_FIELDS = {"value", "error", "unit", "source", "text"}


@dataclasses.dataclass(frozen=True)
class Target:
    """One number of the paper.

    ``value``: a float (an int for counts), or ``(lo, hi)`` for a range; ``error``: the paper's
    +- (same unit), or ``None``; ``unit``: see the module docstring; ``source``: where in the
    paper; ``text``: what it is, with the paper's unit where the value was converted to SI.
    """

    key: str
    value: float | int | tuple[float, float]
    unit: str
    source: str
    text: str
    error: float | None = None

    def quote(self, scale: float = 1.0) -> str:
        """The number as the paper states it: ``"0.57 +- 0.01"``, ``"0.66"``, ``"0.05-0.15"``;
        ``scale`` converts the unit for display (100 for m -> cm)."""

        def fmt(x: float) -> str:
            return f"{round(x * scale, 10):g}"

        if isinstance(self.value, tuple):
            return "-".join(fmt(v) for v in self.value)
        return fmt(self.value) + ("" if self.error is None else f" +- {fmt(self.error)}")

    def fraction(self) -> str:
        """The value as a small fraction (``0.1666...`` -> ``"1/6"``), for the taper stations."""
        return str(Fraction(self.value).limit_denominator(12))


def _flatten(table: dict, prefix: str = ""):
    for name, item in table.items():
        key = f"{prefix}{name}"
        if not isinstance(item, dict):
            raise ValueError(f"paper targets: {key} must be a table, got {item!r}")
        if "value" in item:
            yield key, item
        else:
            yield from _flatten(item, key + ".")


def _make(key: str, entry: dict) -> Target:
    extra = set(entry) - _FIELDS
    missing = {"value", "unit", "source", "text"} - set(entry)
    if extra or missing:
        raise ValueError(f"paper target {key}: fields must be {sorted(_FIELDS)} (error optional); "
                         f"unknown {sorted(extra)}, missing {sorted(missing)}")
    value = entry["value"]
    if isinstance(value, list):
        if len(value) != 2 or not value[0] < value[1]:
            raise ValueError(f"paper target {key}: a range must be [lo, hi] with lo < hi, "
                             f"got {value!r}")
        value = (float(value[0]), float(value[1]))
    elif not isinstance(value, int):  # an integer (segment counts) stays one
        value = float(value)
    error = entry.get("error")
    if error is not None and not error > 0:
        raise ValueError(f"paper target {key}: error must be > 0, got {error!r}")
    return Target(key, value, entry["unit"], entry["source"], entry["text"],
                  None if error is None else float(error))


@functools.lru_cache(maxsize=1)
def all_targets() -> dict[str, Target]:
    """Every target, by key, in the file's order."""
    text = resources.files("sandfish").joinpath(TARGETS_FILE).read_text(encoding="utf-8")
    return {key: _make(key, entry) for key, entry in _flatten(tomllib.loads(text))}


def target(key: str) -> Target:
    """The paper's number ``key`` (e.g. ``"rft.eta_lp_flat"``); ValueError for an unknown key."""
    targets = all_targets()
    if key not in targets:
        raise ValueError(f"key must be one of the paper targets ({', '.join(targets)}), "
                         f"got {key!r}")
    return targets[key]
