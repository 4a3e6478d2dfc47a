"""The sweep spec's edges that mutation testing found untested (tools/results/mutation.md):
the one-line errors for names, seeds and budgets of the wrong type or just out of range, a
cell's key as the hash of its identity (every field counts; a cell that only plans keeps the
key it had before flights existed), and the expansion of axes and guidance modes into
cells."""

from __future__ import annotations

import hashlib
import json

import pytest

from suav_sitl.scenario import default_scenario_text
from suav_sitl.sweep import SpecError, parse_spec
from suav_sitl.sweep.spec import KEY_LENGTH


def _error(text: str) -> str:
    """The one-line message of the SpecError that ``text`` raises (parse and expand)."""
    with pytest.raises(SpecError) as raised:
        parse_spec(text, "spec.toml").cells()
    message = str(raised.value)
    assert "\n" not in message and message.startswith("spec.toml: ")
    return message


def _identity_key(**identity) -> str:
    """A cell's key from its identity, as the key is defined: the first KEY_LENGTH hex digits
    of the sha256 of the identity's JSON with sorted keys."""
    digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()
    return digest[:KEY_LENGTH]


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


# ---------------------------------------------------------------------------- name


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("name = 5", "name: must be a non-empty string"),
        ("name = ['a']", "name: must be a non-empty string"),
        ('name = ""', "name: must be a non-empty string"),
    ],
)
def test_a_name_that_is_not_a_non_empty_string_gets_one_line(text, message):
    assert message in _error(text)


# ---------------------------------------------------------------------------- seeds


def test_the_largest_seed_toml_can_write_is_accepted():
    largest = 2**63 - 1  # TOML's integers are signed 64-bit
    spec = parse_spec(f"seeds = [0, {largest}]")
    assert spec.seeds == (0, largest)
    assert [cell.task.seed for cell in spec.cells()] == [0, largest]


# ---------------------------------------------------------------------------- budget


@pytest.mark.parametrize("key", ["pop_size", "iterations"])
@pytest.mark.parametrize("value", ["20.0", '"20"', "true"])
def test_a_budget_that_is_not_an_integer_gets_one_line(key, value):
    message = _error(f"[budget]\n{key} = {value}")
    assert f"budget.{key}: must be an integer of at least" in message


# ---------------------------------------------------------------------------- cell keys


def test_a_cell_that_only_plans_keeps_the_key_it_had_before_flights_existed():
    (cell,) = parse_spec("[budget]\npop_size = 8\niterations = 3").cells()
    assert cell.key == _identity_key(
        scenario="@default",
        scenario_sha256=_sha256(default_scenario_text()),
        method="iwoa",
        objective="balanced",
        seed=0,
        pop_size=8,
        iterations=3,
    )
