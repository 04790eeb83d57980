"""The environments' MJCF: a body's model file and its scene in a granular bed.

Built from the body's :class:`~sandfish.models.spec.BodySpec` by :mod:`sandfish.models.mjcf`
and edited for the environments: a top-view camera ``track`` that follows the body's centre of
mass, a checker-textured semi-transparent bed long enough for a few body lengths of swimming,
``nuserdata`` slots for the controller state, and optionally the ``sandfish.granular`` engine
plugin. The hinges keep the model's range: the implicit step holds them with MuJoCo's limit
constraint (:mod:`sandfish.stepper`).

Frames and units: world frame, z up, SI (m). The bed's free surface is the plane ``z = depth``
above the body's mid-plane ``z = 0``.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

from sandfish import native
from sandfish.models.mjcf import model_filename, spec_model_xml, spec_scene_xml
from sandfish.models.spec import BodySpec

__all__ = ["scene_and_assets"]


def scene_and_assets(spec: BodySpec, depth: float, nuserdata: int,
                     plugin: dict | None = None) -> tuple[str, dict]:
    """The environment's MJCF: the body's model file and its scene with the bed at ``depth``.

    The scene (:func:`sandfish.models.mjcf.spec_scene_xml`) gets a top-view camera ``track``
    at ``depth + 1.6`` body lengths above the mid-plane that follows the body's centre of mass,
    a visual bed at least 12 body lengths long (x), and ``nuserdata`` slots of ``data.userdata``
    for the controller state. The model's hinges keep their range (limit constraints), and the
    servo ``ctrlrange`` bounds the joint targets.

    Args:
      spec: the body. depth: depth of the body's mid-plane below the bed's free surface, m.
      nuserdata: size of ``data.userdata``.
      plugin: the ``sandfish.granular`` plugin's attributes to add to the model file
        (:func:`sandfish.native.plugin_attributes`), or None for none.
    Returns:
      ``(scene_xml, assets)``: the scene, and ``{model_filename: model_xml_bytes}`` that it
      includes.
    """
    bed = (max(spec.bed_size[0], 12.0 * spec.length), spec.bed_size[1], spec.bed_size[2])
    spec = dataclasses.replace(spec, burial_depth=depth, bed_size=bed)
    name = model_filename(spec)
    root = ET.fromstring(spec_scene_xml(spec, name))
    size = ET.Element("size", {"nuserdata": str(nuserdata)})
    root.insert(1, size)
    # a checker texture on the semi-transparent bed, so that the tracking view shows progress
    asset = ET.Element("asset")
    ET.SubElement(asset, "texture", {"name": "sand", "type": "2d", "builtin": "checker",
                                     "rgb1": "0.86 0.76 0.55", "rgb2": "0.70 0.60 0.42",
                                     "width": "64", "height": "64"})
    tile = 0.25 * spec.length  # m per checker square pair
    ET.SubElement(asset, "material", {"name": "sand", "texture": "sand", "texuniform": "true",
                                      "texrepeat": f"{1.0 / tile:.6g} {1.0 / tile:.6g}",
                                      "rgba": "1 1 1 0.3"})
    root.insert(2, asset)
    world = root.find("worldbody")
    for geom in world.iter("geom"):
        if geom.get("name") == "bed":
            geom.attrib.pop("rgba", None)
            geom.set("material", "sand")
    height = depth + 1.6 * spec.length
    ET.SubElement(world, "camera", {"name": "track", "mode": "trackcom",
                                    "pos": f"0 0 {height:.6g}", "xyaxes": "1 0 0 0 1 0"})
    body_xml = spec_model_xml(spec)
    if plugin is not None:
        body_xml = native.add_plugin(body_xml, plugin)
    return ET.tostring(root, encoding="unicode"), {name: body_xml.encode()}
