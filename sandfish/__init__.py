"""sandfish: sand-swimming of the sandfish lizard and a servo robot in granular media (MuJoCo).

Public API (see README.md): media and force laws, the resistive force theory.
"""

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
from sandfish.rft import (
    analytic_wave_efficiency,
    optimal_a_over_lambda,
    speed_per_cycle,
    wave_efficiency,
)

__version__ = "0.1.0"

__all__ = [
    "GRAINS",
    "MEDIA",
    "ForceFit",
    "Grains",
    "Medium",
    "Rod",
    "analytic_wave_efficiency",
    "fit_force_law",
    "get_medium",
    "medium_from_table",
    "optimal_a_over_lambda",
    "speed_per_cycle",
    "wave_efficiency",
]
