"""Declarative sweeps: a base configuration plus parameter grids, validated before any work.

A sweep config (TOML or a dict)::

    name = "fig6a-rft"          # optional; the file's stem by default
    seed = 0                    # base seed; each point's seed is derived from it and the point
    [base]
    kind = "rft"                # rft | inertia_free | simulate (see sandfish.experiments.points)
    medium = "glass-3mm-lp"
    [grid]
    a_over_lambda = [0.1, 0.2, 0.3]
    head_drag = [1.0, 0.3]

The points are the Cartesian product of the grids, in the order the grid keys are written (the
last key varies fastest). Each point holds every parameter of its kind (defaults filled in), so
its identity does not depend on how the config was written; the point's key also covers the
source code of the kind's model, so results of older code are not reused. Errors (unknown key,
empty grid, value out of range, duplicate points) raise ValueError naming the key, before any
point runs.
"""

from __future__ import annotations

import dataclasses
import itertools
import tomllib
from pathlib import Path

from sandfish.experiments.points import code_fingerprint, get_kind
from sandfish.integrity import canonical_json, content_key

__all__ = ["SweepConfig", "Point", "load_config", "config_from_dict", "expand", "point_key",
           "derive_seed"]

_TOP_KEYS = ("name", "seed", "base", "grid")
_SEED_MAX = 2**31 - 1


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """A validated sweep. ``grid`` maps parameter -> tuple of values (in order)."""

    name: str
    kind: str
    base: dict
    grid: dict
    seed: int = 0

    def as_dict(self) -> dict:
        return {"name": self.name, "seed": self.seed, "base": {"kind": self.kind, **self.base},
                "grid": {k: list(v) for k, v in self.grid.items()}}


@dataclasses.dataclass(frozen=True)
class Point:
    """One sweep point: the kind, every parameter (resolved), its seed, its key (hash) and the
    code fingerprint of its model."""

    kind: str
    params: dict
    seed: int
    key: str
    code: str = ""


def point_key(kind: str, params: dict, seed: int, code: str = "") -> str:
    """16 hex digits of SHA-256 over the kind, the resolved parameters, the seed and the code
    fingerprint of the kind's model (:func:`~sandfish.experiments.points.code_fingerprint`);
    :func:`sandfish.integrity.content_key`."""
    return content_key({"kind": kind, "params": params, "seed": seed, "code": code}, 16)


def derive_seed(base_seed: int, kind: str, params: dict) -> int:
    """A point's seed: SHA-256 of the base seed, kind and parameters, folded to [0, 2^31 - 1]."""
    digest = content_key({"base_seed": base_seed, "kind": kind, "params": params}, 8)
    return int(digest, 16) & _SEED_MAX


def _check_name(name) -> str:
    if not isinstance(name, str) or not name or any(c in name for c in '/\\:*?"<>| '):
        raise ValueError(f"name must be a non-empty string without spaces or path characters, "
                         f"got {name!r}")
    return name


def config_from_dict(data: dict, name: str | None = None) -> SweepConfig:
    """Validate a config dict (the parsed TOML) into a :class:`SweepConfig`.

    Every value of ``base`` and every grid value is checked against its kind's parameter
    specification; the whole grid is expanded once so that every error is found now.
    """
    if not isinstance(data, dict):
        raise ValueError(f"config must be a table, got {type(data).__name__}")
    for key in data:
        if key not in _TOP_KEYS:
            raise ValueError(f"unknown config key {key!r}: allowed top-level keys are "
                             f"{', '.join(_TOP_KEYS)}")
    name = _check_name(data.get("name", name if name is not None else "sweep"))
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= _SEED_MAX:
        raise ValueError(f"seed must be an integer in [0, {_SEED_MAX}], got {seed!r}")
    if not isinstance(data.get("base", {}), dict):
        raise ValueError("base must be a table of parameter = value")
    base = dict(data.get("base", {}))
    if "kind" not in base:
        raise ValueError("base.kind is required: one of rft, inertia_free, simulate")
    kind = get_kind(base.pop("kind"))
    grid_in = data.get("grid", {})
    if not isinstance(grid_in, dict):
        raise ValueError("grid must be a table of parameter = [values]")
    for key, value in base.items():
        if key not in kind.params:
            raise ValueError(f"unknown parameter base.{key} for kind {kind.name!r}: allowed "
                             f"{', '.join(kind.params)}")
        base[key] = kind.params[key].check(f"base.{key}", value)
    grid = {}
    for key, values in grid_in.items():
        if key == "kind":
            raise ValueError("grid.kind: a sweep has one kind; write one sweep per kind")
        if key not in kind.params:
            raise ValueError(f"unknown parameter grid.{key} for kind {kind.name!r}: allowed "
                             f"{', '.join(kind.params)}")
        if key in base:
            raise ValueError(f"grid.{key} is also set in base: set it in one place")
        if not isinstance(values, (list, tuple)) or len(values) == 0:
            raise ValueError(f"grid.{key} must be a non-empty list of values, got {values!r}")
        grid[key] = tuple(kind.params[key].check(f"grid.{key}[{i}]", v)
                          for i, v in enumerate(values))
    config = SweepConfig(name=name, kind=kind.name, base=base, grid=grid, seed=seed)
    expand(config)  # duplicate points are an error too
    return config


def load_config(path: str | Path) -> SweepConfig:
    """Read and validate a TOML sweep config; the sweep's name defaults to the file's stem."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"config file {str(p)!r} is a directory, not a TOML file")
    if not p.is_file():
        raise ValueError(f"config file {str(p)!r} does not exist")
    try:
        text = p.read_bytes().decode("utf-8")
        data = tomllib.loads(text)
    except OSError as err:
        raise ValueError(f"config file {str(p)!r} cannot be read: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise ValueError(f"config file {str(p)!r} is not UTF-8 text (binary? byte "
                         f"{err.start})") from None
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"config file {str(p)!r} is not valid TOML: {err}") from None
    try:
        return config_from_dict(data, name=p.stem)
    except ValueError as err:
        raise type(err)(f"config file {str(p)!r}: {err}") from None


def expand(config: SweepConfig) -> list[Point]:
    """The sweep's points in grid order (Cartesian product, last grid key fastest)."""
    kind = get_kind(config.kind)
    code = code_fingerprint(kind.name)
    keys = list(config.grid)
    points, seen = [], {}
    for combo in itertools.product(*(config.grid[k] for k in keys)):
        params = {k: spec.default for k, spec in kind.params.items()}
        params.update(config.base)
        params.update(zip(keys, combo, strict=True))
        params = kind.resolve(params)
        seed = derive_seed(config.seed, kind.name, params)
        key = point_key(kind.name, params, seed, code)
        if key in seen:
            raise ValueError(f"grid gives the same point twice ({canonical_json(params)}): "
                             "remove the duplicate value")
        seen[key] = True
        points.append(Point(kind.name, params, seed, key, code))
    return points
