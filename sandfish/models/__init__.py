"""MuJoCo models of the sandfish (section 4.1) and the servo robot (section 4.2).

``body_spec`` describes a body in SI; ``model_xml`` / ``build_model`` write and compile its MJCF;
``scene_xml`` / ``build_scene`` add the visual granular bed; ``export_models`` writes the
Menagerie-style folders under ``models/``. See ``docs/architecture.md`` ("Model contract").
"""

from sandfish.models.bodies import BODIES, body_parameters, body_spec
from sandfish.models.mjcf import (
    HEAD_DRAG_NUMERIC,
    SURFACE_NUMERIC,
    build_model,
    build_scene,
    model_filename,
    model_xml,
    scene_xml,
)
from sandfish.models.sandfish import tapered_width
from sandfish.models.spec import BodySpec, ServoSpec

__all__ = [
    "BODIES",
    "BodySpec",
    "ServoSpec",
    "HEAD_DRAG_NUMERIC",
    "SURFACE_NUMERIC",
    "body_parameters",
    "body_spec",
    "build_model",
    "build_scene",
    "model_filename",
    "model_xml",
    "scene_xml",
    "tapered_width",
]
