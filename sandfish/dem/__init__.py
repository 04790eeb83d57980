"""Soft-sphere DEM validation mode: granular beds, rod drag, force tables that feed the RFT.

The paper's force laws (supplement eq. 20, table S3) come from a soft-sphere DEM (section 3,
eq. 3.6, table S1). This package rebuilds that DEM, drags the reference rod through prepared
beds, and refits eq. 20 so that an RFT :class:`sandfish.media.Medium` can be derived for any
grains from first principles.

Modules: the numba kernels ``neighbours`` (cell lists, half Verlet lists), ``contact`` (eq. 3.6
at one contact, :class:`~sandfish.dem.contact.ContactLaw`), ``forces`` (grain-grain and wall
forces), ``intruders`` (rod contacts; the boxes, wedges and cylinders of a coupled body),
``integrate`` (velocity Verlet, the step loop), ``energy`` (elastic energy, overlaps) and their
structures ``state``;
``engine`` (:class:`DemSystem`, :class:`Box`, :class:`Intruder`, checkpoints), ``presets``
(table S1 grains + DEM numerics), ``collide`` (table S1 restitution experiment), ``bed``
(pouring, volume fraction), ``rod_drag`` (drag protocol, CSV), ``fit`` (eq. 20 refit, Medium
JSON), ``plate_intrusion`` (a plate pushed down and dragged: zeta of 3D RFT), ``liggghts``
(decks for LIGGGHTS, read-back), ``reproduce`` (the DEM part of REPRODUCTION.md), ``coupled``
(a MuJoCo body swimming inside a bed, section 4.1: its segments as intruders, the exchange
loop, tiny/user/paper beds; imported on its own, it pulls in MuJoCo), ``swim_law`` and
``head_drag`` (what a swim's segment records say of the RFT's law and of the head's drag),
``swim_summary`` (the runs' summary file).
"""

import numba as _numba

# The parallel kernels' threading layer. Debian's liggghts pulls in TBB, which numba then picks
# by default; measured on a 27-grain system, one parallel step cost 790 us on 2 TBB threads
# against 8 us with OpenMP (2.9 us on one thread), and the workqueue layer 420 us even on one.
# Set before the first parallel launch; it applies to the whole process.
_numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]

from sandfish.dem.bed import Bed  # noqa: E402, bulk_volume_fraction, pour_bed, surface_height
from sandfish.dem.collide import CollisionResult, collide  # noqa: E402
from sandfish.dem.engine import Box, DemSystem, Intruder  # noqa: E402
from sandfish.dem.fit import fit_table, load_medium, save_medium  # noqa: E402
from sandfish.dem.presets import PRESETS, DemPreset, get_preset, preset_names  # noqa: E402
from sandfish.dem.rod_drag import (  # noqa: E402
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
