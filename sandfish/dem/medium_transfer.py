"""A DEM swimmer's eta carried from the project's medium into table S3's, through the RFT.

Our DEM and the paper's share table S1's grain parameters, but not their rod drags: the law
fitted to the project's own DEM rods (:mod:`sandfish.dem.rod_drag`, ``docs/dem/user-*.json``)
is not table S3's, in magnitude (in 3 mm LP glass at the same depth the sides' F_perp at 90 deg
and the cap at psi 0 are about 0.6 of it) nor in its ratios, and eta depends on the ratios
nearly alone (:func:`rod_ratios`, per unit area: the flat head's cap and the sides' drag along
the body against the sides' push across it).

:func:`carried` reads a DEM swimmer's eta in another medium as the RFT twins of the same
scenario see the change from one medium to the other: ``eta * twin(to) / twin(from)``, a
first-order transfer that assumes our swimmer departs from its twin in table S3's medium as it
does in ours. It also carries each half of the change alone (the sides' law or the end cap's law
of ``to``, the other kept: :func:`with_law_of`), which says where a difference comes from.
It is a reading through the RFT, not a prediction: held out within our own DEM (README, "Our
swimmers read in table S3's medium") it followed the robot into 6 mm plastic with the grains'
friction doubled to 1-2 points, but under-read the sandfish's slowing in 3 mm glass with the
friction doubled, or with grains that do not turn, by 7-12 points.

Units: SI; stresses in Pa on the medium's reference rod at its reference depth.
"""

from __future__ import annotations

import math

from sandfish.media import ForceFit, Medium
from sandfish.scenario import Scenario

__all__ = ["rod_ratios", "with_law_of", "carried"]

_PARTS = ("side", "cap")


def rod_ratios(medium: Medium) -> dict:
    """Dimensionless stress ratios of ``medium``'s rod laws (the same at every depth, the laws
    being linear in it): ``cap_over_side_normal``, the end cap's normal stress moving straight
    ahead (psi = 0, a flat head's) over the sides' normal stress at psi = pi/2 (the push across
    the body); ``side_axial_over_normal``, the sides' axial stress at psi = 0 over the same;
    ``side_axial_over_normal_45``, the sides' axial stress over their normal stress at psi = 45
    deg, within the range of angles a swimming body's elements sweep."""
    cap_normal, _ = medium.cap_stresses(0.0)
    side_normal, _ = medium.side_stresses(math.pi / 2)
    _, side_axial = medium.side_stresses(0.0)
    normal_45, axial_45 = medium.side_stresses(math.pi / 4)
    return {"cap_over_side_normal": float(cap_normal / side_normal),
            "side_axial_over_normal": float(side_axial / side_normal),
            "side_axial_over_normal_45": float(axial_45 / normal_45)}


def _thrust_stress(medium: Medium) -> float:
    """The sides' normal stress (Pa) at psi = pi/2 on the medium's rod at its reference depth."""
    return float(medium.side_stresses(math.pi / 2)[0])


def with_law_of(base: Medium, donor: Medium, part: str) -> Medium:
    """``base`` with ``donor``'s law of one ``part`` ("side" or "cap") in place of its own,
    everything else ``base``'s. The donor's law keeps its ratio to the donor's own thrust (the
    sides' normal stress at psi = pi/2) and is put on ``base``'s: the part's shape and its
    weight against the sides change, not the medium's overall strength, which a swimmer's eta
    hardly sees (the rod's size and the reference depth are rescaled with it, the laws being
    linear in depth and in area)."""
    if part not in _PARTS:
        raise ValueError(f"part must be one of {', '.join(_PARTS)}, got {part!r}")
    area = "side_area" if part == "side" else "cap_area"
    # stresses per unit depth: the donor's law in units of its thrust, times the base's
    k = (_thrust_stress(base) / _thrust_stress(donor)
         * getattr(base.rod, area) / getattr(donor.rod, area))
    fit = getattr(donor, part)
    scaled = ForceFit(fit.c_s * k, fit.c_f * k, fit.c_l * k, fit.gamma)
    return base.with_fits(**{part: scaled}, name=f"{base.name} with the {part} law of "
                                                f"{donor.name}")


def carried(scenario: Scenario, eta: float, source: Medium, to: Medium,
            head_drag: float | None = None) -> dict:
    """A DEM swimmer's ``eta`` in medium ``source`` carried into medium ``to`` through the RFT
    twins of ``scenario`` (:func:`sandfish.swim.simulate`, at the scenario's depth; with
    ``head_drag`` in place of the scenario's where given). Returns floats: ``twin_source`` and
    ``twin_to`` (the twins' etas), ``eta`` (the carried eta, ``eta * twin_to / twin_source``),
    ``sides_only`` and ``cap_only`` (carried with only that part's law of ``to``)."""
    from sandfish.swim import simulate

    if isinstance(eta, bool) or not (isinstance(eta, (int, float)) and math.isfinite(eta)):
        raise ValueError(f"eta must be a finite number, got {eta!r}")
    sc = scenario if head_drag is None else scenario.replace(head_drag=head_drag)

    def twin(medium: Medium) -> float:
        return float(simulate(sc.replace(medium=medium)).eta)

    twin_source = twin(source)
    if not twin_source > 0.0:
        raise ValueError(f"the RFT twin in {source.name} does not swim forward (eta "
                         f"{twin_source!r}): there is nothing to carry")
    scale = float(eta) / twin_source
    return {"twin_source": twin_source, "twin_to": (twin_to := twin(to)),
            "eta": scale * twin_to,
            "sides_only": scale * twin(with_law_of(source, to, "side")),
            "cap_only": scale * twin(with_law_of(source, to, "cap"))}
