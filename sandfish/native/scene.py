"""MJCF that carries the granular force: the ``sandfish.granular`` plugin with a medium.

:func:`plugin_attributes` turns a :class:`~sandfish.media.Medium` (and bed surface, speed
regularisation, head drag) into the plugin's ``config`` attributes (SI values as text, the
units in plugins/granular/README.md); :func:`add_plugin` inserts the ``<extension>`` block into
MJCF text; :func:`granular_model` compiles a body (:mod:`sandfish.models`) with it.
"""

from __future__ import annotations

import math
import numbers
import xml.etree.ElementTree as ET

import mujoco

from sandfish import models
from sandfish.granular import DEFAULT_V_EPS, V_EPS_MIN
from sandfish.granular.facets import RESOLUTION_MIN
from sandfish.granular.force import DEFAULT_GROUP, check_group
from sandfish.granular.rft3d_force import RESOLUTION_MAX, STICK_MAX
from sandfish.media import Medium, get_medium
from sandfish.native.loader import PLUGIN_NAME, library
from sandfish.validation import check_in_range, check_surface

__all__ = ["INSTANCE_NAME", "LAWS", "plugin_attributes", "add_plugin", "granular_xml",
           "granular_model"]

INSTANCE_NAME = "granular"
#: The plugin's laws (attribute ``law``): the rod law on box chains, or per-facet 3D RFT.
LAWS = ("rod", "rft3d")


def _num(x: float) -> str:
    return repr(float(x))


def _rft3d_attributes(medium: Medium, zeta, stick, resolution) -> dict[str, str]:
    if zeta is None:
        from sandfish.rft3d_media import fitted_zeta

        zeta = fitted_zeta(medium)
    attrs = {"law": "rft3d"}
    attrs["zeta"] = _num(check_in_range("zeta", zeta, 0.0, math.inf, lo_open=True,
                                        unit="N/m^3"))
    if stick is not None:
        attrs["stick"] = _num(check_in_range("stick", stick, 0.0, STICK_MAX, unit="m"))
    if resolution is not None:
        lo, hi = RESOLUTION_MIN, RESOLUTION_MAX  # the plugin's range too (README)
        if (isinstance(resolution, bool) or not isinstance(resolution, numbers.Integral)
                or not lo <= int(resolution) <= hi):
            raise ValueError(f"resolution must be an integer in [{lo}, {hi}], got "
                             f"{resolution!r}")
        attrs["resolution"] = str(int(resolution))
    return attrs


def plugin_attributes(medium: Medium | str, z_surface: float, v_eps: float = DEFAULT_V_EPS,
                      head_drag: float | None = None, group: int = DEFAULT_GROUP, *,
                      law: str = "rod", zeta: float | None = None, stick: float | None = None,
                      resolution: int | None = None) -> dict[str, str]:
    """The plugin's config attributes for ``medium`` (preset name or Medium), as text.

    With ``law="rod"`` (default) the medium's rod-law attributes; with ``law="rft3d"`` only
    the attributes that law reads: ``law``, ``zeta`` (given, or the medium's), ``z_surface``,
    ``v_eps``, ``group`` and those of ``stick``, ``resolution`` that are given (the plugin's
    defaults otherwise).

    Args:
      medium: the granular medium (eq. 20 fits of side and cap, rod areas, reference depth).
      z_surface: world z of the bed's free surface, m (finite).
      v_eps: speed regularisation, m/s (>= sandfish.granular.V_EPS_MIN = 1e-6).
      head_drag: cap-law factor of leading faces in [0, 10] (above 1: a head stressed more
        than a flat one, e.g. the paper's 1.5 x in a dive); None leaves it to the model's
        ``sandfish_head_drag`` numeric (or 1).
      group: MuJoCo geom group (integer in [0, 5]) whose box geoms get the force (rft3d: its
        geoms of any supported type); default the exported models' segment group
        (sandfish.granular.DEFAULT_GROUP = 2).
      law: "rod" or "rft3d" (keyword only, as the rest).
      zeta: rft3d medium scale, N/m^3 (finite, > 0); None: the medium's, the 3D law fitted
        to its rod drags (sandfish.rft3d_media.fitted_zeta).
      stick: rft3d largest anchor offset, m, in [0, 0.01] (0: no static part); None: default.
      resolution: rft3d facets per geom, an integer in [2, 64]; None: default.
    Raises:
      ValueError: a non-finite z_surface, v_eps below 1e-6 m/s, head_drag outside [0, 10],
        group not an integer in [0, 5], law not one of LAWS, zeta, stick or resolution out of
        range, or zeta, stick, resolution given with law "rod", or head_drag with "rft3d".
    """
    med = get_medium(medium)
    if law not in LAWS:
        raise ValueError(f"law must be one of {', '.join(LAWS)}, got {law!r}")
    z = check_surface(z_surface)
    v = float(check_in_range("v_eps", v_eps, V_EPS_MIN, math.inf, unit="m/s"))
    group = check_group(group)
    if law == "rft3d":
        # Ref: sandfish.granular.rft3d_force.V_EPS_MAX
        v = float(check_in_range("v_eps", v_eps, V_EPS_MIN, 10.0, unit="m/s"))
        if head_drag is not None:
            raise ValueError(f"head_drag is a rod-law attribute; law 'rft3d' takes none, got "
                             f"{head_drag!r}")
        attrs = _rft3d_attributes(med, zeta, stick, resolution)
        attrs.update(z_surface=_num(z), v_eps=_num(v), group=str(group))
        return attrs
    for name, value in (("zeta", zeta), ("stick", stick), ("resolution", resolution)):
        if value is not None:
            raise ValueError(f"{name} is an rft3d attribute; law 'rod' takes none, got "
                             f"{value!r}")
    attrs = {}
    for prefix, fit in (("side", med.side), ("cap", med.cap)):
        for key, val in zip(("cs", "cf", "cl", "gamma"), fit.as_tuple(), strict=True):
            attrs[f"{prefix}_{key}"] = _num(val)
    attrs.update(side_area=_num(med.rod.side_area), cap_area=_num(med.rod.cap_area),
                 reference_depth=_num(med.reference_depth), z_surface=_num(z), v_eps=_num(v),
                 rate_linear=_num(med.rate.linear), rate_quadratic=_num(med.rate.quadratic),
                 group=str(group))
    if head_drag is not None:
        h = float(head_drag)
        if not (math.isfinite(h) and 0.0 <= h <= 10.0):
            raise ValueError(f"head_drag must lie in [0, 10] (1 = flat head), got {head_drag!r}")
        attrs["head_drag"] = _num(h)
    return attrs


def add_plugin(xml: str, attributes: dict[str, str], timestep: float | None = None) -> str:
    """MJCF text ``xml`` with a ``sandfish.granular`` instance configured by ``attributes``.

    ``timestep`` (s), if given, replaces ``<option timestep>``. Raises ValueError if ``xml``
    already has a sandfish.granular plugin.
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as err:
        raise ValueError(f"xml must be MJCF text: {err}") from None
    for p in root.iter("plugin"):
        if p.get("plugin") == PLUGIN_NAME:
            raise ValueError(f"the MJCF already carries a {PLUGIN_NAME} plugin")
    ext = root.find("extension")
    if ext is None:
        ext = ET.Element("extension")
        after = [i for i, c in enumerate(root) if c.tag in ("compiler", "option", "include")]
        root.insert(after[-1] + 1 if after else 0, ext)
    plugin = ET.SubElement(ext, "plugin", {"plugin": PLUGIN_NAME})
    inst = ET.SubElement(plugin, "instance", {"name": INSTANCE_NAME})
    for key, value in attributes.items():
        ET.SubElement(inst, "config", {"key": key, "value": str(value)})
    if timestep is not None:
        opt = root.find("option")
        if opt is None:
            opt = ET.Element("option")
            root.insert(1, opt)
        opt.set("timestep", _num(timestep))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def granular_xml(body: str = "sandfish", medium: Medium | str = "glass-3mm-lp",
                 z_surface: float | None = None, v_eps: float = DEFAULT_V_EPS,
                 head_drag: float | None = None, *, law: str = "rod",
                 zeta: float | None = None, stick: float | None = None,
                 resolution: int | None = None, **build_kw) -> str:
    """MJCF of ``body`` (``sandfish.models.model_xml`` arguments in ``build_kw``) with the plugin.

    ``z_surface`` defaults to the medium's reference depth (the body's mid-plane is z = 0);
    ``law``, ``zeta``, ``stick``, ``resolution`` as in :func:`plugin_attributes`.
    """
    med = get_medium(medium)
    z = med.reference_depth if z_surface is None else z_surface
    return add_plugin(models.model_xml(body, **build_kw),
                      plugin_attributes(med, z, v_eps, head_drag, law=law, zeta=zeta,
                                        stick=stick, resolution=resolution))


def granular_model(body: str = "sandfish", medium: Medium | str = "glass-3mm-lp",
                   z_surface: float | None = None, v_eps: float = DEFAULT_V_EPS,
                   head_drag: float | None = None, *, law: str = "rod",
                   zeta: float | None = None, stick: float | None = None,
                   resolution: int | None = None, **build_kw) -> mujoco.MjModel:
    """Compiled :func:`granular_xml` (loads the native plugin first).

    Raises:
      NativeUnavailable: the plugin cannot be built or loaded here.
    """
    library()
    return mujoco.MjModel.from_xml_string(
        granular_xml(body, medium, z_surface, v_eps, head_drag, law=law, zeta=zeta,
                     stick=stick, resolution=resolution, **build_kw))
