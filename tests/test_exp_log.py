"""The vectorisable exp and log: within 1 ulp of the correctly rounded result, IEEE special
values, and the same numbers in a vectorised loop as one call at a time."""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numba
import numpy as np
import pytest

from suav_sitl import exp_log


@numba.njit(error_model="numpy")
def exp_loop(values, out):
    for i in range(values.shape[0]):
        out[i] = exp_log.exp(values[i])


@numba.njit(error_model="numpy")
def log_loop(values, out):
    for i in range(values.shape[0]):
        out[i] = exp_log.log(values[i])


@numba.njit
def exp_one(value):
    return exp_log.exp(value)


@numba.njit
def log_one(value):
    return exp_log.log(value)


def over(loop, values) -> np.ndarray:
    values = np.ascontiguousarray(values, dtype=float)
    out = np.empty_like(values)
    loop(values, out)
    return out


def exact(function: str, value: float) -> Decimal:
    """exp or ln of a float to 40 digits (Decimal's are correctly rounded)."""
    with localcontext() as context:
        context.prec = 40
        return getattr(Decimal(value), function)()


def worst_ulps(results: np.ndarray, function: str, values: np.ndarray) -> float:
    """The largest error of ``results`` against ``function`` of ``values``, in ulps."""
    return max(ulps_off(r, exact(function, x)) for r, x in zip(results, values, strict=True))


def ulps_off(result: float, reference: Decimal) -> float:
    """|result - reference| in units of the last place of the rounded reference."""
    rounded = float(reference)
    return float(abs(Decimal(result) - reference) / Decimal(math.ulp(rounded)))


RNG = np.random.default_rng(2018)
EXP_SAMPLES = np.concatenate(
    [
        RNG.uniform(-1.0, 1.0, 400),
        RNG.uniform(-708.0, 709.7, 400),
        RNG.uniform(0.0, 60.0, 400),  # the flow's arguments: log(Gamma) / rho
        [0.0, 1e-300, -1e-300, 0.5 * math.log(2.0), -0.5 * math.log(2.0), 709.78, -708.39],
    ]
)
LOG_SAMPLES = np.concatenate(
    [
        RNG.uniform(0.7, 1.5, 400),  # about 1, where the relative error is hardest to hold
        10.0 ** RNG.uniform(-307.0, 308.0, 400),
        1.0 + RNG.uniform(1.0, 1e12, 400),  # Gamma of the flow
        [1.0, 2.0, math.sqrt(2.0), math.nextafter(1.0, 2.0), 1.7976931348623157e308],
    ]
)


def test_exp_is_within_one_ulp_of_the_correctly_rounded_value():
    assert worst_ulps(over(exp_loop, EXP_SAMPLES), "exp", EXP_SAMPLES) <= 1.0


def test_log_is_within_one_ulp_of_the_correctly_rounded_value():
    away_from_one = LOG_SAMPLES[LOG_SAMPLES != 1.0]  # log(1) = 0 has no ulp to count in
    assert worst_ulps(over(log_loop, away_from_one), "ln", away_from_one) <= 1.0
    assert over(log_loop, [1.0])[0] == 0.0


def test_log_of_subnormals_is_within_one_ulp():
    values = np.array([5e-324, 1e-320, 2.2e-310, 1.5e-308])
    assert worst_ulps(over(log_loop, values), "ln", values) <= 1.0


def test_exp_underflows_through_the_subnormals_as_the_c_library_does():
    values = np.array([-709.0, -720.0, -740.0, -745.0, -745.2, -800.0])
    assert np.allclose(over(exp_loop, values), np.exp(values), rtol=1e-12, atol=0.0)
    assert over(exp_loop, [-745.2])[0] == 0.0 and over(exp_loop, [-745.0])[0] > 0.0


@pytest.mark.parametrize(
    ("value", "expected"),
    [(math.inf, math.inf), (-math.inf, 0.0), (710.0, math.inf), (1e308, math.inf)],
)
def test_exp_special_values(value, expected):
    assert over(exp_loop, [value])[0] == expected


@pytest.mark.parametrize(
    ("value", "expected"),
    [(0.0, -math.inf), (-0.0, -math.inf), (math.inf, math.inf)],
)
def test_log_special_values(value, expected):
    assert over(log_loop, [value])[0] == expected


@pytest.mark.parametrize("value", [-1.0, -math.inf, -5e-324, math.nan])
def test_log_of_a_negative_number_or_nan_is_nan(value):
    assert math.isnan(over(log_loop, [value])[0])


def test_exp_of_nan_is_nan():
    assert math.isnan(over(exp_loop, [math.nan])[0])


def test_a_vectorised_loop_gives_the_numbers_of_one_call_at_a_time():
    values = RNG.uniform(0.0, 60.0, 1001)  # an odd length: the loop's scalar tail too
    one_by_one = [exp_one(v) for v in values]
    assert over(exp_loop, values).tolist() == one_by_one
    values = 1.0 + 10.0 ** RNG.uniform(-8.0, 12.0, 1001)
    assert over(log_loop, values).tolist() == [log_one(v) for v in values]


def test_the_results_mostly_agree_with_the_c_library_to_the_last_bit():
    values = RNG.uniform(0.0, 60.0, 20_000)
    same = np.mean(over(exp_loop, values) == np.exp(values))
    assert same > 0.8
    values = 1.0 + RNG.uniform(0.0, 1e9, 20_000)
    assert np.mean(over(log_loop, values) == np.log(values)) > 0.8
