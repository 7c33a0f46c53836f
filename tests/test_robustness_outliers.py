"""The section-selection kernel against :func:`railval.method2.score` on pools with
outliers: NaN, +-inf, huge, zero and denormal values, values of every magnitude.

Every enumerated selection of each of 10,000 small random pools is scored both ways; the
kernel's verdict (and its share) must be the verdict of ``score()`` on the same rows.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pandas as pd
import pytest

from railval.method2 import score
from railval.profile import Profile, Sourced, load_profile
from railval.robustness import build_pool, combination_order, run_setting

BASE = load_profile()
OUTLIERS = (1e200, -1e308, 1e308, np.inf, -np.inf, np.nan, 0.0, 5e-324, -2.5e-310, 2.9e229)
COLUMNS = ["section", "zone", "quantity", "signal", "simulated", "measured"]


def _user(value: object) -> Sourced:
    return Sourced(value, "user", "test: design rules relaxed for one-zone pools")


def one_quantity_profile(qid: str, *, ddof: int, exponent: int | None, plausible: bool) -> Profile:
    """The shipped profile reduced to one quantity scored in zone 1, with design rules
    that any selection meets (so the verdict is the statistics' alone); ``exponent``
    scales both limits by 10**exponent (values of every magnitude); without
    ``plausible`` the quantity has no plausibility bounds."""
    q = BASE.quantities[qid]
    changes: dict[str, object] = {"zones": _user([1])}
    if exponent is not None:
        changes["limit_mean"] = _user(q.limit_mean.value * 10.0**exponent)
        changes["limit_std"] = _user(q.limit_std.value * 10.0**exponent)
    if not plausible:
        changes["plausible"] = None
    design = dataclasses.replace(
        BASE.design,
        min_sections_per_zone=_user(1),
        min_signals_per_quantity=_user(1),
        min_values_per_quantity=_user(1),
        std_ddof=_user(ddof),
        equal_sections_per_zone=_user("warning"),
    )
    return dataclasses.replace(
        BASE,
        quantities={qid: dataclasses.replace(q, **changes)},
        design=design,  # type: ignore[arg-type]
    )


def random_pool(rng: np.random.Generator, profile: Profile) -> pd.DataFrame:
    """3-4 sections of 1-3 signals; differences around the limits (so that both
    verdicts occur); with probability 0.15 a value is replaced by an outlier."""
    ((qid, q),) = profile.quantities.items()
    lm, ls = q.limit_mean.value, q.limit_std.value
    sections = int(rng.integers(3, 5))  # 3 or 4 selections of all but one section
    signals = int(rng.integers(1, 4))
    bias = rng.normal(0.0, 0.7) * lm
    # measured values of the limits' magnitude, within the plausible range where it has one
    level = ls if not np.isfinite(q.plausible_range()[1]) else 1.0
    rows = []
    for s in range(sections):
        offset = rng.normal(0.0, 0.5) * lm
        for k in range(signals):
            measured = rng.uniform(0.1, 0.9) * level
            simulated = measured + bias + offset + rng.normal(0.0, 0.8) * ls
            if rng.random() < 0.15:
                value = OUTLIERS[int(rng.integers(len(OUTLIERS)))]
                if rng.random() < 0.5:
                    simulated = value
                else:
                    measured = value
            rows.append((f"S{s}", 1, qid, f"x{k}", simulated, measured))
    return pd.DataFrame(rows, columns=COLUMNS)


def check_pool(table: pd.DataFrame, profile: Profile) -> tuple[int, int]:
    """Kernel and score() on every selection of all sections but one; returns the
    selections that validate and the selections compared."""
    pool = build_pool(table, profile)
    k = pool.sizes[0] - 1
    values: list[np.ndarray] = []
    setting = run_setting(pool, {1: k}, exact=True, values_out=values)
    kernel = np.all(values[0] <= 1.0, axis=(1, 2))
    order = combination_order(pool, [k])
    assert setting.combinations == len(order) == len(kernel)
    expected = []
    for sections in order:
        result = score(table[table["section"].isin(sections)], profile)
        expected.append(result.verdict == "validated")
    assert list(kernel) == expected, (table, order)
    assert setting.share == pytest.approx(np.mean(expected), abs=0)
    return int(np.sum(expected)), len(expected)


pytestmark = pytest.mark.filterwarnings("error")  # no numpy warning may escape


@pytest.mark.slow
def test_kernel_verdicts_equal_score_on_10000_pools_with_outliers() -> None:
    rng = np.random.default_rng(20261217)
    scales = (
        (None, True),
        (None, False),
        (-300, False),
        (-160, False),
        (-5, False),
        (40, False),
        (150, False),
    )
    profiles = {
        (qid, ddof, exponent, plausible): one_quantity_profile(
            qid, ddof=ddof, exponent=exponent, plausible=plausible
        )
        for qid in ("y_q_max", "q_max")
        for ddof in (0, 1)
        for exponent, plausible in scales
    }
    keys = list(profiles)
    validated = compared = 0
    for _ in range(10_000):
        profile = profiles[keys[int(rng.integers(len(keys)))]]
        v, n = check_pool(random_pool(rng, profile), profile)
        validated += v
        compared += n
    assert compared >= 30_000
    assert 0.15 < validated / compared < 0.85  # both verdicts well represented


def test_outlier_fails_every_selection_holding_it_and_no_other() -> None:
    """A simulated Y/Q of 2.9e229 (a wheel load near zero): the pool mean is not
    polluted by it; selections without its section are scored on their own values."""
    profile = one_quantity_profile("y_q_max", ddof=1, exponent=None, plausible=False)
    rows = [(f"S{s}", 1, "y_q_max", f"x{k}", 0.30 + 0.01 * s + 0.002 * k, 0.30)
            for s in range(4) for k in range(2)]  # fmt: skip
    table = pd.DataFrame(rows, columns=COLUMNS)
    table.loc[(table["section"] == "S2") & (table["signal"] == "x1"), "simulated"] = 2.9e229
    pool = build_pool(table, profile)
    assert pool.outliers == ("S2",)
    setting = run_setting(pool, {1: 2}, exact=True)
    # 6 selections, 3 hold S2: exactly the other 3 validate
    assert setting.share == pytest.approx(0.5, abs=0)
    assert setting.failures["y_q_max"]["outlier"] == pytest.approx(0.5, abs=0)
    for sections in itertools.combinations(["S0", "S1", "S3"], 2):
        assert score(table[table["section"].isin(sections)], profile).verdict == "validated"


def test_non_finite_normalised_values_fail_as_in_score() -> None:
    """Differences whose squares overflow (1e160 apart, no plausibility bound): the
    kernel never lets a NaN standard deviation pass."""
    profile = one_quantity_profile("q_max", ddof=1, exponent=None, plausible=False)
    rows = [(f"S{s}", 1, "q_max", "x0", v, 0.0)
            for s, v in enumerate((1e160, -1e160, 1e160, 0.1))]  # fmt: skip
    table = pd.DataFrame(rows, columns=COLUMNS)
    check_pool(table, profile)
    setting = run_setting(build_pool(table, profile), {1: 2}, exact=True)
    assert setting.share == 0.0
