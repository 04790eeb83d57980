"""Parameter specifications of sweep points: :class:`sandfish.validation.Param`.

A :class:`Param` normalises one value (``check(key, value)``) or raises ValueError naming the
config key, the value and the allowed range, so that a sweep is rejected before any work starts.
The swimming kinds take theirs from :data:`sandfish.scenario.FIELDS` (one set of bounds).
"""

from sandfish.validation import Param

__all__ = ["Param"]
