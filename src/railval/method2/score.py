"""Scoring: per quantity, mean and standard deviation of simulation - measurement,
normalised by the validation limits (EN 14363:2016 Validation Method 2, as presented in
[seed-slides], docs/sources.md)."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from railval.method2.design import _check_table, design_findings
from railval.method2.plausibility import implausible
from railval.method2.result import Finding, Method2Result, QuantityScore, Verdict
from railval.profile import Profile, Quantity


def limit_scale(limit: float) -> float:
    """The power of two nearest above ``limit`` (dividing by it is exact)."""
    return math.ldexp(1.0, math.frexp(limit)[1]) if 0 < limit < math.inf else 1.0


def scaled_moments(scaled: np.ndarray, ddof: int) -> tuple[float, float]:
    """Mean and standard deviation (``ddof``) of differences already divided by
    :func:`limit_scale`; NaN where there are too few values (none; at most ``ddof``),
    inf where they overflow (such a value fails its limit)."""
    n = scaled.size
    with np.errstate(all="ignore"):  # huge values overflow to inf: they fail
        mean = float(np.mean(scaled)) if n else math.nan
        std = float(np.std(scaled, ddof=ddof)) if n > ddof else math.nan
    return mean, std


def normalised(
    mean_scaled: float, std_scaled: float, scale: float, q: Quantity
) -> tuple[float, float, float, float]:
    """Mean and std in the quantity's unit from :func:`scaled_moments` with ``scale``,
    and |mean| / limit_mean and std / limit_std."""
    with np.errstate(all="ignore"):
        return (
            mean_scaled * scale,
            std_scaled * scale,
            abs(mean_scaled) * (scale / q.limit_mean.value),
            std_scaled * (scale / q.limit_std.value),
        )


def _weaker(a: str, b: str) -> str:
    order = {"provisional": 0, "user": 1, "seed": 2}
    return a if order.get(a, 0) <= order.get(b, 0) else b


def _score_quantity(
    q: Quantity, rows: pd.DataFrame, profile: Profile, findings: list[Finding]
) -> QuantityScore:
    """Method 2 of one quantity: its implausible and non-finite rows, the mean and
    standard deviation of simulation - measurement (exactly scaled), the normalised
    values and the pass.

    Long by reason: one computation whose intermediate values each go into the score
    (counts, flagged rows, the scale, the two statistics)."""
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
    flagged = rows[
        implausible(q, rows["simulated"].to_numpy()) | implausible(q, rows["measured"].to_numpy())
    ]
    low, high = q.plausible_range()
    for _, r in flagged.iterrows():
        findings.append(
            Finding(
                "warning",
                "implausible_value",
                f"{q.symbol}: section {r['section']}, signal {r['signal']}: simulated "
                f"{r['simulated']:.6g} / measured {r['measured']:.6g} {q.unit} is outside the "
                f"plausible range [{low:g}, {high:g}] (plausible.characteristic): the "
                "quantity fails whatever its statistics",
                q.id,
                int(r["zone"]),
            )
        )
    per_zone = {z: int(rows.loc[rows["zone"] == z, "section"].nunique()) for z in zones}
    signals = int(rows["signal"].nunique())
    with np.errstate(all="ignore"):  # a difference of huge values may overflow: it fails
        differences = (rows["simulated"] - rows["measured"]).to_numpy(dtype=float)
    n = differences.size
    ddof = design.std_ddof.value
    # in units of a power of two near the std limit (an exact scaling): the squares of
    # the standard deviation neither underflow nor overflow at any magnitude of the
    # quantity's unit
    scale = limit_scale(q.limit_std.value)
    with np.errstate(all="ignore"):  # huge values overflow to inf: they fail below
        scaled = differences / scale
    mean, std, norm_mean, norm_std = normalised(*scaled_moments(scaled, ddof), scale, q)
    if not n > ddof:
        findings.append(
            Finding(
                "error",
                "too_few_values",
                f"{q.symbol}: {n} difference(s), too few for a standard deviation",
                q.id,
            )
        )
    if not flagged.empty:
        passed: bool | None = False  # an implausible value: fails whatever the statistics
    elif not (math.isfinite(norm_mean) and math.isfinite(norm_std)):
        passed = None
    else:
        passed = bool(norm_mean <= 1.0 and norm_std <= 1.0)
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
        implausible=len(flagged) + len(bad),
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
        finding is an error (e.g. a value missing or not finite), else ``validated``
        exactly when every normalised value is <= 1 and no value is implausible (outside
        the quantity's ``plausible.characteristic`` range: a warning finding naming the
        section and signal, and the quantity fails), else ``not validated``.

    Raises
    ------
    InputError
        The table lacks a required column, has rows without a zone or with a zone the
        profile does not define.
    """
    rows = _check_table(table, profile)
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
        relaxed_design_rules=profile.relaxed,
    )
