"""What-if sweeps: the whole chain (simulate, process, score, robustness) for variants of
a case that set FMU parameters to other values, and the value of one parameter where
the verdict changes.

A variant is the case with some of its FMU start values (``[fmu] start_values``)
replaced; each variant runs as ``railval run`` would run that case, so its values equal
a plain run of a case with those start values (tested), and it is archived as such a
run (its bag's case.toml holds the variant's start values; ``verify`` and
``reproduce`` work on it). Every name and value is checked against the FMU before
anything runs: a parameter the FMU does not let be set, a value of another type, not
finite or outside the declared range, and a parameter the sections set themselves
(``sections.csv`` ``start:`` columns, the speed parameter) are refused, never swept in
name only.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from railval.case import Case
from railval.errors import InputError
from railval.pipeline import RunResult, run_cases
from railval.record import RunSettings


@dataclass(frozen=True)
class Variant:
    """FMU start values a variant sets (name -> value), in the order of ``--set``."""

    values: dict[str, Any]

    @property
    def label(self) -> str:
        return ", ".join(f"{k} = {shown(v)}" for k, v in self.values.items())


@dataclass(frozen=True)
class VariantRun:
    """A variant and its run (``bag``: where it was archived, ``None`` when not saved)."""

    variant: Variant
    result: RunResult
    bag: Path | None = None

    @property
    def verdict(self) -> str:
        return self.result.method2.verdict

    def worst(self, which: str) -> tuple[float | None, str]:
        """The largest normalised ``mean`` or ``std`` over the quantities, and its
        quantity's symbol (``None`` where no quantity has a finite one)."""
        best: tuple[float | None, str] = (None, "")
        for q in self.result.method2.quantities:
            x = q.normalised_mean if which == "mean" else q.normalised_std
            if x is not None and math.isfinite(x) and (best[0] is None or x > best[0]):
                best = (x, q.symbol)
        return best

    @property
    def robustness_share(self) -> float | None:
        """The share of balanced selections of 3 per zone that validate (the run's first
        robustness line), ``None`` when the run has none."""
        return self.result.robustness[0].share if self.result.robustness else None


@dataclass(frozen=True)
class Boundary:
    """Where one parameter's value changes the verdict: between ``low`` and ``high``
    (``high - low`` at most the tolerance), with the verdict at each; ``found`` is False
    when the verdict is the same at both ends of the range (``low``, ``high`` are then the
    range) or a step gave neither end's verdict (``incomplete``: a section failed)."""

    name: str
    low: float
    high: float
    verdict_low: str
    verdict_high: str
    found: bool
    runs: list[VariantRun] = field(default_factory=list)  # in the order they ran
    reason: str = ""


def shown(value: Any) -> str:
    """A value for people: true/false, or 12 significant digits (a bisection's
    0.30000000000000004 is 0.3; the value set is the float itself)."""
    return ("true" if value else "false") if isinstance(value, bool) else f"{value:.12g}"


def parse_values(text: str, where: str) -> list[Any]:
    """``V1,V2,...`` as TOML values (``0.3``, ``2``, ``true``), each a number or a
    Boolean, none repeated.

    Raises
    ------
    InputError
        An empty list, a value that is not a number or a Boolean, a repeated value.
    """
    parts = [p.strip() for p in text.split(",")]
    if not parts or any(not p for p in parts):
        raise InputError(f"{where}: a comma-separated list of values is needed, got {text!r}")
    values = []
    for part in parts:
        try:
            value = tomllib.loads(f"v = {part}")["v"]
        except tomllib.TOMLDecodeError:
            value = None
        if isinstance(value, str) or not isinstance(value, int | float | bool):
            raise InputError(f"{where}: {part!r} is not a number or true/false")
        values.append(value)
    if len(set(map(repr, values))) != len(values):
        raise InputError(f"{where}: a value is given twice ({text})")
    return values


def parse_set(text: str) -> tuple[str, list[Any]]:
    """``NAME=V1,V2,...`` of ``--set``."""
    name, sep, values = text.partition("=")
    if not sep or not name.strip():
        raise InputError(f"--set {text!r}: expected NAME=V1,V2,...")
    return name.strip(), parse_values(values, f"--set {name.strip()}")


def parse_range(text: str) -> tuple[str, float, float]:
    """``NAME=LO..HI`` of ``--find-boundary``: two finite numbers, LO < HI."""
    name, sep, rest = text.partition("=")
    low_text, dots, high_text = rest.partition("..")
    where = f"--find-boundary {text!r}"
    if not sep or not dots or not name.strip():
        raise InputError(f"{where}: expected NAME=LO..HI")
    try:
        low, high = float(low_text), float(high_text)
    except ValueError:
        raise InputError(f"{where}: LO and HI must be numbers") from None
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise InputError(f"{where}: LO and HI must be finite with LO < HI")
    return name.strip(), low, high


def variants(sets: Sequence[tuple[str, list[Any]]], zipped: bool = False) -> list[Variant]:
    """The variants of ``sets``: every combination (a grid), or with ``zipped`` the
    first values together, then the second, ... (lists of one length).

    Raises
    ------
    InputError
        No ``--set``, a name set twice, lists of different lengths with ``zipped``.
    """
    if not sets:
        raise InputError("give at least one --set NAME=V1,V2,...")
    names = [n for n, _ in sets]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"--set: {', '.join(twice)} given more than once")
    if zipped:
        lengths = {n: len(v) for n, v in sets}
        if len(set(lengths.values())) > 1:
            shown = ", ".join(f"{n}: {k}" for n, k in lengths.items())
            raise InputError(f"--zip needs lists of one length ({shown})")
        rows = list(zip(*(v for _, v in sets), strict=True))
    else:
        rows = list(itertools.product(*(v for _, v in sets)))
    return [Variant(dict(zip(names, row, strict=True))) for row in rows]


def check_variants(case: Case, fmu: Any, chosen: Sequence[Variant]) -> None:
    """Refuse, all at once, what a sweep cannot set (see the module docstring).

    Raises
    ------
    InputError
        Every problem, named by parameter and value.
    """
    from railval.case.check import start_value_problem
    from railval.errors import unknown_name_message

    problems: list[str] = []
    variables = fmu.variable_map()
    settable = {v.name for v in fmu.variables if v.settable_before_run}
    names = list(dict.fromkeys(n for v in chosen for n in v.values))
    per_section = {k for s in case.sections for k in s.start_values}
    for name in names:
        if name not in settable:
            problems.append(f"{name}: " + unknown_name_message("FMU parameter", name, settable))
        elif name == case.speed_parameter:
            problems.append(f"{name}: the speed parameter takes each section's speed")
        elif name in per_section:
            problems.append(
                f"{name}: set per section in sections.csv (start:{name}); a sweep would not "
                "change those sections"
            )
    for variant in chosen:
        for name, value in variant.values.items():
            if name in settable:
                problem = start_value_problem(variables[name], value)
                if problem:
                    problems.append(f"{name} = {shown(value)}: {problem}")
    if problems:
        raise InputError("the sweep cannot run", problems=list(dict.fromkeys(problems)))


def variant_case(case: Case, variant: Variant) -> Case:
    """The case with the variant's start values (the others as the case has them)."""
    return dataclasses.replace(case, start_values={**case.start_values, **variant.values})


def run_variants(
    case: Case,
    fmu_path: Path,
    chosen: Sequence[Variant],
    settings: RunSettings,
    *,
    check: Any = None,
    executor: Any = None,
    on_scored: Callable[[int, RunResult], Path | None] | None = None,
    progress: Callable[[int, str], None] | None = None,
) -> list[VariantRun]:
    """Variants through the whole chain, as ``railval run`` runs the case with those
    start values, every variant's sections on one executor at once
    (:func:`railval.pipeline.run_cases`).

    ``check``: the case's :class:`~railval.case.CaseCheck`, whose warnings each run keeps
    as a plain run does; ``on_scored(i, result)`` as soon as variant ``i`` is scored
    (while the workers go on with the others): where it archived the run, or ``None``;
    an archived run's simulated signals and plot data are then let go (the sweep keeps
    the scores); ``progress(i, section)`` as each section arrives.
    """
    bags: dict[int, Path] = {}

    def kept(i: int, result: RunResult) -> RunResult:
        bag = on_scored(i, result) if on_scored is not None else None
        if bag is None:
            return result
        bags[i] = bag
        return dataclasses.replace(result, simulated={}, display={})

    results = run_cases(
        [variant_case(case, v) for v in chosen],
        fmu_path,
        settings,
        progress,
        executor=executor,
        checks=[check] * len(chosen),
        on_result=kept,
    )
    return [
        VariantRun(v, r, bags.get(i)) for i, (v, r) in enumerate(zip(chosen, results, strict=True))
    ]


def find_boundary(
    name: str,
    low: float,
    high: float,
    tolerance: float,
    run: Callable[[list[Variant]], list[VariantRun]],
    fixed: dict[str, Any] | None = None,
) -> Boundary:
    """Bisect ``name`` over ``low .. high`` for the value where the verdict changes, to
    ``tolerance``; ``run`` runs variants (the two ends together, then each midpoint;
    each value once; ``fixed``: the other parameters' values)."""
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise InputError(f"--tolerance {tolerance!r}: a positive, finite width is needed")
    order: list[VariantRun] = []

    def verdicts(*xs: float) -> list[str]:
        ran = run([Variant({**(fixed or {}), name: x}) for x in xs])
        order.extend(ran)
        return [r.verdict for r in ran]

    lo, hi = low, high
    v_lo, v_hi = verdicts(lo, hi)
    if v_lo == v_hi:
        return Boundary(name, lo, hi, v_lo, v_hi, False, order, f"{v_lo} at both ends")
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):  # the floats between them are exhausted
            break
        (v_mid,) = verdicts(mid)
        if v_mid == v_lo:
            lo = mid
        elif v_mid == v_hi:
            hi = mid
        else:
            reason = f"{v_mid} at {mid:g} (neither end's verdict)"
            return Boundary(name, lo, hi, v_lo, v_hi, False, order, reason)
    return Boundary(name, lo, hi, v_lo, v_hi, True, order)


def variant_entry(v: VariantRun, folder: str | None = None) -> dict[str, Any]:
    """One variant's row of the sweep table (``folder``: where its run is archived)."""
    mean, mean_q = v.worst("mean")
    std, std_q = v.worst("std")
    return {
        "values": dict(v.variant.values),
        "verdict": v.verdict,
        "worst_normalised_mean": {"value": mean, "quantity": mean_q},
        "worst_normalised_std": {"value": std, "quantity": std_q},
        "robustness_share": v.robustness_share,
        "failed_sections": dict(v.result.failed_sections),
        "quantities": [
            {
                "quantity": q.quantity,
                "symbol": q.symbol,
                "normalised_mean": q.normalised_mean,
                "normalised_std": q.normalised_std,
                "passed": q.passed,
            }
            for q in v.result.method2.quantities
        ],
        "bag": folder,
    }


def sweep_table(
    case: Case,
    ran: Sequence[VariantRun],
    units: dict[str, str],
    boundary: Boundary | None = None,
    folders: Sequence[str | None] | None = None,
) -> dict[str, Any]:
    """The sweep as JSON-ready values (``railval sweep --json`` and the sweep bag's
    ``sweep.json``): the case, the parameters' units, each variant's row in the order
    they ran (``folders``: where each is archived) and the bisection's result."""
    table: dict[str, Any] = {
        "case": case.name,
        "synthetic": case.synthetic,
        "profile": case.profile.id,
        "provisional_limits": sorted({p for v in ran for p in v.result.method2.provisional_limits}),
        "units": dict(units),
        "variants": [
            variant_entry(v, folders[i] if folders is not None else None) for i, v in enumerate(ran)
        ],
    }
    if boundary is not None:
        table["boundary"] = {
            "parameter": boundary.name,
            "found": boundary.found,
            "low": boundary.low,
            "high": boundary.high,
            "verdict_low": boundary.verdict_low,
            "verdict_high": boundary.verdict_high,
            "reason": boundary.reason,
        }
    return table


__all__ = [
    "Boundary",
    "Variant",
    "VariantRun",
    "check_variants",
    "find_boundary",
    "parse_range",
    "parse_set",
    "parse_values",
    "run_variants",
    "shown",
    "sweep_table",
    "variant_case",
    "variant_entry",
    "variants",
]
