"""sandfish: sand-swimming of the sandfish lizard and a servo robot in granular media (MuJoCo).

Public API (see README.md): media and force laws, the resistive force theory, the models and
gaits, the granular force and the stable step, the swimming simulation. Subpackages:
``sandfish.envs`` (dm-control suite), ``sandfish.experiments`` (sweeps, figures),
``sandfish.dem`` (soft-sphere DEM), ``sandfish.native`` (MuJoCo plugin, compiled step).

Importing sandfish registers the native ``sandfish.granular`` MuJoCo plugin where its installed
library is usable (:func:`sandfish.native.load_for_mujoco`, silent); it never compiles (the
package build does, and ``python -m sandfish.native build``). Where the library is missing,
built for another mujoco or stale, the first use of the native path warns once, saying what to
run, and the Python granular force is used.
"""

from sandfish import native as _native
from sandfish.granular import GranularForce, SegmentForces
from sandfish.inertia_free import PlanarBody
from sandfish.media import (
    GRAINS,
    MEDIA,
    ForceFit,
    Grains,
    Medium,
    Rod,
    fit_force_law,
    get_medium,
    medium_from_table,
)
from sandfish.models import BodySpec, body_spec, build_model, model_xml
from sandfish.rft import (
    analytic_wave_efficiency,
    optimal_a_over_lambda,
    speed_per_cycle,
    wave_efficiency,
)
from sandfish.scenario import Scenario
from sandfish.stepper import ImplicitStepper, SimulationError
from sandfish.swim import SwimResult, simulate, simulate_inertia_free

_native.load_for_mujoco()

__version__ = "0.1.0"

__all__ = [
    "GRAINS",
    "MEDIA",
    "BodySpec",
    "ForceFit",
    "Grains",
    "GranularForce",
    "ImplicitStepper",
    "Medium",
    "PlanarBody",
    "Rod",
    "Scenario",
    "SegmentForces",
    "SimulationError",
    "SwimResult",
    "analytic_wave_efficiency",
    "body_spec",
    "build_model",
    "fit_force_law",
    "get_medium",
    "medium_from_table",
    "model_xml",
    "optimal_a_over_lambda",
    "simulate",
    "simulate_inertia_free",
    "speed_per_cycle",
    "wave_efficiency",
]
