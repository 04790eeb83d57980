"""``body_spec``: one entry point for both bodies, with the argument checks at the boundary."""

from __future__ import annotations

import inspect

from sandfish.models.robot import robot_spec
from sandfish.models.sandfish import sandfish_spec
from sandfish.models.spec import ROOTS, BodySpec

__all__ = ["BODIES", "body_spec", "body_parameters"]

BODIES = {"sandfish": sandfish_spec, "robot": robot_spec}


def body_parameters(body: str) -> tuple[str, ...]:
    """Names of the keyword parameters ``body`` accepts beyond n_segments, shape and root."""
    builder = _builder(body)
    return tuple(name for name, p in inspect.signature(builder).parameters.items()
                 if p.kind is inspect.Parameter.KEYWORD_ONLY)


def _builder(body: str):
    try:
        return BODIES[body]
    except (KeyError, TypeError):
        raise ValueError(f"body must be one of {', '.join(BODIES)}, got {body!r}") from None


def body_spec(body: str = "sandfish", *, n_segments: int | None = None, shape: str | None = None,
              root: str = "planar", **params) -> BodySpec:
    """The geometry, masses and servos of ``body`` ("sandfish" or "robot") in SI.

    Args:
      body: "sandfish" (section 4.1) or "robot" (section 4.2).
      n_segments: number of segments (default 50 sandfish, 7 robot), integer in [2, 200].
      shape: sandfish "tapered" (default) or "uniform"; robot None or "box".
      root: "planar" (slides x, y and hinge z on segment_0, the default) or "free" (6-DoF).
      **params: body parameters, see :func:`sandfish.models.sandfish.sandfish_spec` and
        :func:`sandfish.models.robot.robot_spec` (length, mass, head_drag, kp, kv, ...).
    """
    builder = _builder(body)
    if root not in ROOTS:
        raise ValueError(f"root must be one of {', '.join(ROOTS)}, got {root!r}")
    allowed = body_parameters(body)
    for name in params:
        if name not in allowed:
            raise ValueError(f"{name!r} is not a {body} parameter; allowed: {', '.join(allowed)}")
    return builder(n_segments, shape, root, **params)
