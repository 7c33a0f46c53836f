"""The section-selection study: how often does the Method 2 verdict hold over many
combinations of a case's sections?

After the seed paper "Model validation - a random or a reliable result?" (DynoTRAIN
pools of 25 sections per test zone; 250,000 random combinations per setting; Tables 2
and 3): choose k_z of the n_z sections of each zone z, score every quantity with
EN 14363:2016 Method 2 on the chosen sections only, and count the combinations that
validate.

A combination costs additions only: per section and quantity the differences
(simulation - measurement) over its signals are reduced to sufficient statistics
(count, sum and sum of squares of the differences, shifted by the pool's mean for
accuracy), and, per zone, the sums of every k-subset are precomputed when they fit
(``C(n_z, k_z)`` rows). The compiled kernels (numba, parallel) draw combinations
uniformly (a counter-based random generator: results depend on the seed only, never on
the number of cores) or enumerate them all exactly.

A combination "validates" when every quantity has at least the profile's minimum number
of values and both normalised values are <= 1 (the verdict of
:func:`railval.method2.score` on the same rows; tested combination by combination, also
on pools with NaN, infinite, huge, zero and denormal values). A value with which a
quantity fails whatever else is chosen (not finite, outside the profile's plausibility
bounds, or a difference larger than ``2 (L_mean + sqrt(N) L_std)`` with ``N`` the
quantity's values in the pool: then ``|mean| > L_mean`` or ``std > L_std`` in any
combination holding it) is counted apart as an *outlier* of its section
(:attr:`Pool.stats` column 3): every combination holding it fails that quantity, and the
sums of the other values stay free of overflow and cancellation.
Whether the profile accepts the *selection* (equal sections per zone, >= 3 per zone) is
reported beside it (:attr:`Setting.design_errors`), not mixed into the share.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from numba import njit, prange

from railval.errors import InputError
from railval.io import json_safe
from railval.method2 import COLUMNS
from railval.profile import Profile

DEFAULT_SAMPLES = 250_000  # the seeds' number of random combinations per setting
DEFAULT_EXACT_LIMIT = 2_000_000_000  # combinations enumerated when --exact is not given
TABLE_LIMIT_BYTES = 256 * 2**20  # largest per-zone subset table
EXACT_VALUES_LIMIT = 1_000_000  # combinations whose normalised values are kept exactly
PROGRESS_CHUNK = 1 << 26  # combinations between two progress reports (about 67 million)
EXACT_FORCE_LIMIT = 10_000_000_000  # combinations --exact enumerates without --force
HISTOGRAM_BINS = 1024
MAX_BLOCKS = 64  # blocks of combinations, each with its own histogram
Z95 = 1.959963984540054  # two-sided 95 % normal quantile


@dataclass(frozen=True)
class Pool:
    """The sufficient statistics of a case's sections, ready for the kernels.

    Attributes
    ----------
    quantities
        Profile ids, in profile order.
    zones
        Zone numbers, ascending.
    sections
        Section ids per zone.
    stats
        ``[section, quantity, 4]``: count, sum and sum of squares of the shifted
        differences, and the count of outlier values (not in the sums), sections in
        zone order.
    shift
        Per quantity the mean difference of the pool's values that are not outliers,
        subtracted before summing. [scale]
    limits
        ``[quantity, 2]``: validation limits of the mean and the standard deviation,
        in units of ``scale``.
    scale
        Per quantity the power of two nearest above its std limit, the unit of
        ``stats``, ``shift`` and ``limits`` (an exact scaling, as in
        :func:`railval.method2.score`: no underflow or overflow at any magnitude). [unit]
    outliers
        Sections holding an outlier value (see the module's docstring): kept in the
        pool, failing their quantity in every combination that chooses them.
    """

    quantities: tuple[str, ...]
    zones: tuple[int, ...]
    sections: tuple[tuple[str, ...], ...]
    stats: np.ndarray
    shift: np.ndarray
    limits: np.ndarray
    ddof: int
    min_values: int
    outliers: tuple[str, ...] = ()
    scale: np.ndarray = field(default_factory=lambda: np.ones(0))

    @property
    def sizes(self) -> tuple[int, ...]:
        """Sections per zone."""
        return tuple(len(s) for s in self.sections)


def build_pool(table: pd.DataFrame, profile: Profile) -> Pool:
    """Reduce a tidy characteristic-value table (as :func:`railval.method2.score` takes)
    to per-section sufficient statistics.

    Values that make their quantity fail in any combination (missing, not finite,
    implausible, or too far off; see the module's docstring) are counted apart per
    section; those sections stay in the pool (:attr:`Pool.outliers`).

    Raises
    ------
    InputError
        Missing columns, rows without a zone or with a zone the profile does not
        define, a section in two zones, unknown quantities.
    """
    from railval.method2.score import limit_scale

    rows = _checked_rows(table, profile)
    quantities = tuple(q for q in profile.quantities if q in set(rows["quantity"]))
    # each quantity only in its profile zones, as Method 2 scores it
    keep = np.array(
        [
            z in profile.quantities[q].zones.value
            for q, z in zip(rows["quantity"], rows["zone"], strict=True)
        ],
        dtype=bool,
    )
    rows = rows[keep]
    scale = np.array([limit_scale(profile.quantities[q].limit_std.value) for q in quantities])
    outlier, difference = _outliers(rows, quantities, profile, scale)
    zones = tuple(sorted(set(rows["zone"])))
    sections = tuple(
        tuple(sorted(set(rows.loc[rows["zone"] == z, "section"].astype(str)))) for z in zones
    )
    order = [s for zone_sections in sections for s in zone_sections]
    index = {s: i for i, s in enumerate(order)}
    q_index = {q: i for i, q in enumerate(quantities)}
    section_at = rows["section"].astype(str).map(index).to_numpy(dtype=np.int64)
    quantity_at = rows["quantity"].astype(str).map(q_index).to_numpy(dtype=np.int64)
    clean = np.where(outlier, 0.0, difference)
    shift = np.zeros(len(quantities))
    for i in range(len(quantities)):
        mine = (quantity_at == i) & ~outlier
        shift[i] = float(clean[mine].mean()) if mine.any() else 0.0
    shifted = np.where(outlier, 0.0, clean - shift[quantity_at])
    cells = section_at * len(quantities) + quantity_at
    size = len(order) * len(quantities)
    stats = np.zeros((len(order), len(quantities), 4))
    shape = stats.shape[:2]
    stats[..., 0] = np.bincount(cells, (~outlier).astype(float), minlength=size).reshape(shape)
    stats[..., 1] = np.bincount(cells, shifted, minlength=size).reshape(shape)
    stats[..., 2] = np.bincount(cells, shifted**2, minlength=size).reshape(shape)
    stats[..., 3] = np.bincount(cells, outlier.astype(float), minlength=size).reshape(shape)
    limits = np.array(
        [
            [profile.quantities[q].limit_mean.value, profile.quantities[q].limit_std.value]
            for q in quantities
        ],
        dtype=float,
    ).reshape(-1, 2) / scale.reshape(-1, 1)
    return Pool(
        quantities=quantities,
        zones=zones,
        sections=sections,
        stats=stats,
        shift=shift,
        limits=limits,
        ddof=int(profile.design.std_ddof.value),
        min_values=int(profile.design.min_values_per_quantity.value),
        outliers=tuple(sorted(set(rows.loc[outlier, "section"].astype(str)))),
        scale=scale,
    )


def _checked_rows(table: pd.DataFrame, profile: Profile) -> pd.DataFrame:
    """The table's rows with numeric zones and values and their differences; every
    problem (columns, zones, quantities, a section in two zones) refused at once."""
    missing = [c for c in COLUMNS if c not in table.columns]
    if missing:
        raise InputError(f"characteristic-value table lacks column(s) {', '.join(missing)}")
    rows = table.loc[:, list(COLUMNS)].copy()
    rows["zone"] = pd.to_numeric(rows["zone"], errors="coerce")
    rows["simulated"] = pd.to_numeric(rows["simulated"], errors="coerce").astype(float)
    rows["measured"] = pd.to_numeric(rows["measured"], errors="coerce").astype(float)
    with np.errstate(all="ignore"):
        rows["difference"] = rows["simulated"] - rows["measured"]
    problems = []
    if rows["zone"].isna().any():
        problems.append("rows without a numeric zone")
    else:
        undefined = sorted(set(rows["zone"]) - set(profile.zones))
        problems += [
            f"zone {z:g} is not a zone of profile {profile.id} (sections "
            f"{', '.join(sorted(set(rows.loc[rows['zone'] == z, 'section'].astype(str))))})"
            for z in undefined
        ]
    unknown = sorted(set(rows["quantity"]) - set(profile.quantities))
    problems += [f"quantity '{q}' is not in profile {profile.id}" for q in unknown]
    zones_of = rows.groupby("section")["zone"].nunique()
    problems += [f"section {s} appears in more than one zone" for s in zones_of[zones_of > 1].index]
    if problems:
        raise InputError(
            "the characteristic values cannot be used for the study", problems=problems
        )
    rows["zone"] = rows["zone"].astype(int)
    return rows


def _outliers(
    rows: pd.DataFrame, quantities: tuple[str, ...], profile: Profile, scale: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Which values make their quantity fail in every combination (not finite,
    implausible, or a difference beyond 2 (L_mean + sqrt(N) L_std)), and the differences
    divided by their quantity's limit scale."""
    from railval.method2.plausibility import implausible

    outlier = np.zeros(len(rows), dtype=bool)
    difference = rows["difference"].to_numpy(dtype=float, copy=True)
    for i, q in enumerate(quantities):
        at = (rows["quantity"] == q).to_numpy()
        spec = profile.quantities[q]
        with np.errstate(all="ignore"):
            difference[at] /= scale[i]
            bound = 2.0 * (spec.limit_mean.value + math.sqrt(at.sum()) * spec.limit_std.value)
            far = ~(np.abs(difference[at]) <= bound / scale[i])
        outlier[at] = (
            far
            | implausible(spec, rows.loc[at, "simulated"].to_numpy())
            | implausible(spec, rows.loc[at, "measured"].to_numpy())
        )
    return outlier, difference


# -- compiled kernels ---------------------------------------------------------------------


@njit(inline="always", cache=True)
def _splitmix(x):  # type: ignore[no-untyped-def]
    x = (x + np.uint64(0x9E3779B97F4A7C15)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    z = x
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(inline="always", cache=True)
def _uniform_index(key, m):  # type: ignore[no-untyped-def]
    """An integer uniform in [0, m) from the 64-bit key (53 random bits; m < 2^40)."""
    u = float(_splitmix(key) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    k = int(u * m)
    return min(k, m - 1)


@njit(inline="always", cache=True)
def _judge(acc, shift, inverse, ddof, min_values, norm, fails, collect):  # type: ignore[no-untyped-def]
    """True when every quantity passes; failures counted per quantity and kind (mean,
    std, too few values, outlier). With ``collect``, the normalised mean and std per
    quantity go into ``norm``; without, the std is compared squared (no square root).
    Every comparison is written so that NaN fails (``not x <= 1``), as in
    :func:`railval.method2.score`, where a value that is not finite never passes."""
    ok = True
    for q in range(acc.shape[0]):
        if acc[q, 3] > 0.0:  # an outlier: fails whatever else was chosen
            norm[q, 0] = np.inf
            norm[q, 1] = np.inf
            fails[q, 3] += 1
            ok = False
            continue
        n = acc[q, 0]
        if n < min_values or n <= ddof:
            norm[q, 0] = np.inf
            norm[q, 1] = np.inf
            fails[q, 2] += 1
            ok = False
            continue
        m = acc[q, 1] / n
        var = (acc[q, 2] - acc[q, 1] * m) / (n - ddof)
        if var < 0.0:
            var = 0.0
        nm = abs(m + shift[q]) * inverse[q, 0]
        if collect:
            ns = math.sqrt(var) * inverse[q, 1]
            norm[q, 0] = nm
            norm[q, 1] = ns
            failed_std = not ns <= 1.0
        else:
            failed_std = not var * inverse[q, 1] * inverse[q, 1] <= 1.0
        if not nm <= 1.0:
            fails[q, 0] += 1
            ok = False
        if failed_std:
            fails[q, 1] += 1
            ok = False
    return ok


@njit(parallel=True, cache=True)
def _run_blocks(  # type: ignore[no-untyped-def]
    tables,
    offsets,
    counts,
    shift,
    limits,
    ddof,
    min_values,
    seed,
    first,
    total,
    block,
    exact,
    keep,
    values,
    hi,
    hist,
    validated,
    fails,
    maxima,
    picks,
):
    """Combinations ``first .. first + total - 1`` in blocks of ``block``.

    tables: concatenated per-zone subset tables [rows, Q, 4] (zone z at offsets[z], with
    counts[z] rows); a combination picks one row per zone: drawn (exact False) or the
    mixed-radix digits of its index (exact True). With ``picks`` (non-empty), tables are
    the sections' own statistics instead (zone z at offsets[z], counts[z] sections) and
    each combination draws picks[z] distinct sections per zone (a partial Fisher-Yates
    shuffle): for subset tables too large to hold. Per block: validated count, per quantity
    failures (mean, std, too few values), maxima; values kept when ``keep``, else
    histograms over [0, hi).
    """
    n_blocks = (total + block - 1) // block
    nz = counts.size
    nq = shift.size
    nb = hist.shape[3] if hist.ndim == 4 else 1
    scale = nb / hi  # histogram bins per unit of normalised value
    inverse = 1.0 / limits
    collect = keep or nb > 1
    salt = np.uint64(seed) * np.uint64(0x100000001B3)
    direct = picks.size > 0
    stride = np.uint64(nz * (picks.max() if direct else 1))
    for b in prange(n_blocks):
        acc = np.zeros((nq, 4))
        norm = np.zeros((nq, 2))
        order = np.empty(counts.max(), dtype=np.int64)
        lo = b * block
        up = min(total, lo + block)
        for i in range(lo, up):
            c = first + i
            rest = c
            if direct:
                acc[:, :] = 0.0
                for z in range(nz):
                    n = counts[z]
                    for j in range(n):
                        order[j] = j
                    for j in range(picks[z]):
                        key = salt ^ (np.uint64(c) * stride + np.uint64(z * picks.max() + j))
                        r = j + _uniform_index(key, n - j)
                        chosen = order[r]
                        order[r] = order[j]
                        order[j] = chosen
                        acc += tables[offsets[z] + chosen]
            else:
                for z in range(nz):
                    if exact:
                        row = rest % counts[z]
                        rest //= counts[z]
                    else:
                        key = salt ^ (np.uint64(c) * np.uint64(nz) + np.uint64(z))
                        row = _uniform_index(key, counts[z])
                    t = tables[offsets[z] + row]
                    if z == 0:
                        acc[:, :] = t
                    else:
                        acc += t
            if _judge(acc, shift, inverse, ddof, min_values, norm, fails[b], collect):
                validated[b] += 1
            if not collect:
                continue
            for q in range(nq):
                for k in range(2):
                    v = norm[q, k]
                    if v > maxima[b, q, k]:
                        maxima[b, q, k] = v
                    if keep:
                        values[i, q, k] = v
                    else:
                        j = int(v * scale[q, k]) if v < hi[q, k] else nb - 1
                        hist[b, q, k, j] += 1


def combination_order(pool: Pool, per_zone: Sequence[int]) -> list[tuple[str, ...]]:
    """The sections of every combination in the kernels' enumeration order: zone subsets
    in :func:`itertools.combinations` order, the first zone's subset changing fastest."""
    subsets = [
        list(itertools.combinations(s, k)) for s, k in zip(pool.sections, per_zone, strict=True)
    ]
    return [
        tuple(itertools.chain.from_iterable(reversed(combo)))
        for combo in itertools.product(*reversed(subsets))
    ]


def _subset_table(stats: np.ndarray, k: int) -> np.ndarray:
    """Sums of the statistics over every k-subset of a zone's sections, in the order of
    :func:`itertools.combinations`."""
    n = stats.shape[0]
    rows = math.comb(n, k)
    subsets = np.fromiter(
        itertools.chain.from_iterable(itertools.combinations(range(n), k)),
        dtype=np.int64,
        count=rows * k,
    ).reshape(rows, k)
    # summed member by member: at most two tables in memory (``stats[subsets]`` would
    # hold k of them, 1.3 GB for 7 of 25 sections)
    table = stats[subsets[:, 0]]
    for j in range(1, k):
        table += stats[subsets[:, j]]
    return table


# -- the study ------------------------------------------------------------------------------


@dataclass(frozen=True)
class BoxStats:
    """Box-plot statistics of one normalised value over the combinations. [-]"""

    minimum: float
    q1: float
    median: float
    q3: float
    maximum: float
    whisker_low: float
    whisker_high: float
    exact: bool
    resolution: float  # half a histogram bin when not exact, else 0


@dataclass(frozen=True)
class Setting:
    """The result of one selection setting (k sections per zone).

    Attributes
    ----------
    per_zone
        Sections chosen per zone.
    combinations
        Number of distinct combinations, exact.
    evaluated
        Combinations scored (all of them when ``exact``).
    exact
        Enumerated (True) or sampled uniformly (False).
    share
        Share of evaluated combinations that validate. [-]
    ci_low, ci_high
        95 % Wilson interval of the share (equal to ``share`` when exact). [-]
    failures
        Per quantity: shares of combinations failing on the mean, on the standard
        deviation, with too few values, and on an outlier value (``outlier``: one not
        finite, implausible or too far off, with which no combination can pass). [-]
    box
        Per quantity and ``"mean"``/``"std"``: box-plot statistics of the normalised
        values (empty when not collected).
    design_errors
        What the profile's design rules say of such a selection (e.g. unequal sections
        per zone: the verdict would be ``incomplete``).
    """

    per_zone: dict[int, int]
    combinations: int
    evaluated: int
    exact: bool
    seed: int | None
    share: float
    ci_low: float
    ci_high: float
    failures: dict[str, dict[str, float]]
    box: dict[str, dict[str, BoxStats]]
    design_errors: tuple[str, ...] = ()

    def causes(self, symbols: Mapping[str, str], n: int = 3) -> list[tuple[float, str, str]]:
        """The ``n`` most frequent failures: (share, quantity symbol, mean/std/...)."""
        return sorted(
            (
                (share, symbols[q], kind)
                for q, kinds in self.failures.items()
                for kind, share in kinds.items()
                if share > 0
            ),
            reverse=True,
        )[:n]

    @property
    def label(self) -> str:
        """``3`` for 3 per zone, ``1: 5, 2-4: 3`` style otherwise."""
        counts = list(self.per_zone.values())
        if len(set(counts)) == 1:
            return str(counts[0])
        return ", ".join(f"{z}: {k}" for z, k in self.per_zone.items())


@dataclass(frozen=True)
class Study:
    """Every setting of one case, and the full case's own margin."""

    name: str
    quantities: tuple[str, ...]
    symbols: dict[str, str]
    pool_sizes: dict[int, int]
    full_margin: float
    settings: tuple[Setting, ...] = field(default_factory=tuple)
    outliers: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (counts as exact integers)."""
        return json_safe(asdict(self))


def combinations_count(sizes: Sequence[int], per_zone: Sequence[int]) -> int:
    """Number of combinations choosing ``per_zone[z]`` of ``sizes[z]`` in each zone."""
    return math.prod(math.comb(n, k) for n, k in zip(sizes, per_zone, strict=True))


def wilson(successes: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial share."""
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    denominator = 1.0 + Z95**2 / n
    centre = (p + Z95**2 / (2 * n)) / denominator
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / denominator
    return (max(0.0, centre - half), min(1.0, centre + half))


def _box_exact(values: np.ndarray) -> BoxStats:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return BoxStats(*(math.inf,) * 7, exact=True, resolution=0.0)
    q1, median, q3 = np.percentile(finite, [25, 50, 75])
    iqr = q3 - q1
    low = float(finite[finite >= q1 - 1.5 * iqr].min())
    high = float(finite[finite <= q3 + 1.5 * iqr].max())
    return BoxStats(
        float(finite.min()),
        float(q1),
        float(median),
        float(q3),
        float(values.max()),
        low,
        high,
        True,
        0.0,
    )


def _box_histogram(counts: np.ndarray, hi: float, maximum: float) -> BoxStats:
    width = hi / counts.size
    total = counts.sum()
    cdf = np.cumsum(counts)

    def quantile(p: float) -> float:
        j = int(np.searchsorted(cdf, p * total, side="left"))
        return (j + 0.5) * width

    q1, median, q3 = quantile(0.25), quantile(0.5), quantile(0.75)
    iqr = q3 - q1
    occupied = np.flatnonzero(counts)
    centres = (occupied + 0.5) * width
    low_c = centres[centres >= q1 - 1.5 * iqr]
    high_c = centres[centres <= q3 + 1.5 * iqr]
    return BoxStats(
        float(centres[0]),
        q1,
        median,
        q3,
        float(maximum),
        float(low_c[0]) if low_c.size else q1,
        float(high_c[-1]) if high_c.size else q3,
        False,
        width / 2,
    )


def run_setting(
    pool: Pool,
    per_zone: Mapping[int, int],
    *,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    exact: bool | None = None,
    exact_limit: int = DEFAULT_EXACT_LIMIT,
    design_errors: Sequence[str] = (),
    values_out: list[np.ndarray] | None = None,
    box: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> Setting:
    """Score ``samples`` uniformly drawn combinations (or all of them) of one setting.

    Parameters
    ----------
    pool
        From :func:`build_pool`.
    per_zone
        Sections to choose per zone, for every zone of the pool.
    samples, seed
        Random combinations and the seed (results depend on the seed only).
    exact
        ``True``: enumerate every combination; ``None``: enumerate when there are at
        most ``exact_limit``; ``False``: always sample.
    box
        Collect the box-plot statistics (the normalised values' quartiles); without,
        only the verdicts and failure counts (about twice as fast).
    values_out
        When given (and at most 1,000,000 combinations are evaluated), receives the
        normalised values ``[combination, quantity, mean/std]``; enumerated
        combinations in the order of :func:`itertools.product` over each zone's
        :func:`itertools.combinations` (:func:`combination_order`).
    progress
        Called as ``progress(done, total)`` after each chunk of combinations (chunks of
        ``PROGRESS_CHUNK``; one chunk when the values are kept).

    Raises
    ------
    InputError
        A zone without a count, or more sections asked for than the zone has.

    Long by reason: it allocates the compiled kernel's working arrays once for all
    blocks and reads them back into the result; split, they would travel between
    functions by the dozen (they are the kernel's arguments).
    """
    ks = _counts(pool, per_zone)
    total_combinations = combinations_count(pool.sizes, ks)
    nq = len(pool.quantities)
    layout = _layout(pool, ks, total_combinations, exact, exact_limit)
    exact = layout.exact
    evaluated = total_combinations if exact else int(samples)
    if exact and evaluated > 2**62:
        raise InputError(f"{evaluated} combinations are too many to enumerate")
    block = max(65_536, -(-evaluated // MAX_BLOCKS))
    n_blocks = -(-evaluated // block)
    keep = box and evaluated <= EXACT_VALUES_LIMIT
    validated = np.zeros(n_blocks, dtype=np.int64)
    fails = np.zeros((n_blocks, nq, 4), dtype=np.int64)
    maxima = np.zeros((n_blocks, nq, 2))
    values = np.zeros((evaluated if keep else 1, nq, 2))
    hi = np.ones((nq, 2))
    hist = np.zeros((1, 1, 1, 1), dtype=np.int64)  # no histograms

    def kernel(total, block, keep, values, hi, hist, validated, fails, maxima, first=0):  # type: ignore[no-untyped-def]
        _run_blocks(layout.tables, layout.offsets, layout.counts, pool.shift, pool.limits,
                    pool.ddof, pool.min_values, seed, first, total, block, exact, keep, values,
                    hi, hist, validated, fails, maxima, layout.picks)  # fmt: skip

    if box and not keep:
        # the histogram range from a pilot of the first block's combinations
        pilot = min(evaluated, 65_536)
        pilot_values = np.zeros((pilot, nq, 2))
        kernel(pilot, pilot, True, pilot_values, hi, hist, np.zeros(1, np.int64),
               np.zeros((1, nq, 4), np.int64), np.zeros((1, nq, 2)))  # fmt: skip
        finite = np.where(np.isfinite(pilot_values), pilot_values, 0.0)
        hi = np.maximum(2.0, 1.5 * finite.max(axis=0))
        hist = np.zeros((n_blocks, nq, 2, HISTOGRAM_BINS), dtype=np.int64)
    if keep or progress is None or evaluated <= PROGRESS_CHUNK:
        kernel(evaluated, block, keep, values, hi, hist, validated, fails, maxima)
        if progress is not None:
            progress(evaluated, evaluated)
    else:  # in chunks, each with its own blocks, summed: the same counts
        _in_chunks(kernel, evaluated, nq, values, hi, hist, validated, fails, maxima, progress)
    if values_out is not None and keep:
        values_out.append(values)
    n_valid = int(validated.sum())
    share = n_valid / evaluated
    ci = (share, share) if exact else wilson(n_valid, evaluated)
    fail_totals = fails.sum(axis=0)
    failures = {
        q: {
            "mean": float(fail_totals[i, 0] / evaluated),
            "std": float(fail_totals[i, 1] / evaluated),
            "too_few_values": float(fail_totals[i, 2] / evaluated),
            "outlier": float(fail_totals[i, 3] / evaluated),
        }
        for i, q in enumerate(pool.quantities)
    }
    boxes: dict[str, dict[str, BoxStats]] = {}
    if keep:
        for i, q in enumerate(pool.quantities):
            boxes[q] = {name: _box_exact(values[:, i, k]) for k, name in enumerate(("mean", "std"))}
    elif box:
        boxes = _histogram_boxes(pool, hist, hi, maxima.max(axis=0))
    return Setting(
        per_zone=dict(zip(pool.zones, ks, strict=True)),
        combinations=total_combinations,
        evaluated=evaluated,
        exact=bool(exact),
        seed=None if exact else seed,
        share=share,
        ci_low=ci[0],
        ci_high=ci[1],
        failures=failures,
        box=boxes,
        design_errors=tuple(design_errors),
    )


def _counts(pool: Pool, per_zone: Mapping[int, int]) -> list[int]:
    """Sections to choose in each of the pool's zones, checked."""
    ks = []
    for zone, size in zip(pool.zones, pool.sizes, strict=True):
        k = per_zone.get(zone)
        if k is None:
            raise InputError(f"no number of sections given for zone {zone}")
        if not 1 <= k <= size:
            raise InputError(f"zone {zone} has {size} section(s); cannot choose {k}")
        ks.append(int(k))
    return ks


@dataclass(frozen=True)
class _Layout:
    """What the kernel draws from: each zone's table of subset statistics (one row per
    combination of the zone's sections, where they fit in memory) or the sections
    themselves (``picks``: how many to draw per zone), and whether to enumerate."""

    tables: np.ndarray
    offsets: np.ndarray
    counts: np.ndarray
    picks: np.ndarray
    exact: bool


def _layout(pool: Pool, ks: list[int], total: int, exact: bool | None, exact_limit: int) -> _Layout:
    nq = len(pool.quantities)
    starts = np.cumsum([0, *pool.sizes])
    table_rows = [math.comb(n, k) for n, k in zip(pool.sizes, ks, strict=True)]
    fits = sum(table_rows) * nq * 4 * 8 <= TABLE_LIMIT_BYTES
    if exact is None:
        exact = fits and total <= exact_limit
    if fits:
        tables = np.concatenate(
            [_subset_table(pool.stats[starts[z] : starts[z + 1]], k) for z, k in enumerate(ks)]
        )
        offsets = np.cumsum([0, *table_rows[:-1]]).astype(np.int64)
        counts = np.array(table_rows, dtype=np.int64)
        return _Layout(tables, offsets, counts, np.zeros(0, dtype=np.int64), bool(exact))
    if exact:
        raise InputError(
            f"{total:,} combinations of {ks} of {list(pool.sizes)} sections are "
            "too many to enumerate; sample them instead"
        )
    # draw the sections of each combination directly
    return _Layout(
        pool.stats,
        starts[:-1].astype(np.int64),
        np.array(pool.sizes, dtype=np.int64),
        np.array(ks, dtype=np.int64),
        False,
    )


def _in_chunks(
    kernel: Callable[..., None],
    evaluated: int,
    nq: int,
    values: np.ndarray,
    hi: np.ndarray,
    hist: np.ndarray,
    validated: np.ndarray,
    fails: np.ndarray,
    maxima: np.ndarray,
    progress: Callable[[int, int], None],
) -> None:
    """The kernel over chunks of ``PROGRESS_CHUNK`` combinations, each with its own
    blocks, summed into the first block's counts (the same totals), with ``progress``
    after each."""
    chunk_block = max(65_536, -(-PROGRESS_CHUNK // MAX_BLOCKS))
    for first in range(0, evaluated, PROGRESS_CHUNK):
        size = min(PROGRESS_CHUNK, evaluated - first)
        nb = -(-size // chunk_block)
        v, f = np.zeros(nb, np.int64), np.zeros((nb, nq, 4), np.int64)
        m = np.zeros((nb, nq, 2))
        h = (
            np.zeros((nb, *hist.shape[1:]), np.int64)
            if hist.ndim == 4 and hist.shape[3] > 1
            else hist
        )
        kernel(size, chunk_block, False, values, hi, h, v, f, m, first)
        validated[0] += v.sum()
        fails[0] += f.sum(axis=0)
        maxima[0] = np.maximum(maxima[0], m.max(axis=0))
        if h is not hist:
            hist[0] += h.sum(axis=0)
        progress(first + size, evaluated)


def _histogram_boxes(
    pool: Pool, hist: np.ndarray, hi: np.ndarray, top: np.ndarray
) -> dict[str, dict[str, BoxStats]]:
    """The box-plot statistics of each quantity's normalised mean and std from the
    blocks' histograms (``hi``: their ranges; ``top``: the largest values seen)."""
    totals = hist.sum(axis=0)
    return {
        q: {
            name: _box_histogram(totals[i, k], float(hi[i, k]), float(top[i, k]))
            for k, name in enumerate(("mean", "std"))
        }
        for i, q in enumerate(pool.quantities)
    }


def enumeration_rate(pool: Pool, per_zone: Mapping[int, int], seconds: float = 0.3) -> float:
    """Combinations per second this machine scores for one setting (verdicts only),
    measured on sampled combinations for about ``seconds``: the basis of the time
    estimate ``--exact`` states before it starts."""
    import time

    n = 1 << 16
    run_setting(pool, per_zone, samples=n, exact=False, box=False)  # compiled, warm
    while True:
        began = time.perf_counter()
        run_setting(pool, per_zone, samples=n, exact=False, box=False)
        spent = time.perf_counter() - began
        if spent >= seconds or n >= 1 << 26:
            return n / max(spent, 1e-9)
        n *= 4


def selection_design(pool: Pool, profile: Profile, per_zone: Mapping[int, int]) -> list[str]:
    """What the profile's design rules say of choosing ``per_zone`` sections per zone:
    the reasons such a selection would be ``incomplete`` (empty when it is a valid
    Method 2 design)."""
    design = profile.design
    problems = []
    low = [z for z, k in per_zone.items() if k < design.min_sections_per_zone.value]
    if low:
        problems.append(
            f"zone(s) {', '.join(map(str, low))} with fewer than "
            f"{design.min_sections_per_zone.value} sections"
        )
    if len(set(per_zone.values())) > 1 and design.equal_sections_per_zone.value == "error":
        problems.append("unequal sections per zone (the profile requires equal numbers)")
    return problems


def study(
    table: pd.DataFrame,
    profile: Profile,
    settings: Sequence[Mapping[int, int]],
    *,
    name: str = "",
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    exact: bool | None = None,
    exact_limit: int = DEFAULT_EXACT_LIMIT,
    mapper: Callable[[Callable[[Any], Setting], list[Any]], Iterable[Setting]] | None = None,
    progress: Callable[[Mapping[int, int], int, int], None] | None = None,
) -> Study:
    """Run :func:`run_setting` for every setting on one case's characteristic values.

    ``mapper(function, jobs)`` runs the settings elsewhere, e.g. one per Dask worker
    (:func:`railval.execution.dask.dask_map`); results are identical wherever they run
    (the combinations depend on the seed only). Default: here, one after the other, each
    setting on all cores; ``progress(setting, done, total)`` is called as its
    combinations are scored (here only).

    ``full_margin`` is 1 minus the largest normalised value of the full pool (Method 2 on
    every section of the pool): negative when it fails, ``-inf`` when a normalised
    value is not finite.
    """
    from railval.method2 import score

    pool = build_pool(table, profile)
    full = score(table, profile)
    largest = max(
        (
            max(v if math.isfinite(v) else math.inf for v in (q.normalised_mean, q.normalised_std))
            for q in full.quantities
        ),
        default=math.nan,
    )
    jobs = [(dict(setting), selection_design(pool, profile, setting)) for setting in settings]
    run = functools.partial(
        _run_job, pool, samples=samples, seed=seed, exact=exact, exact_limit=exact_limit
    )
    if mapper is not None:
        results = tuple(mapper(run, jobs))
    else:
        results = tuple(
            run(
                job,
                progress=None if progress is None else functools.partial(progress, job[0]),
            )
            for job in jobs
        )
    return Study(
        name=name,
        quantities=pool.quantities,
        symbols={q: profile.quantities[q].symbol for q in pool.quantities},
        pool_sizes=dict(zip(pool.zones, pool.sizes, strict=True)),
        full_margin=1.0 - largest,
        settings=results,
        outliers=pool.outliers,
    )


def _run_job(pool: Pool, job: tuple[dict[int, int], list[str]], **options: Any) -> Setting:
    setting, design_errors = job
    return run_setting(pool, setting, design_errors=design_errors, **options)


def balanced_setting(pool: Pool, k: int | None = None) -> dict[int, int]:
    """``k`` sections in every zone; without ``k``: 3 (Method 2's minimum and the seeds'
    basic setting) when every zone has at least 3, else the smallest zone's count."""
    smallest = min(pool.sizes)
    k = k if k is not None else (3 if smallest >= 3 else smallest)
    return {z: min(k, n) for z, n in zip(pool.zones, pool.sizes, strict=True)}
