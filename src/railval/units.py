"""Unit conversion for the units railval's quantities, signals and FMUs use.

A deliberately small table (forces, accelerations, lengths, angles, ratios): every
unit railval accepts is listed, so a typo is an error rather than a silent factor 1.
Each unit is a factor times a product of SI base units (the same form as an FMI
``<BaseUnit>``), so that a unit an FMU defines under its own name can be compared too.
"""

from __future__ import annotations

from collections.abc import Mapping

from railval.errors import InputError, unknown_name_message

BASE = ("kg", "m", "s", "rad")  # the SI base units railval's table uses
OTHER_BASE = ("A", "K", "mol", "cd")  # FMI base units no railval unit has

# unit -> (dimension name, SI exponents (kg, m, s, rad), factor to SI)
_UNITS: dict[str, tuple[str, tuple[int, ...], float]] = {
    "N": ("force", (1, 1, -2, 0), 1.0),
    "kN": ("force", (1, 1, -2, 0), 1e3),
    "MN": ("force", (1, 1, -2, 0), 1e6),
    "m/s2": ("acceleration", (0, 1, -2, 0), 1.0),
    "m/s/s": ("acceleration", (0, 1, -2, 0), 1.0),
    "m/s^2": ("acceleration", (0, 1, -2, 0), 1.0),
    "m s-2": ("acceleration", (0, 1, -2, 0), 1.0),
    "g": ("acceleration", (0, 1, -2, 0), 9.80665),
    "m": ("length", (0, 1, 0, 0), 1.0),
    "mm": ("length", (0, 1, 0, 0), 1e-3),
    "km": ("length", (0, 1, 0, 0), 1e3),
    "m/s": ("speed", (0, 1, -1, 0), 1.0),
    "km/h": ("speed", (0, 1, -1, 0), 1 / 3.6),
    "s": ("time", (0, 0, 1, 0), 1.0),
    "ms": ("time", (0, 0, 1, 0), 1e-3),
    "rad": ("angle", (0, 0, 0, 1), 1.0),
    "mrad": ("angle", (0, 0, 0, 1), 1e-3),
    "1/m": ("curvature", (0, -1, 0, 0), 1.0),
    "Hz": ("frequency", (0, 0, -1, 0), 1.0),
    "-": ("ratio", (0, 0, 0, 0), 1.0),
    "1": ("ratio", (0, 0, 0, 0), 1.0),
    "": ("ratio", (0, 0, 0, 0), 1.0),
}
_DIMENSIONS = {exps: dim for dim, exps, _ in _UNITS.values()}


def known(unit: str) -> bool:
    """True when railval's table lists ``unit``."""
    return unit in _UNITS


def factor(from_unit: str, to_unit: str) -> float:
    """Multiplier converting values in ``from_unit`` to ``to_unit``.

    Raises
    ------
    InputError
        Unknown unit (with suggestions) or incompatible dimensions.
    """
    for unit in (from_unit, to_unit):
        if unit not in _UNITS:
            raise InputError(unknown_name_message("unit", unit, [u for u in _UNITS if u]))
    (dim_a, _, fa), (dim_b, _, fb) = _UNITS[from_unit], _UNITS[to_unit]
    if dim_a != dim_b:
        raise InputError(f"cannot convert {from_unit} ({dim_a}) to {to_unit} ({dim_b})")
    return fa / fb


def convert(value: float, from_unit: str, to_unit: str) -> float:
    """``value`` in ``from_unit`` expressed in ``to_unit``."""
    return value * factor(from_unit, to_unit)


def si_form(
    unit: str, definitions: Mapping[str, tuple[Mapping[str, int], float]]
) -> tuple[tuple[int, ...], float] | None:
    """``unit`` as (SI exponents over :data:`BASE`, factor): from the FMU's own unit
    ``definitions`` (name -> (exponents by base unit name, factor)) when it defines the
    name, else from railval's table; ``None`` when neither knows it."""
    if unit in definitions:
        exponents, scale = definitions[unit]
        return tuple(int(exponents.get(b, 0)) for b in (*BASE, *OTHER_BASE)), float(scale)
    if unit in _UNITS:
        _, exps, scale = _UNITS[unit]
        return (*exps, 0, 0, 0, 0), scale
    return None


def describe_si(form: tuple[tuple[int, ...], float]) -> str:
    """``1000 kg m s-2 (force)``: an SI form in words."""
    exps, scale = form
    names = (*BASE, *OTHER_BASE)
    parts = [f"{b}{e if e != 1 else ''}" for b, e in zip(names, exps, strict=True) if e]
    text = " ".join(parts) or "1"
    dimension = _DIMENSIONS.get(exps[: len(BASE)]) if not any(exps[len(BASE) :]) else None
    return f"{scale:g} {text}" + (f" ({dimension})" if dimension else "")
