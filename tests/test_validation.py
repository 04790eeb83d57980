"""The range checks every boundary uses (sandfish/validation.py)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sandfish.validation import Z_SURFACE_MAX, check_in_range, check_positive, check_surface


@given(st.floats(0.0, 1.0))
def test_a_number_in_range_comes_back_as_a_float(x):
    assert check_in_range("a_over_lambda", x, 0.0, 1.0).item() == x


@pytest.mark.parametrize("value", [True, False, np.bool_(True), np.array([True, False])])
def test_a_boolean_is_not_a_number(value):
    # numpy would read True as 1.0, inside most ranges
    with pytest.raises(ValueError, match="depth must be a real number, got"):
        check_in_range("depth", value, 0.0, 2.0)
    with pytest.raises(ValueError, match="depth must be a real number"):
        check_positive("depth", value)


def _outside(value) -> bool:
    """Whether ``value`` is not a number in (0, 1] as numpy reads it."""
    try:
        x = float(np.asarray(value).astype(float))
    except (TypeError, ValueError):
        return True
    return not 0.0 < x <= 1.0


@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.none(),
                 st.text(max_size=4)).filter(_outside))
def test_anything_outside_names_the_parameter(value):
    with pytest.raises(ValueError, match="^depth must "):
        check_in_range("depth", value, 0.0, 1.0, lo_open=True)


@given(st.floats(-Z_SURFACE_MAX, Z_SURFACE_MAX) | st.integers(-10, 10))
def test_a_surface_within_reach_comes_back_as_a_float(z):
    assert check_surface(z) == float(z) and isinstance(check_surface(z), float)


@pytest.mark.parametrize("z, match", [
    (Z_SURFACE_MAX * (1 + 1e-9), r"z_surface must lie in \[-10, 10\] m"),
    (-4.9e304, "z_surface must lie in"),  # its stress times an area overflowed to inf
    (float("nan"), "z_surface must be a finite height"), (float("inf"), "finite height"),
    (True, "finite height"), (np.bool_(False), "finite height"), ("0.05", "finite height"),
    (None, "finite height")])
def test_a_surface_out_of_reach_is_refused_by_name(z, match):
    with pytest.raises(ValueError, match=match):
        check_surface(z)
