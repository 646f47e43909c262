"""The shared parameter checks (vpcframe.validation) and the up-front checks of the
non-plugin config sections."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vpcframe.validation import (
    check_bool,
    check_choice,
    check_int,
    check_optional_int,
    check_real,
)


def test_check_int_bounds_are_inclusive_and_bools_and_floats_are_refused():
    assert check_int("a.k", 1, 1, 3) == 1 and check_int("a.k", 3, 1, 3) == 3
    got = check_int("a.k", np.int32(2), 1)
    assert got == 2 and type(got) is int
    for bad in (0, 4, True, 2.0, "2", None):
        with pytest.raises(ValueError, match=r"^a\.k must be an integer in \[1, 3\], got "):
            check_int("a.k", bad, 1, 3)
    with pytest.raises(ValueError, match=r"a\.k must be an integer >= 0, got -1"):
        check_int("a.k", -1, 0)
    with pytest.raises(ValueError, match=r"a\.k must be an integer <= 5, got 6"):
        check_int("a.k", 6, high=5)


def test_check_optional_int_allows_null_only():
    assert check_optional_int("a.n", None, 1) is None
    assert check_optional_int("a.n", 4, 1) == 4
    with pytest.raises(ValueError, match=r"a\.n must be null or an integer >= 1, got 0"):
        check_optional_int("a.n", 0, 1)


@pytest.mark.parametrize("value,low_open,high_open,ok", [
    (0.0, False, False, True), (0.0, True, False, False),
    (1.0, False, False, True), (1.0, False, True, False),
    (0.5, True, True, True),
])
def test_check_real_interval_ends(value, low_open, high_open, ok):
    if ok:
        assert check_real("x.v", value, 0.0, 1.0, low_open=low_open, high_open=high_open) == value
    else:
        with pytest.raises(ValueError, match=r"x\.v must be a finite number in [\[(]0, 1[\])]"):
            check_real("x.v", value, 0.0, 1.0, low_open=low_open, high_open=high_open)


def test_check_real_refuses_non_finite_and_bools_and_returns_float():
    assert type(check_real("x.v", 3, 0.0)) is float
    assert check_real("x.v", np.float32(2.5)) == 2.5
    for bad in (math.nan, math.inf, -math.inf, True, "1"):
        with pytest.raises(ValueError, match=r"x\.v must be a finite number"):
            check_real("x.v", bad)
    with pytest.raises(ValueError, match=r"x\.v must be a finite number > 0, got 0"):
        check_real("x.v", 0, 0.0, low_open=True)


def test_check_bool_and_check_choice():
    assert check_bool("x.b", False) is False
    with pytest.raises(ValueError, match=r"x\.b must be true or false, got 1"):
        check_bool("x.b", 1)
    assert check_choice("x.c", "b", ("a", "b")) == "b"
    with pytest.raises(ValueError, match=r"x\.c must be one of 'a', 'b', got 'z'"):
        check_choice("x.c", "z", ("a", "b"))
    with pytest.raises(ValueError, match=r"x\.c must be one of"):
        check_choice("x.c", ["a"], ("a", "b"))  # unhashable values give the same clear error
