"""Units: railval's table, and units compared with what an FMU declares."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from railval.case.check import _unit_problem
from railval.errors import InputError
from railval.units import factor, si_form

# an FMU's <UnitDefinitions>: name -> (SI base unit exponents, factor)
DEFINITIONS = {
    "kiloNewton": ({"kg": 1, "m": 1, "s": -2}, 1000.0),
    "Newton": ({"kg": 1, "m": 1, "s": -2}, 1.0),
    "gee": ({"m": 1, "s": -2}, 9.80665),
    "amp": ({"A": 1}, 1.0),
}


def fmu(**_: object) -> SimpleNamespace:
    return SimpleNamespace(unit_definitions=DEFINITIONS)


def var(unit: str | None) -> SimpleNamespace:
    return SimpleNamespace(unit=unit)


def test_si_forms_of_table_and_fmu_units() -> None:
    assert si_form("kN", {}) == ((1, 1, -2, 0, 0, 0, 0, 0), 1e3)
    assert si_form("kiloNewton", DEFINITIONS) == ((1, 1, -2, 0, 0, 0, 0, 0), 1e3)
    assert si_form("m/s/s", {}) == si_form("m/s2", {})
    assert si_form("furlong", {}) is None
    assert factor("kN", "N") == 1e3
    with pytest.raises(InputError, match="cannot convert"):
        factor("kN", "m")


@pytest.mark.parametrize(
    ("expected", "declared", "problem"),
    [
        ("N", ["N"], None),
        ("N", ["Newton"], None),  # the FMU's own name for the same unit
        ("kN", ["kiloNewton"], None),
        ("kN", ["N"], "unit mismatch: case.toml says 'kN' but the FMU declares 'N'"),
        ("N", ["kiloNewton"], "1000 kg m s-2 (force) against 1 kg m s-2 (force)"),
        ("m/s2", ["gee"], "unit mismatch"),  # same dimension, factor 9.81
        ("1", ["N", "N"], None),  # Y / Q: a ratio
        ("1", ["N", "kiloNewton"], "unit mismatch"),  # N / kN is 0.001
        ("m/s2", ["amp"], "unit mismatch"),
        ("N", [None], None),  # no declared unit: nothing to compare
        ("N", ["furlong"], "cannot compare units"),
    ],
)
def test_case_units_against_the_fmu(
    expected: str, declared: list[str | None], problem: str | None
) -> None:
    found = _unit_problem("signal S", "Y", expected, [var(u) for u in declared], fmu())
    if problem is None:
        assert found == []
    else:
        assert len(found) == 1 and problem in found[0], found
