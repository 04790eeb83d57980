"""DEM presets: the table S1 grains of :mod:`sandfish.media` plus the numerics only the DEM needs.

The physical constants (diameters, density, k, G_n, mu_pp, mu_bp, restitution) are *not* typed
in here: each preset holds the very :class:`sandfish.media.Grains` object the RFT media use.
"""

from __future__ import annotations

import dataclasses
import math

from sandfish.media import GRAINS, Grains

__all__ = ["DemPreset", "PRESETS", "get_preset", "preset_names"]

GRAVITY = 9.81  # m/s^2, standard gravity (world -z)


@dataclasses.dataclass(frozen=True)
class DemPreset:
    """A simulated granular medium: table S1 grains and DEM numerics.

    Attributes:
      grains: table S1 parameters (from :data:`sandfish.media.GRAINS`).
      dt: time step, s. About a tenth of the Hertz contact time at the 0.48 m/s table S1 impact
        (0.19 ms for 3 mm glass, 0.75 ms for 6 mm plastic).
      tangential_damping: G_t (kg m^-1/2 s^-1) of the ``no_history`` friction: the slope of the
        viscous branch that regularises Coulomb friction near zero slip, |F_t| = min(mu F_n,
        G_t delta^(1/2) |v_t|). Chosen as large as the time step allows (G_t delta^(1/2) dt /
        m_eff, m_eff = m/7 with rotation, stays below 2 for the overlaps of a bed), so that
        friction reaches mu F_n at slip speeds of ~1 cm/s. Even so the drag then depends on the
        drag speed (~12 % per doubling measured at 5-20 cm/s): slowly slipping contacts carry
        less than mu F_n.
      spring_damping: G_t (kg m^-1/2 s^-1) of the ``history`` friction, a viscous term added to
        the tangential spring. Zero: the paper gives none, and with table S1's G_n in its place
        the damping alone reaches mu F_n at ~6 cm/s of slip (bed overlaps), a rate scale of the
        kind the spring is there to remove (psi = 90 drag at 5 / 10 / 20 cm/s: 0.837 / 0.938 /
        1.125 N with it, 0.863 / 0.930 / 1.068 N without). Normal damping and sliding still
        dissipate (Silbert et al. 2001 also run without tangential damping).
      tangential_stiffness_ratio: K_t / (3/2 k) of the ``history`` friction: the tangential
        spring K_t delta^(1/2) as a fraction of the normal contact stiffness dF_n/d delta =
        (3/2) k delta^(1/2). 2/7 (Silbert et al. 2001, Phys. Rev. E 64, 051302) makes the
        tangential oscillation of two rolling spheres as fast as the normal one, so the time
        step of the normal contact suffices.
      skin: neighbour-list skin, m.
      wall_friction: Coulomb coefficient between grains and the container walls (the paper does
        not give one; we take mu_pp, the walls being lined with the same material).
      prep: {"lp": (mu, viscous), "cp": (mu, viscous)}: the particle friction and global viscous
        drag (1/s) used *only while a bed settles*, to reach the loosely (0.60) and closely
        (0.62) packed volume fractions (our stand-in for the paper's air fluidisation; see
        :mod:`sandfish.dem.bed`). Calibrated on 5,000-grain 3 mm beds.
    """

    grains: Grains
    dt: float
    tangential_damping: float
    spring_damping: float
    skin: float
    prep: dict
    tangential_stiffness_ratio: float = 2.0 / 7.0

    @property
    def name(self) -> str:
        return self.grains.name

    @property
    def wall_friction(self) -> float:
        return self.grains.mu_pp

    def particle_mass(self, diameter: float) -> float:
        """Mass (kg) of a grain of this diameter (m)."""
        return self.grains.density * math.pi / 6.0 * diameter**3


# Bed preparation (DemPreset.prep): calibrated on 5,000-grain 3 mm beds; the 6 mm plastic preset
# uses the same friction and drag (each preset gets its own copy of the dict).
PREP_CALIBRATION = {"lp": (1.0, 0.0), "cp": (0.15, 0.0)}

# name: (dt s, no_history G_t kg m^-1/2 s^-1, skin m); spring_damping 0 for both (see DemPreset)
_NUMERICS = {"glass-3mm": (2e-5, 250.0, 0.3e-3), "plastic-6mm": (7e-5, 100.0, 0.6e-3)}

PRESETS: dict[str, DemPreset] = {
    name: DemPreset(grains=GRAINS[name], dt=dt, tangential_damping=g_t, spring_damping=0.0,
                    skin=skin, prep=dict(PREP_CALIBRATION))
    for name, (dt, g_t, skin) in _NUMERICS.items()
}


def preset_names() -> tuple[str, ...]:
    return tuple(PRESETS)


def get_preset(preset: str | DemPreset) -> DemPreset:
    """Return a preset by name (or the preset itself); ValueError naming the choices otherwise."""
    if isinstance(preset, DemPreset):
        return preset
    try:
        return PRESETS[preset]
    except (KeyError, TypeError):
        raise ValueError(
            f"preset must be one of {', '.join(PRESETS)}, got {preset!r}") from None
