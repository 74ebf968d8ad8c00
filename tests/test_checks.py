"""The input checks: what each accepts, and the one message form of what it refuses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gatherzoo.utils.checks import fail, integer, integer_pair, is_integer, number, one_of


class OwnError(ValueError):
    pass


def test_integer_accepts_ints_in_range_and_numpy_ints():
    assert integer("n", 3, low=1) == 3
    assert integer("n", np.int64(4), low=0, high=4) == 4
    assert isinstance(integer("n", np.int32(2)), int)
    assert integer("n", None, optional=True) is None


@pytest.mark.parametrize(
    ("value", "kwargs", "message"),
    [
        (True, {"low": 1}, "n True: expected an integer >= 1"),
        (1.0, {}, "n 1.0: expected an integer"),
        ("3", {"low": 0}, "n '3': expected an integer >= 0"),
        (5, {"low": 0, "high": 3}, "n 5: expected an integer in [0, 3]"),
        (9, {"high": 8}, "n 9: expected an integer <= 8"),
        (0, {"low": 1, "optional": True}, "n 0: expected None or an integer >= 1"),
        (None, {"low": 1}, "n None: expected an integer >= 1"),
    ],
)
def test_integer_refuses_with_the_field_the_value_and_what_was_expected(value, kwargs, message):
    with pytest.raises(ValueError) as err:
        integer("n", value, **kwargs)
    assert str(err.value) == message


def test_number_accepts_reals_and_returns_floats():
    assert number("t", 2) == 2.0 and isinstance(number("t", 2), float)
    assert number("t", np.float32(0.5), positive=True) == 0.5
    assert number("t", math.inf, finite=False, low=0) == math.inf
    assert number("t", None, optional=True) is None


@pytest.mark.parametrize(
    ("value", "kwargs", "message"),
    [
        (math.nan, {}, "t nan: expected a finite number"),
        (math.inf, {"low": 0}, "t inf: expected a finite number >= 0"),
        (0, {"positive": True}, "t 0: expected a finite number > 0"),
        (-1.0, {"low": 0, "finite": False}, "t -1.0: expected a number >= 0"),
        (False, {}, "t False: expected a finite number"),
        (2.5, {"low": 0, "high": 1}, "t 2.5: expected a finite number in [0, 1]"),
    ],
)
def test_number_refuses_with_the_one_message_form(value, kwargs, message):
    with pytest.raises(ValueError) as err:
        number("t", value, **kwargs)
    assert str(err.value) == message


def test_one_of_lists_the_choices_in_order_and_takes_unhashable_values():
    assert one_of("mode", "b", ("a", "b")) == "b"
    with pytest.raises(ValueError, match=r"^mode 'z': expected one of \['a', 'b'\]$"):
        one_of("mode", "z", ("a", "b"))
    with pytest.raises(ValueError, match="expected one of"):
        one_of("mode", ["a"], {"a", "b"})


def test_the_caller_names_its_error_class():
    with pytest.raises(OwnError, match=r"^x 1: expected something$"):
        fail("x", 1, "something", OwnError)
    with pytest.raises(OwnError):
        integer("x", -1, low=0, error=OwnError)
    with pytest.raises(OwnError):
        one_of("x", 3, (1, 2), error=OwnError)


def test_is_integer_counts_numpy_ints_and_never_a_bool():
    assert is_integer(3) and is_integer(np.int8(-1))
    assert not any(is_integer(v) for v in (True, np.bool_(True), 3.0, "3", None))


def test_integer_pair_gives_two_ints_or_none():
    assert integer_pair((np.int64(2), 3)) == (2, 3)
    assert integer_pair(np.array([4, 5])) == (4, 5)
    assert all(integer_pair(v) is None for v in ((1,), (1, 2, 3), (1, 2.0), (True, 1), 7, "12"))


def test_an_empty_field_leaves_the_naming_to_the_caller():
    with pytest.raises(ValueError, match=r"^'0': expected an integer >= 1$"):
        fail("", "0", "an integer >= 1")
