"""The table S1 restitution experiment: a grain dropped onto a grain glued to a plate.

Table S1 note: "the restitution coefficient was measured for particle-particle collisions with
one particle glued to a stainless steel plate and with an impact velocity of 0.48 m/s". We
simulate exactly that: the lower grain is fixed (zero inverse mass), the upper one approaches it
head-on at ``speed``. Gravity is off during the collision (it changes the ~0.2 ms contact by
g t_c / v ~ 4e-3 of the speed, and would make the rebound speed depend on where it is read).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from sandfish.dem.engine import Box, DemSystem
from sandfish.dem.presets import DemPreset, get_preset

__all__ = ["CollisionResult", "collide"]

TABLE_S1_IMPACT_SPEED = 0.48  # m/s, Ref: table S1 note


@dataclasses.dataclass(frozen=True)
class CollisionResult:
    """Outcome of one head-on collision with a fixed grain.

    Attributes:
      preset: preset name.
      diameter: grain diameter, m.
      speed: impact speed, m/s.
      dt: time step, s.
      restitution: rebound speed / impact speed (normal direction).
      contact_time_s: duration of the contact (overlap > 0), s.
      max_overlap_over_radius: largest overlap divided by the grain radius.
    """

    preset: str
    diameter: float
    speed: float
    dt: float
    restitution: float
    contact_time_s: float
    max_overlap_over_radius: float

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def collide(preset: str | DemPreset = "glass-3mm", speed: float = TABLE_S1_IMPACT_SPEED,
            diameter: float | None = None, dt: float | None = None,
            damping: bool = True) -> CollisionResult:
    """Run the restitution experiment and measure e, the contact time and the peak overlap.

    Args:
      preset: DEM preset (name or object).
      speed: impact speed, m/s, in (0, 10].
      diameter: grain diameter (m); default: the number-mean diameter of the preset's mixture.
      dt: time step (s); default: the preset's.
      damping: False switches G_n off (an elastic collision, e = 1 up to integration error).
    """
    p = get_preset(preset)
    if not (math.isfinite(speed) and 0.0 < speed <= 10.0):
        raise ValueError(f"speed must lie in (0, 10] m/s, got {speed!r}")
    d = p.grains.mean_diameter if diameter is None else float(diameter)
    if not (math.isfinite(d) and 1e-5 <= d <= 0.1):
        raise ValueError(f"diameter must lie in [1e-5, 0.1] m, got {diameter!r}")
    r = 0.5 * d
    gap = 0.05 * r  # start just apart so that the first step is contact-free
    box = Box((-5 * r, -5 * r, -5 * r), (5 * r, 5 * r, 10 * r), walls=(False,) * 6)
    pos = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 2 * r + gap]])
    sys_ = DemSystem(p, pos, [r, r], box, fixed=[True, False], gravity=0.0, dt=dt,
                     damping=damping)
    sys_.vel[1, 2] = -speed
    in_contact = 0
    worst = 0.0
    max_steps = int(10 * (gap / speed + 1e-2) / sys_.dt) + 10
    for _ in range(max_steps):
        sys_.step(1)
        delta = 2 * r - (sys_.pos[1, 2] - sys_.pos[0, 2])
        if delta > 0:
            in_contact += 1
            worst = max(worst, delta)
        elif in_contact:
            break
    else:
        raise RuntimeError(f"collision did not end within {max_steps} steps")
    e = float(sys_.vel[1, 2] / speed)
    return CollisionResult(preset=p.name, diameter=d, speed=float(speed), dt=sys_.dt,
                           restitution=e, contact_time_s=float(in_contact * sys_.dt),
                           max_overlap_over_radius=float(worst / r))
