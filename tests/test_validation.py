"""The range checks every boundary uses (sandfish/validation.py)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sandfish.validation import check_in_range, check_positive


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
