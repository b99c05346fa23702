"""wdtgen.validate: one message shape for every configuration check."""

from __future__ import annotations

import numpy as np
import pytest

from wdtgen.errors import ConfigError
from wdtgen.validate import (
    check_bool,
    check_choice,
    check_int,
    check_number,
    parse_floats,
    parse_points,
)


def test_values_come_back_in_their_canonical_type():
    assert check_int("a", np.int64(3), 0, 5) == 3 and type(check_int("a", np.int64(3))) is int
    assert check_number("b", 2, 0, 5, "m") == 2.0
    assert check_bool("c", False) is False and check_choice("d", "x", ("x", "y")) == "x"
    assert parse_floats("e", [1, "2.5"], 2) == (1.0, 2.5)
    assert parse_points("f", [[1, 2, 3]]) == ((1.0, 2.0, 3.0),)


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda: check_int("store.n_path", 0, 1, 1000),
            "store.n_path must be an integer in 1..1000, got 0",
        ),
        (lambda: check_int("seed", True, 0), "seed must be an integer >= 0, got True"),
        (lambda: check_int("h", 2.5, 0, 64), "h must be an integer in 0..64, got 2.5"),
        (
            lambda: check_number("x.h_m", 0.0, 0, 20, "m", lo_open=True, hi_open=True),
            r"x.h_m must be in \(0, 20\) m, got 0.0",
        ),
        (
            lambda: check_number("x.f", float("nan"), 0, 1, "Hz"),
            r"x.f must be a finite number \[Hz\], got nan",
        ),
        (lambda: check_number("x.f", "3", 0, 1), "x.f must be a finite number, got '3'"),
        (
            lambda: check_number("c.hz", 5e12, 1e8, 1e12, "Hz", default=28e9),
            "within 1e\\+08..1e\\+12 Hz, got 5000000000000.0; the default is 2.8e\\+10 Hz",
        ),
        (lambda: check_number("w", -1, 0), "w must be >= 0, got -1"),
        (lambda: check_bool("t.strict", 1), "t.strict must be true or false, got 1"),
        (
            lambda: check_choice("t.mode", "x", ("auto", "explicit")),
            "t.mode must be one of auto, explicit, got 'x'",
        ),
        (lambda: parse_floats("s", [1], 2, "m"), r"s must be 2 finite numbers \[m\], got \[1\]"),
        (lambda: parse_points("p", [[1, 2]]), r"p must be sequences of 3 numbers \[m\]"),
    ],
)
def test_messages_say_what_was_expected_and_what_came(call, message):
    with pytest.raises(ConfigError, match=message):
        call()
