"""Diagnosis: what drives each quantity's Method 2 score.

Per quantity, from the characteristic values (the rows :func:`railval.method2.score`
scores: the quantity's zones, finite values):

- the **set of differences** simulation - measurement per section and signal (the
  seeds' chart), with simulated and measured values;
- **breakdowns** by zone and by signal: each group's mean and standard deviation of the
  differences, normalised by the quantity's limits as Method 2 normalises the whole;
- the **influence of each section**: the normalised mean and standard deviation with
  that section's values left out, exactly (below), sorted by the larger of
  the two changes, so that a failing or marginal quantity points to the sections to
  examine first.

Leave-one-out: the update formula (with the n differences d, mean m, deviations
e = d - m and S_K = Σ_K e over the m_K values of one section K, n' = n - m_K:
mean' = m - S_K / n', SS' = (Σ e² - Σ_K e²) - S_K² / n') is exact in exact arithmetic
but not in floating point when one section dominates (see :func:`leave_one_out`), so
each section's mean and std are computed from the remaining values directly, in the
same scaled units and with the same ``design.std_ddof`` as Method 2. Nothing is run
again.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from railval.io import json_safe
from railval.method2.score import limit_scale, normalised, scaled_moments
from railval.profile import Profile, Quantity


@dataclass(frozen=True)
class Difference:
    """One row of the set of differences (values in the quantity's unit)."""

    section: str
    zone: int
    signal: str
    simulated: float
    measured: float
    difference: float


@dataclass(frozen=True)
class Group:
    """The differences of one zone or one signal: count, mean, std (quantity's unit) and
    both normalised by the quantity's limits (NaN where too few for a std)."""

    key: str
    n: int
    mean: float
    std: float
    normalised_mean: float
    normalised_std: float


@dataclass(frozen=True)
class Influence:
    """A quantity's normalised mean and std with one section's values left out, and the
    change from the values with every section (negative: the section raises it)."""

    section: str
    zone: int
    values: int
    normalised_mean: float
    normalised_std: float
    change_mean: float
    change_std: float

    @property
    def change(self) -> float:
        """The larger magnitude of the two changes (the ranking key)."""
        return max(abs(self.change_mean), abs(self.change_std))


@dataclass(frozen=True)
class QuantityDiagnosis:
    """Everything :func:`diagnose` says about one quantity."""

    quantity: str
    symbol: str
    unit: str
    limit_mean: float
    limit_std: float
    n: int
    mean: float  # of the differences, quantity's unit
    std: float
    normalised_mean: float
    normalised_std: float
    differences: tuple[Difference, ...]
    by_zone: tuple[Group, ...]
    by_signal: tuple[Group, ...]
    influence: tuple[Influence, ...]  # sorted: largest change first
    # "section signal" of values left out as not finite (Method 2: an error, the verdict
    # incomplete), and of values outside the plausible range (kept; the quantity fails)
    not_finite: tuple[str, ...] = ()
    implausible: tuple[str, ...] = ()

    def warnings(self) -> list[str]:
        """What makes these numbers other than a plain score, in words."""
        out = []
        if self.not_finite:
            out.append(
                f"{self.symbol}: {len(self.not_finite)} value(s) not finite, left out "
                f"({', '.join(self.not_finite)}): the verdict is incomplete"
            )
        if self.implausible:
            out.append(
                f"{self.symbol}: {len(self.implausible)} value(s) outside the plausible range "
                f"({', '.join(self.implausible)}): the quantity fails whatever its statistics"
            )
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-able (non-finite numbers as ``None``)."""
        return json_safe(asdict(self))


def _group(key: str, scaled: np.ndarray, scale: float, q: Quantity, ddof: int) -> Group:
    return Group(key, int(scaled.size), *normalised(*scaled_moments(scaled, ddof), scale, q))


def leave_one_out(
    scaled: np.ndarray, groups: np.ndarray, ddof: int
) -> dict[Any, tuple[float, float]]:
    """Mean and standard deviation of ``scaled`` without each group's values: group
    label -> (mean, std); NaN where fewer than ``ddof + 1`` values remain.

    Each from the remaining values themselves (two passes: their mean, then the
    deviations from it), as :func:`railval.method2.score` computes the whole, not by the
    update formula (module docstring), which loses every digit of the rest when one
    section's differences dominate, the very case a diagnosis is for: with one
    difference of 1e10 among differences of order 1, the sum of squares of all is 1e20
    to 16 digits, and the rest's (about 30) is lost in subtracting. n values and G
    sections cost n G operations: nothing next to a run.
    """
    out: dict[Any, tuple[float, float]] = {}
    for label in dict.fromkeys(groups.tolist()):
        rest = scaled[groups != label]
        out[label] = scaled_moments(rest, ddof)
    return out


def diagnose_quantity(q: Quantity, rows: pd.DataFrame, profile: Profile) -> QuantityDiagnosis:
    """:class:`QuantityDiagnosis` of one quantity from its rows of the table.

    Long by reason: the diagnosis's parts (per zone, per section, the outliers, the
    sections to look at first) are built from the same filtered rows."""
    ddof = int(profile.design.std_ddof.value)
    from railval.method2.plausibility import implausible

    rows = rows[rows["zone"].isin(list(q.zones.value))]
    finite = np.isfinite(rows["simulated"]) & np.isfinite(rows["measured"])
    not_finite = tuple(f"{r.section} {r.signal}" for r in rows[~finite].itertuples())
    rows = rows[finite]
    flagged = implausible(q, rows["simulated"].to_numpy()) | implausible(
        q, rows["measured"].to_numpy()
    )
    implausible_rows = tuple(f"{r.section} {r.signal}" for r in rows[flagged].itertuples())
    scale = limit_scale(q.limit_std.value)
    with np.errstate(all="ignore"):  # huge values overflow to inf, as in score()
        differences = (rows["simulated"] - rows["measured"]).to_numpy(dtype=float)
        scaled = differences / scale
    mean, std, nm, ns = normalised(*scaled_moments(scaled, ddof), scale, q)
    sections = rows["section"].astype(str).to_numpy()
    zones = rows["zone"].astype(int).to_numpy()
    signals = rows["signal"].astype(str).to_numpy()
    zone_of = dict(zip(sections.tolist(), zones.tolist(), strict=True))
    influence = []
    for sid, (m_k, s_k) in leave_one_out(scaled, sections, ddof).items():
        _, _, nm_k, ns_k = normalised(m_k, s_k, scale, q)
        influence.append(
            Influence(
                sid,
                int(zone_of[sid]),
                int((sections == sid).sum()),
                nm_k,
                ns_k,
                nm_k - nm,
                ns_k - ns,
            )
        )
    # NaN changes (too few values left) sort last
    influence.sort(key=lambda i: -i.change if math.isfinite(i.change) else math.inf)
    return QuantityDiagnosis(
        quantity=q.id,
        symbol=q.symbol,
        unit=q.unit,
        limit_mean=float(q.limit_mean.value),
        limit_std=float(q.limit_std.value),
        n=int(differences.size),
        mean=mean,
        std=std,
        normalised_mean=nm,
        normalised_std=ns,
        differences=tuple(
            Difference(s, int(z), g, float(a), float(b), float(d))
            for s, z, g, a, b, d in zip(
                sections,
                zones,
                signals,
                rows["simulated"].to_numpy(dtype=float),
                rows["measured"].to_numpy(dtype=float),
                differences,
                strict=True,
            )
        ),
        by_zone=tuple(
            _group(str(z), scaled[zones == z], scale, q, ddof) for z in sorted(set(zones.tolist()))
        ),
        by_signal=tuple(
            _group(g, scaled[signals == g], scale, q, ddof) for g in dict.fromkeys(signals.tolist())
        ),
        influence=tuple(influence),
        not_finite=not_finite,
        implausible=implausible_rows,
    )


def diagnose(table: pd.DataFrame, profile: Profile) -> list[QuantityDiagnosis]:
    """Every quantity of the table that the profile defines, in the profile's order.

    Raises
    ------
    InputError
        The table lacks a column Method 2 needs (as :func:`railval.method2.score`).
    """
    from railval.method2.design import _check_table

    rows = _check_table(table, profile)
    return [
        diagnose_quantity(q, rows[rows["quantity"] == qid], profile)
        for qid, q in profile.quantities.items()
        if (rows["quantity"] == qid).any()
    ]
