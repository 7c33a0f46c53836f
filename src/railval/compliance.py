"""The profile's rules on the inputs, in one place for the case check and processing.

Each function evaluates one rule of the profile's ``[rules]`` table and returns a
:class:`RuleFinding` (or ``None`` when the rule holds). ``railval case check`` turns
findings of severity ``error`` into problems (exit 2) and shows warnings; processing
raises the warnings as :class:`~railval.errors.StandardComplianceWarning`, which the
run keeps as evidence. Either way the number, the severity and the wording come from
here and from the profile, never from a second copy.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

from railval.errors import InputError, StandardComplianceWarning
from railval.profile import Profile, Quantity, Zone


@dataclass(frozen=True)
class RuleFinding:
    """One rule that does not hold: ``rule`` (profile rule id), ``severity`` (``error``
    or ``warning``), and a message naming where and by how much."""

    rule: str
    severity: str
    message: str


def sampling_rate(
    profile: Profile, quantity: Quantity, sample_rate: float, where: str
) -> RuleFinding | None:
    """Rule ``sampling_rate``: sampled at >= value x the quantity's highest cut-off.

    Parameters
    ----------
    sample_rate
        Sampling rate of the signal. [Hz]
    where
        Names the section and signal (or file).
    """
    rule = profile.rules["sampling_rate"]
    highest = max(quantity.filter.cutoff_hz.value)
    need = rule.value.value * highest
    if sample_rate >= need - 1e-9 * need:
        return None
    return RuleFinding(
        rule.id,
        rule.severity,
        f"{where}: sampled at {sample_rate:g} Hz, too coarse for the {highest:g} Hz filter "
        f"of {quantity.id} (rule sampling_rate: at least {need:g} Hz)",
    )


def section_length(
    profile: Profile, zone: Zone | None, length_m: float, where: str
) -> RuleFinding | None:
    """Rule ``section_length``: a section >= value x its zone's minimum length. [m]"""
    if zone is None:
        return None
    rule = profile.rules["section_length"]
    need = rule.value.value * zone.min_section_length_m.value
    if length_m >= need - 1e-6:
        return None
    return RuleFinding(
        rule.id,
        rule.severity,
        f"{where}: {length_m:g} m long; zone {zone.number} requires at least {need:g} m "
        "(rule section_length)",
    )


def cant_deficiency(
    profile: Profile, stated_mm: float | None, computed_mm: float, where: str
) -> RuleFinding | None:
    """Rule ``cant_deficiency``: a stated cant deficiency within value mm of
    11.8 V²/R - D. [mm]"""
    if stated_mm is None or not math.isfinite(stated_mm):
        return None
    rule = profile.rules["cant_deficiency"]
    if abs(stated_mm - computed_mm) <= rule.value.value:
        return None
    return RuleFinding(
        rule.id,
        rule.severity,
        f"{where}: cant deficiency {stated_mm:g} mm in sections.csv, but speed, radius and "
        f"cant give {computed_mm:.1f} mm (11.8 V^2/R - D; rule cant_deficiency: within "
        f"{rule.value.value:g} mm)",
    )


def enforce(finding: RuleFinding | None) -> None:
    """Where data are processed: a warning becomes a StandardComplianceWarning; an error
    (which ``case check`` refuses before any run) an InputError."""
    if finding is None:
        return
    if finding.severity == "error":
        raise InputError(finding.message)
    warnings.warn(finding.message, StandardComplianceWarning, stacklevel=3)
