"""Scoring: per quantity, mean and standard deviation of simulation - measurement,
normalised by the validation limits (EN 14363:2016 Validation Method 2, as presented in
[seed-slides], docs/sources.md)."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from railval.method2.design import _check_table, design_findings
from railval.method2.result import Finding, Method2Result, QuantityScore, Verdict
from railval.profile import Profile, Quantity


def _weaker(a: str, b: str) -> str:
    order = {"provisional": 0, "user": 1, "seed": 2}
    return a if order.get(a, 0) <= order.get(b, 0) else b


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


def score(
    table: pd.DataFrame, profile: Profile, failed: Mapping[str, str] | None = None
) -> Method2Result:
    """Score characteristic values with Method 2.

    Parameters
    ----------
    table
        Tidy table, one row per section, quantity and signal, with columns
        ``section``, ``zone``, ``quantity`` (profile id), ``signal``, ``simulated`` and
        ``measured`` (values in the quantity's unit).
    profile
        The validation profile.
    failed
        Sections that could not be simulated (id -> reason): each is an error finding,
        so the verdict is ``incomplete``, never ``validated`` on the sections left.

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
    findings = [
        Finding("error", "section_failed", f"section {sid} could not be simulated: {reason}")
        for sid, reason in sorted((failed or {}).items())
    ]
    findings += design_findings(rows, profile)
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
