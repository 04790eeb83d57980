"""Strict JSON for the commands' ``--json`` output (RFC 8259: no NaN, Infinity or -Infinity).

Python's ``json.dumps`` writes ``NaN`` and ``Infinity`` by default, which strict parsers (jq,
JavaScript's ``JSON.parse``) refuse. :func:`dumps` never does: a value that is not a finite
number raises ValueError naming its key, which the CLI reports as one line with exit status 2
(sandfish/cli/__init__.py). A quantity that is undefined for a known reason is written as
``null`` beside a ``*_reason`` field by the command itself, before it calls :func:`dumps`.
"""

from __future__ import annotations

import json
import math

__all__ = ["dumps", "first_non_finite"]


def first_non_finite(obj, path: str = "") -> tuple[str, float] | None:
    """(key path, value) of the first float in ``obj`` (dicts, lists, tuples) that is not finite."""
    if isinstance(obj, float):
        return None if math.isfinite(obj) else (path or "value", obj)
    if isinstance(obj, dict):
        items = ((f"{path}.{k}" if path else str(k), v) for k, v in obj.items())
    elif isinstance(obj, (list, tuple)):
        items = ((f"{path}[{i}]", v) for i, v in enumerate(obj))
    else:
        return None
    for key, value in items:
        found = first_non_finite(value, key)
        if found:
            return found
    return None


def dumps(obj, what: str, **kwargs) -> str:
    """``json.dumps(obj, allow_nan=False, **kwargs)``; ValueError naming the non-finite key.

    ``what`` names the result in the message (e.g. "rft eta").
    """
    bad = first_non_finite(obj)
    if bad:
        raise ValueError(f"{what}: {bad[0]} is {bad[1]!r}, not a finite number: it cannot be "
                         "measured here, so no JSON is printed")
    return json.dumps(obj, allow_nan=False, **kwargs)
