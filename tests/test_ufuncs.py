"""The physics formulas are ufuncs built on first use, the same as numba.vectorize's."""

from __future__ import annotations

import pickle
import subprocess
import sys
import threading

import numba
import numpy as np
import pytest

from suav_sitl import dynamics, energy, solar
from suav_sitl.ufuncs import LazyUfunc, physics_ufunc

PHYSICS_MODULES = (dynamics, energy, solar)


def physics_ufuncs() -> list[tuple[str, LazyUfunc]]:
    return [
        (f"{module.__name__}.{name}", value)
        for module in PHYSICS_MODULES
        for name, value in vars(module).items()
        if isinstance(value, LazyUfunc)
    ]


def run_python(code: str) -> str:
    """What a fresh interpreter prints running ``code``."""
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return out.stdout.strip()


def test_the_physics_formulas_are_lazy_ufuncs():
    names = {name.rsplit(".", 1)[1] for name, _ in physics_ufuncs()}
    assert {"turn_rate", "clamp_bank", "shaft_power", "beam_on_wing", "wrap_angle"} <= names
    assert len(names) == 13


def test_importing_the_physics_builds_no_ufunc_loop():
    code = (
        "from suav_sitl import dynamics, energy, solar\n"
        "from suav_sitl.ufuncs import LazyUfunc\n"
        "built = [n for m in (dynamics, energy, solar) for n, v in vars(m).items()\n"
        "         if isinstance(v, LazyUfunc) and v.built]\n"
        "print(len(built))\n"
    )
    assert run_python(code) == "0"


@pytest.mark.parametrize("name, lazy", physics_ufuncs(), ids=lambda v: str(v))
def test_same_numbers_as_numba_vectorize(name, lazy):
    signature = "float64(" + ", ".join(["float64"] * lazy.nin) + ")"
    eager = numba.vectorize([signature])(lazy._dispatcher.py_func)
    rng = np.random.default_rng(7)
    args = [rng.uniform(-1.5, 1.5, 64) for _ in range(lazy.nin)]
    assert np.array_equal(lazy(*args), eager(*args), equal_nan=True)
    assert lazy.types == eager.types == ["d" * lazy.nin + "->d"]


def fresh_product() -> LazyUfunc:
    @physics_ufunc("float64(float64, float64)", cache=False)
    def product(a, b):
        """a b."""
        return a * b

    return product


def test_built_on_first_call_then_frozen():
    product = fresh_product()
    assert not product.built
    assert product(3.0, 2.0) == 6.0
    assert product.built and product.types == ["dd->d"]
    assert product.__name__ == "product" and product.__doc__ == "a b."


def test_integers_are_cast_to_the_declared_signature():
    product = fresh_product()
    result = product(np.arange(3), 2)
    assert result.dtype == np.float64
    assert np.array_equal(result, [0.0, 2.0, 4.0])
    assert product.types == ["dd->d"]  # no int64 loop was made
    with pytest.raises(TypeError):
        product("a", 1)


def test_compiled_callers_use_the_declared_loop():
    product = fresh_product()

    @numba.njit
    def plus_one(x, y):
        return product(x, y) + 1.0

    assert plus_one(2, 3) == 7.0  # ints cast to float64, as numba.vectorize's
    assert plus_one(2.5, 3.0) == 8.5
    assert product.types == ["dd->d"]


def test_pickled_by_reference():
    assert pickle.loads(pickle.dumps(dynamics.turn_rate)) is dynamics.turn_rate


def test_the_vehicle_builds_its_formulas_before_its_first_step():
    code = (
        "from suav_sitl import dynamics\n"
        "from suav_sitl.scenario import default_scenario\n"
        "from suav_sitl.sitl.vehicle import Vehicle\n"
        "Vehicle(default_scenario())\n"
        "names = ('clamp_bank', 'wrap_angle', 'turn_rate', 'bank_for_turn_rate', 'turn_radius')\n"
        "print(all(getattr(dynamics, n).built for n in names))\n"
    )
    assert run_python(code) == "True"


def test_the_first_calls_from_two_threads_at_once_both_succeed():
    for _ in range(3):  # the race it guards against lost every time in 5 of 5 trials
        product = fresh_product()
        barrier = threading.Barrier(2)
        results, errors = [], []

        def call(product=product, barrier=barrier, results=results, errors=errors):
            barrier.wait()
            try:
                results.append(product(np.arange(3.0), 2.0))
            except Exception as error:  # noqa: BLE001 - the test reports it
                errors.append(error)

        threads = [threading.Thread(target=call) for _ in range(2)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert errors == []
        assert all(np.array_equal(r, [0.0, 2.0, 4.0]) for r in results) and len(results) == 2


@pytest.mark.parametrize(
    "method, args, expected",
    [
        ("reduce", (np.array([1.0, 2.0, 3.0]),), 6.0),
        ("accumulate", (np.array([1.0, 2.0, 3.0]),), [1.0, 2.0, 6.0]),
        ("outer", (np.array([1.0, 2.0]), np.array([3.0, 4.0])), [[3.0, 4.0], [6.0, 8.0]]),
    ],
)
def test_ufunc_methods_work_before_the_first_call(method, args, expected):
    product = fresh_product()
    assert np.array_equal(getattr(product, method)(*args), expected)
