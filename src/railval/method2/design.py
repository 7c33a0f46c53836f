"""The design of a Method 2 comparison, checked before and after simulating.

The seed slides ([seed-slides] in docs/sources.md) require every quantity in at least 3
sections per zone, at least 2 signals and 24 compared values per quantity, and equal
numbers of sections from the zones (the seed paper [seed-paper] shows that many easy
sections in one zone can hide a weak model); railval adds: no duplicate (section,
signal) values, no section in two zones. Errors make the verdict ``incomplete``.
"""

from __future__ import annotations

import pandas as pd

from railval.errors import InputError
from railval.method2.result import COLUMNS, Finding
from railval.profile import Profile, Quantity


def _check_table(table: pd.DataFrame, profile: Profile | None = None) -> pd.DataFrame:
    missing = [c for c in COLUMNS if c not in table.columns]
    if missing:
        raise InputError(f"characteristic-value table lacks column(s) {', '.join(missing)}")
    out = table.loc[:, list(COLUMNS)].copy()
    for column in ("simulated", "measured"):
        out[column] = pd.to_numeric(out[column], errors="coerce").astype(float)
    out["zone"] = pd.to_numeric(out["zone"], errors="coerce")
    if out["zone"].isna().any():
        raise InputError("characteristic-value table has rows without a numeric zone")
    if profile is not None:
        _check_zones(out, profile)
    out["zone"] = out["zone"].astype(int)
    return out


def _check_zones(rows: pd.DataFrame, profile: Profile) -> None:
    """Every zone a zone of the profile, as a whole number (``2.5`` is not zone 2)."""
    problems = []
    for zone in sorted(set(rows["zone"])):
        if zone in profile.zones and float(zone).is_integer():
            continue
        sections = sorted(set(rows.loc[rows["zone"] == zone, "section"].astype(str)))
        problems.append(
            f"zone {zone:g} (section(s) {', '.join(sections)}) is not a zone of profile "
            f"{profile.id} (zones {', '.join(map(str, profile.zones))})"
        )
    if problems:
        raise InputError("characteristic values in zones the profile does not define",
                         problems=problems)  # fmt: skip


def _design_of_quantity(q: Quantity, rows: pd.DataFrame, profile: Profile) -> list[Finding]:
    """Design findings of one quantity's rows (values not needed).

    The seed slides require every quantity in at least 3 sections per zone, at least 24
    compared values, and equal numbers of sections from the zones; the profile carries
    each rule with its status (``design.*``).

    Long by reason: one block per design rule, each with its own finding text, in the
    order docs/method2.md lists them.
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
