"""The notes a swimming command prints after its result (``sandfish swim``, ``sandfish dem
swim``): what the gait asks beyond the body's joints, and how often a servo sat at its torque
limit. A run beyond its servos completes, but swims another shape than the one commanded."""

from __future__ import annotations

import sys

__all__ = ["gait_notes", "print_gait_notes"]


def gait_notes(prog: str, scenario, servo_saturation: float) -> list[str]:
    """The note lines for a run of ``scenario`` (:class:`sandfish.scenario.Scenario`) whose
    servos sat at their torque limit in the fraction ``servo_saturation`` of its samples."""
    notes = [f"{prog}: note: the gait exceeds the {scenario.body}'s {what}"
             for what in scenario.limits_exceeded]
    if servo_saturation > 0:
        limit = scenario.spec.servo.torque_limit
        notes.append(f"{prog}: note: a servo sat at its {limit:.3g} N m torque limit in "
                     f"{servo_saturation * 100:.0f} % of the samples: the body swam another "
                     "shape than commanded")
    return notes


def print_gait_notes(prog: str, scenario, servo_saturation: float) -> None:
    """:func:`gait_notes` to standard error, a line each."""
    for line in gait_notes(prog, scenario, servo_saturation):
        print(line, file=sys.stderr)
