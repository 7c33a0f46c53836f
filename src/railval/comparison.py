"""Two archived runs compared: what changed in the characteristic values and in the
Method 2 scores between run A and run B of the same case (two FMU versions, say).

Every difference is B - A. A characteristic value's difference is also given in units
of its quantity's mean validation limit (run B's), so that changes in kN, in Y/Q and in
m/s² rank together. Nothing is compared silently across a mismatch: a value that only
one run has, a value not finite in either run, a difference beyond the float range, a
unit or zone that differs, measured values that are not the same numbers and limits
that differ are each named (:attr:`Comparison.notes`), and such a value has no
difference (``None``), never a number.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import pandas as pd

from railval.errors import InputError
from railval.io import json_safe

KEY = ("section", "quantity", "signal")
COLUMNS = ("section", "zone", "quantity", "signal", "unit", "simulated", "measured")


def _difference(a: float, b: float) -> tuple[float | None, str]:
    """B - A, or ``None`` with the reason when there is no finite difference."""
    if not (math.isfinite(a) and math.isfinite(b)):
        where = " and ".join(n for n, x in (("A", a), ("B", b)) if not math.isfinite(x))
        return None, f"not finite in {where}"
    d = b - a
    if not math.isfinite(d):
        return None, "the difference is beyond the float range"
    return d, ""


@dataclass(frozen=True)
class ValueChange:
    """One characteristic value (section, quantity, signal) in both runs.

    ``delta_simulated`` is B - A [unit]; ``delta_per_limit`` that difference divided by
    the quantity's mean limit [-]; ``measured_equal``: the measured values are the same
    number in both runs (the same measurements); ``problem``: why there is no
    difference (``None`` then)."""

    section: str
    zone: int
    quantity: str
    signal: str
    unit: str
    simulated_a: float
    simulated_b: float
    measured_a: float
    measured_b: float
    delta_simulated: float | None
    delta_per_limit: float | None
    measured_equal: bool
    problem: str = ""


@dataclass(frozen=True)
class QuantityChange:
    """One quantity's Method 2 score in both runs (``None``: not scored in that run)."""

    quantity: str
    symbol: str
    unit: str
    n_a: int | None
    n_b: int | None
    normalised_mean_a: float | None
    normalised_mean_b: float | None
    normalised_std_a: float | None
    normalised_std_b: float | None
    passed_a: bool | None
    passed_b: bool | None

    @property
    def delta_mean(self) -> float | None:
        """B - A of the normalised mean, where both are finite."""
        return _optional_difference(self.normalised_mean_a, self.normalised_mean_b)

    @property
    def delta_std(self) -> float | None:
        """B - A of the normalised std, where both are finite."""
        return _optional_difference(self.normalised_std_a, self.normalised_std_b)


def _optional_difference(a: float | None, b: float | None) -> float | None:
    if a is None or b is None:
        return None
    return _difference(a, b)[0]


@dataclass(frozen=True)
class Comparison:
    """Run B against run A (see the module's docstring)."""

    case_a: str
    case_b: str
    verdict_a: str
    verdict_b: str
    fmu_a: dict[str, str]
    fmu_b: dict[str, str]
    quantities: list[QuantityChange]
    values: list[ValueChange]  # largest |delta_per_limit| first, those without one last
    only_a: list[tuple[str, str, str]] = field(default_factory=list)
    only_b: list[tuple[str, str, str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def identical(self) -> bool:
        """Both runs hold the same values, bit for bit, and the same verdict."""
        return (
            not self.only_a
            and not self.only_b
            and self.verdict_a == self.verdict_b
            and all(
                v.delta_simulated == 0.0 and v.measured_equal and not v.problem for v in self.values
            )
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain values for JSON (non-finite numbers as ``None``)."""
        return json_safe(
            {
                "case": {"a": self.case_a, "b": self.case_b},
                "verdict": {"a": self.verdict_a, "b": self.verdict_b},
                "fmu": {"a": self.fmu_a, "b": self.fmu_b},
                "identical": self.identical,
                "quantities": [
                    {**asdict(q), "delta_mean": q.delta_mean, "delta_std": q.delta_std}
                    for q in self.quantities
                ],
                "values": [asdict(v) for v in self.values],
                "only_a": [list(k) for k in self.only_a],
                "only_b": [list(k) for k in self.only_b],
                "notes": list(self.notes),
            }
        )


def compare_runs(a: Any, b: Any) -> Comparison:
    """Compare two :class:`railval.evidence.archive.ArchivedRun` (B - A)."""
    notes: list[str] = []
    case_a, case_b = str(a.record.get("case", "")), str(b.record.get("case", ""))
    if case_a != case_b:
        notes.append(
            f"the runs are of different cases ({case_a!r} and {case_b!r}): values are "
            "compared where section, quantity and signal match"
        )
    if a.profile_text != b.profile_text:
        notes.append(
            "the runs used different profiles (limits or rules): normalised values are each "
            "run's own, differences per limit use run B's limits"
        )
    limits_b = {q["quantity"]: q for q in b.method2.get("quantities", [])}
    limits_a = {q["quantity"]: q for q in a.method2.get("quantities", [])}
    values, only_a, only_b = _value_changes(a.values, b.values, limits_b or limits_a, notes)
    quantities = [
        _quantity_change(limits_a.get(qid), limits_b.get(qid))
        for qid in [*limits_a, *(q for q in limits_b if q not in limits_a)]
    ]
    return Comparison(
        case_a,
        case_b,
        str(a.record.get("verdict", "")),
        str(b.record.get("verdict", "")),
        dict(a.record.get("fmu", {})),
        dict(b.record.get("fmu", {})),
        quantities,
        values,
        only_a,
        only_b,
        notes,
    )


def _quantity_change(qa: dict[str, Any] | None, qb: dict[str, Any] | None) -> QuantityChange:
    q = qb if qb is not None else qa
    assert q is not None

    def get(d: dict[str, Any] | None, key: str) -> Any:
        return None if d is None else d.get(key)

    return QuantityChange(
        q["quantity"],
        q.get("symbol", q["quantity"]),
        q.get("unit", ""),
        get(qa, "n"),
        get(qb, "n"),
        get(qa, "normalised_mean"),
        get(qb, "normalised_mean"),
        get(qa, "normalised_std"),
        get(qb, "normalised_std"),
        get(qa, "passed"),
        get(qb, "passed"),
    )


def _value_changes(
    a: pd.DataFrame, b: pd.DataFrame, limits: dict[str, dict[str, Any]], notes: list[str]
) -> tuple[list[ValueChange], list[tuple[str, str, str]], list[tuple[str, str, str]]]:
    """The value-by-value changes between two runs' characteristic values, and the
    rows only one of them has.

    Long by reason: the two tables are checked, joined and compared in one pass,
    every problem of a row counted."""
    for name, frame in (("A", a), ("B", b)):
        missing = [c for c in COLUMNS if c not in frame.columns]
        if missing:
            raise InputError(
                f"run {name}: the characteristic values lack the column(s) {', '.join(missing)}"
            )
        twice = frame.duplicated(list(KEY))
        if twice.any():
            first = frame.loc[twice, list(KEY)].iloc[0]
            raise InputError(f"run {name} holds the value {'/'.join(map(str, first))} twice")
    both = a.merge(b, on=list(KEY), how="outer", suffixes=("_a", "_b"), indicator=True)
    keys = [(str(s), str(q), str(g)) for s, q, g in both[list(KEY)].itertuples(index=False)]
    only_a = [k for k, w in zip(keys, both["_merge"], strict=True) if w == "left_only"]
    only_b = [k for k, w in zip(keys, both["_merge"], strict=True) if w == "right_only"]
    changes: list[ValueChange] = []
    problems: dict[str, int] = {}
    row: dict[Any, Any]
    for row in both[both["_merge"] == "both"].to_dict("records"):
        sa, sb = float(row["simulated_a"]), float(row["simulated_b"])
        ma, mb = float(row["measured_a"]), float(row["measured_b"])
        delta, problem = _difference(sa, sb)
        if row["unit_a"] != row["unit_b"]:
            delta, problem = None, f"unit {row['unit_a']} in A, {row['unit_b']} in B"
        elif int(row["zone_a"]) != int(row["zone_b"]):
            delta, problem = None, f"zone {int(row['zone_a'])} in A, {int(row['zone_b'])} in B"
        limit = limits.get(str(row["quantity"]), {}).get("limit_mean")
        per_limit = None
        if delta is not None and isinstance(limit, int | float) and limit > 0:
            per_limit = delta / limit
        if problem:
            kind = "not finite" if problem.startswith("not finite") else problem
            problems[kind] = problems.get(kind, 0) + 1
        changes.append(
            ValueChange(
                str(row["section"]),
                int(row["zone_b"]),
                str(row["quantity"]),
                str(row["signal"]),
                str(row["unit_b"]),
                sa,
                sb,
                ma,
                mb,
                delta,
                per_limit,
                ma == mb or (math.isnan(ma) and math.isnan(mb)),
                problem,
            )
        )
    for problem, count in problems.items():
        notes.append(f"{count} value(s) without a difference: {problem}")
    measured_changed = sum(not v.measured_equal for v in changes)
    if measured_changed:
        notes.append(
            f"{measured_changed} measured value(s) differ between the runs: they did not "
            "process the same measurements the same way (not a change of the model alone)"
        )
    if only_a or only_b:
        notes.append(
            f"{len(only_a)} value(s) only in run A, {len(only_b)} only in run B (failed "
            "sections, other signals or quantities)"
        )
    changes.sort(key=lambda v: (v.delta_per_limit is None, -abs(v.delta_per_limit or 0.0)))
    return changes, only_a, only_b


__all__ = ["Comparison", "QuantityChange", "ValueChange", "compare_runs"]
