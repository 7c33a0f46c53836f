"""What Method 2 gives back: findings, per-quantity scores, the verdict (frozen data)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import pandas as pd

from railval.io import json_safe, write_csv_atomic, write_text_atomic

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
        Both normalised values <= 1 and no value implausible; ``None`` when they could
        not be computed.
    implausible
        Values that are not finite or outside the quantity's plausible range (each
        named in a finding); the quantity cannot pass while any is present.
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
    implausible: int = 0


@dataclass(frozen=True)
class Method2Result:
    """Outcome of :func:`score`."""

    profile_id: str
    profile_origin: tuple[str, ...]
    verdict: Verdict
    quantities: tuple[QuantityScore, ...]
    findings: tuple[Finding, ...] = field(default_factory=tuple)
    provisional_limits: tuple[str, ...] = ()
    relaxed_design_rules: tuple[str, ...] = ()  # below the seeds' minima, as "key = value"

    @property
    def verdict_text(self) -> str:
        """The verdict with the relaxed seed design rules, where the profile relaxed any:
        ``validated (seed design rules relaxed: min_sections_per_zone = 2)``."""
        if not self.relaxed_design_rules:
            return self.verdict
        return f"{self.verdict} (seed design rules relaxed: {', '.join(self.relaxed_design_rules)})"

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


def display_normalised(x: float | None) -> str:
    """A normalised value for a table: 2 decimals up to 999, then in exponent form;
    ``not finite`` for a value that is not (``None`` in method2.json)."""
    if x is None or not math.isfinite(x):
        return "not finite"
    return f"{x:.2f}" if abs(x) < 1000 else f"{x:.2e}"


def display_fixed(x: float | None, decimals: int) -> str:
    """``x`` with ``decimals`` decimals, without "-0.000"; exponent form beyond 1e6 and
    ``not finite`` / ``-`` (missing) where there is no number to show."""
    if x is None:
        return "-"
    if not math.isfinite(x):
        return "not finite"
    if abs(x) >= 1e6:
        return f"{x:.3e}"
    text = f"{x:.{decimals}f}"
    return text.lstrip("-") if float(text) == 0 else text


def scores_by_quantity(result: Method2Result) -> Mapping[str, QuantityScore]:
    """The result's scores keyed by quantity id."""
    return {s.quantity: s for s in result.quantities}
