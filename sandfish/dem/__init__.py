"""Soft-sphere DEM validation mode: granular beds, rod drag, force tables that feed the RFT.

The paper's force laws (supplement eq. 20, table S3) come from a soft-sphere DEM (section 3,
eq. 3.6, table S1). This package rebuilds that DEM, drags the reference rod through prepared
beds, and refits eq. 20 so that an RFT :class:`sandfish.media.Medium` can be derived for any
grains from first principles.

Modules: ``kernels`` (numba: neighbour lists, contact forces, integration), ``engine``
(:class:`DemSystem`, :class:`Box`, :class:`Intruder`, checkpoints), ``presets`` (table S1 grains
+ DEM numerics), ``collide`` (table S1 restitution experiment), ``bed`` (pouring, volume
fraction), ``rod_drag`` (drag protocol, CSV), ``fit`` (eq. 20 refit, Medium JSON), ``liggghts``
(decks for LIGGGHTS, read-back).
"""

from sandfish.dem.bed import Bed, bulk_volume_fraction, pour_bed, surface_height
from sandfish.dem.collide import CollisionResult, collide
from sandfish.dem.engine import Box, DemSystem, Intruder
from sandfish.dem.fit import fit_table, load_medium, save_medium
from sandfish.dem.presets import PRESETS, DemPreset, get_preset, preset_names
from sandfish.dem.rod_drag import (
    MODES,
    DragConfig,
    DragResult,
    drag_once,
    prepare_bed,
    read_csv,
    rod_drag,
    write_csv,
)

__all__ = ["Box", "DemSystem", "Intruder", "DemPreset", "PRESETS", "get_preset",
           "preset_names", "CollisionResult", "collide", "Bed", "pour_bed",
           "bulk_volume_fraction", "surface_height", "DragConfig", "DragResult", "MODES",
           "drag_once", "prepare_bed", "rod_drag", "read_csv", "write_csv", "fit_table",
           "save_medium", "load_medium"]
