"""EN 14363:2016 Validation Method 2: scoring simulation against measurement.

Per validation quantity, the differences simulation - measurement of the characteristic
values over all its signals and sections give a mean and a standard deviation; each is
divided by its validation limit (the mean by magnitude). The model is validated when,
for every quantity, both normalised values are <= 1 (DOMAIN.md §2, from the seeds).

Before scoring, the design of the comparison is checked and every problem collected
(:func:`design_findings`, also used by ``railval case check`` before anything is
simulated): at least 3 sections per zone, 2 signals and 24 values per quantity, equal
numbers of sections per zone (an error by default: the seeds show that many easy
sections in one zone can hide a weak model), no duplicate (section, signal) values, no
section in two zones; missing or non-finite values. Errors make the verdict
``incomplete``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd

from railval.errors import InputError
from railval.io import json_safe, write_csv_atomic, write_text_atomic
from railval.profile import Profile, Quantity

COLUMNS = ("section", "zone", "quantity", "signal", "simulated", "measured")

Verdict = Literal["validated", "not validated", "incomplete"]
Severity = Literal["error", "warning", "notice"]


@dataclass(frozen=True)
class Finding:
    """A problem or remark about the comparison, naming what it concerns."""

    severity: Severity
    code: str
    message: str
    quantity: str | None = None
    zone: int | None = None


@dataclass(frozen=True)
class QuantityScore:
    """Method 2 result for one quantity.

    Attributes
    ----------
    quantity, symbol, unit
        Profile id, display symbol, unit of values, means, stds and limits.
    n
        Number of differences used.
    sections_per_zone
        Distinct sections per zone among the values used.
    signals
        Distinct signals.
    mean, std
        Mean and standard deviation of simulation - measurement. [unit]
    limit_mean, limit_std
        Validation limits. [unit]
    limit_status
        ``seed``, ``provisional`` or ``user``: the weaker status of the two limits.
    normalised_mean, normalised_std
        ``|mean| / limit_mean`` and ``std / limit_std``. [-]
    passed
        Both normalised values <= 1; ``None`` when they could not be computed.
    """

    quantity: str
    symbol: str
    unit: str
    n: int
    sections_per_zone: dict[int, int]
    signals: int
    mean: float
    std: float
    limit_mean: float
    limit_std: float
    limit_status: str
    normalised_mean: float
    normalised_std: float
    passed: bool | None


@dataclass(frozen=True)
class Method2Result:
    """Outcome of :func:`score`."""

    profile_id: str
    profile_origin: tuple[str, ...]
    verdict: Verdict
    quantities: tuple[QuantityScore, ...]
    findings: tuple[Finding, ...] = field(default_factory=tuple)
    provisional_limits: tuple[str, ...] = ()

    @property
    def errors(self) -> tuple[Finding, ...]:
        """Findings of severity ``error``."""
        return tuple(f for f in self.findings if f.severity == "error")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (non-finite numbers become ``None``)."""
        return json_safe(asdict(self))

    def to_json(self, path: str | Path | None = None) -> str:
        """Serialise to JSON; write it to ``path`` (atomically) when given."""
        text = json.dumps(self.to_dict(), indent=2, ensure_ascii=False)
        if path is not None:
            write_text_atomic(text + "\n", path)
        return text

    def summary_frame(self) -> pd.DataFrame:
        """One tidy row per quantity."""
        rows = []
        for q in self.quantities:
            row = asdict(q)
            per_zone = row.pop("sections_per_zone")
            for zone, count in sorted(per_zone.items()):
                row[f"sections_zone_{zone}"] = count
            rows.append(row)
        return pd.DataFrame(rows)

    def to_csv(self, path: str | Path) -> None:
        """Write the per-quantity table as tidy CSV (atomically)."""
        write_csv_atomic(self.summary_frame().set_index("quantity"), path)


def _weaker(a: str, b: str) -> str:
    order = {"provisional": 0, "user": 1, "seed": 2}
    return a if order.get(a, 0) <= order.get(b, 0) else b


def _check_table(table: pd.DataFrame) -> pd.DataFrame:
    missing = [c for c in COLUMNS if c not in table.columns]
    if missing:
        raise InputError(f"characteristic-value table lacks column(s) {', '.join(missing)}")
    out = table.loc[:, list(COLUMNS)].copy()
    for column in ("simulated", "measured"):
        out[column] = pd.to_numeric(out[column], errors="coerce").astype(float)
    out["zone"] = pd.to_numeric(out["zone"], errors="coerce")
    if out["zone"].isna().any():
        raise InputError("characteristic-value table has rows without a numeric zone")
    out["zone"] = out["zone"].astype(int)
    return out


def _design_of_quantity(q: Quantity, rows: pd.DataFrame, profile: Profile) -> list[Finding]:
    """Design findings of one quantity's rows (values not needed).

    The seed slides require every quantity in at least 3 sections per zone, at least 24
    compared values, and equal numbers of sections from the zones; the profile carries
    each rule with its status (``design.*``).
    """
    design = profile.design
    findings: list[Finding] = []
    zones = list(q.zones.value)
    outside = rows[~rows["zone"].isin(zones)]
    if len(outside):
        findings.append(
            Finding(
                "warning",
                "zone_not_evaluated",
                f"{q.symbol}: {len(outside)} value(s) from zone(s) "
                f"{sorted(set(outside['zone']))} not evaluated for this quantity",
                q.id,
            )
        )
    rows = rows[rows["zone"].isin(zones)]
    duplicated = rows[rows.duplicated(["section", "signal"], keep="first")]
    for _, r in duplicated.iterrows():
        findings.append(
            Finding(
                "error",
                "duplicate_value",
                f"{q.symbol}: section {r['section']}, signal {r['signal']} appears more than once",
                q.id,
                int(r["zone"]),
            )
        )
    per_zone = {z: int(rows.loc[rows["zone"] == z, "section"].nunique()) for z in zones}
    for zone, count in per_zone.items():
        if count < design.min_sections_per_zone.value:
            findings.append(
                Finding(
                    "error",
                    "too_few_sections",
                    f"{q.symbol}: zone {zone} has {count} section(s); Method 2 requires at least "
                    f"{design.min_sections_per_zone.value}",
                    q.id,
                    zone,
                )
            )
    counts = list(per_zone.values())
    if counts and min(counts) > 0 and max(counts) != min(counts):  # seed rule: equal counts
        listing = ", ".join(f"zone {z}: {c}" for z, c in per_zone.items())
        error = design.equal_sections_per_zone.value == "error"
        findings.append(
            Finding(
                "error" if error else "warning",
                "unequal_zones",
                f"{q.symbol}: sections per zone differ ({listing}); Method 2 requires equal "
                "numbers per zone (many easy sections in one zone can hide a weak model)"
                + ("" if error else "; reported only, as the profile allows"),
                q.id,
            )
        )
    signals = int(rows["signal"].nunique())
    if signals < design.min_signals_per_quantity.value:
        findings.append(
            Finding(
                "error",
                "too_few_signals",
                f"{q.symbol}: {signals} signal(s); Method 2 requires at least "
                f"{design.min_signals_per_quantity.value} per quantity",
                q.id,
            )
        )
    n = len(rows)
    if n < design.min_values_per_quantity.value:
        findings.append(
            Finding(
                "error",
                "too_few_values",
                f"{q.symbol}: {n} value(s); Method 2 requires at least "
                f"{design.min_values_per_quantity.value} per quantity",
                q.id,
            )
        )
    return findings


def design_findings(table: pd.DataFrame, profile: Profile) -> list[Finding]:
    """Every design finding of a comparison, from its rows alone (``section``, ``zone``,
    ``quantity``, ``signal``; values not needed): what would make the verdict
    ``incomplete`` before anything is simulated."""
    rows = table.copy()
    rows["zone"] = pd.to_numeric(rows["zone"], errors="coerce").astype(int)
    findings: list[Finding] = []
    zones_of = rows.groupby("section")["zone"].unique()
    for section, zones in zones_of.items():
        if len(zones) > 1:
            findings.append(
                Finding(
                    "error",
                    "section_in_two_zones",
                    f"section {section} appears in zones {', '.join(map(str, sorted(zones)))}",
                )
            )
    for qid in sorted(set(rows["quantity"]) - set(profile.quantities)):
        findings.append(
            Finding(
                "error", "unknown_quantity", f"quantity '{qid}' is not in profile {profile.id}", qid
            )
        )
    for qid, q in profile.quantities.items():
        q_rows = rows[rows["quantity"] == qid]
        if q_rows.empty:
            findings.append(Finding("error", "missing_quantity", f"{q.symbol}: no values", qid))
            continue
        findings.extend(_design_of_quantity(q, q_rows, profile))
    return findings


def _score_quantity(
    q: Quantity, rows: pd.DataFrame, profile: Profile, findings: list[Finding]
) -> QuantityScore:
    design = profile.design
    zones = list(q.zones.value)
    rows = rows[rows["zone"].isin(zones)]
    bad = rows[~(np.isfinite(rows["simulated"]) & np.isfinite(rows["measured"]))]
    for _, r in bad.iterrows():
        findings.append(
            Finding(
                "error",
                "non_finite",
                f"{q.symbol}: section {r['section']}, signal {r['signal']}: simulated "
                f"{r['simulated']} / measured {r['measured']} is missing or not finite",
                q.id,
                int(r["zone"]),
            )
        )
    rows = rows.drop(bad.index)
    per_zone = {z: int(rows.loc[rows["zone"] == z, "section"].nunique()) for z in zones}
    signals = int(rows["signal"].nunique())
    differences = (rows["simulated"] - rows["measured"]).to_numpy()
    n = differences.size
    ddof = design.std_ddof.value
    if n > ddof:
        mean = float(np.mean(differences))
        std = float(np.std(differences, ddof=ddof))
    else:
        mean = float(np.mean(differences)) if n else math.nan
        std = math.nan
        findings.append(
            Finding(
                "error",
                "too_few_values",
                f"{q.symbol}: {n} difference(s), too few for a standard deviation",
                q.id,
            )
        )
    norm_mean = abs(mean) / q.limit_mean.value
    norm_std = std / q.limit_std.value
    passed = (
        None
        if not (math.isfinite(norm_mean) and math.isfinite(norm_std))
        else bool(norm_mean <= 1.0 and norm_std <= 1.0)
    )
    return QuantityScore(
        quantity=q.id,
        symbol=q.symbol,
        unit=q.unit,
        n=n,
        sections_per_zone=per_zone,
        signals=signals,
        mean=mean,
        std=std,
        limit_mean=float(q.limit_mean.value),
        limit_std=float(q.limit_std.value),
        limit_status=_weaker(q.limit_mean.status, q.limit_std.status),
        normalised_mean=norm_mean,
        normalised_std=norm_std,
        passed=passed,
    )


def score(table: pd.DataFrame, profile: Profile) -> Method2Result:
    """Score characteristic values with Method 2.

    Parameters
    ----------
    table
        Tidy table, one row per section, quantity and signal, with columns
        ``section``, ``zone``, ``quantity`` (profile id), ``signal``, ``simulated`` and
        ``measured`` (values in the quantity's unit).
    profile
        The validation profile.

    Returns
    -------
    Method2Result
        Per-quantity scores, every finding, and the verdict: ``incomplete`` when any
        finding is an error, else ``validated`` exactly when every normalised value is
        <= 1, else ``not validated``.

    Raises
    ------
    InputError
        The table lacks a required column or has rows without a zone.
    """
    rows = _check_table(table)
    findings = design_findings(rows, profile)
    scores = []
    for qid, q in profile.quantities.items():
        q_rows = rows[rows["quantity"] == qid]
        if not q_rows.empty:
            scores.append(_score_quantity(q, q_rows, profile, findings))
    provisional = tuple(profile.provisional_limits())
    if provisional:
        symbols = ", ".join(profile.quantities[q].symbol for q in provisional)
        findings.append(
            Finding(
                "notice",
                "provisional_limits",
                "provisional validation limits (not verified against EN 14363) in use for: "
                + symbols,
            )
        )
    if any(f.severity == "error" for f in findings):
        verdict: Verdict = "incomplete"
    elif all(s.passed for s in scores):
        verdict = "validated"
    else:
        verdict = "not validated"
    return Method2Result(
        profile_id=profile.id,
        profile_origin=profile.origin,
        verdict=verdict,
        quantities=tuple(scores),
        findings=tuple(findings),
        provisional_limits=provisional,
    )


def scores_by_quantity(result: Method2Result) -> Mapping[str, QuantityScore]:
    """The result's scores keyed by quantity id."""
    return {s.quantity: s for s in result.quantities}
