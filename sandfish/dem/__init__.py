"""Soft-sphere DEM validation mode: granular beds, rod drag, force tables that feed the RFT.

The paper's force laws (supplement eq. 20, table S3) come from a soft-sphere DEM (section 3,
eq. 3.6, table S1). This package rebuilds that DEM, drags the reference rod through prepared
beds, and refits eq. 20 so that an RFT :class:`sandfish.media.Medium` can be derived for any
grains from first principles.
"""

from sandfish.dem.collide import CollisionResult, collide
from sandfish.dem.engine import Box, DemSystem, Intruder
from sandfish.dem.presets import PRESETS, DemPreset, get_preset, preset_names

__all__ = ["Box", "DemSystem", "Intruder", "DemPreset", "PRESETS", "get_preset",
           "preset_names", "CollisionResult", "collide"]
