"""Plausibility of characteristic values and measured samples.

A profile may give each quantity a plausible range of its characteristic value
(``plausible.characteristic``, in the quantity's unit) and of a raw signal sample
(``plausible.signal``, in its signal unit); the shipped bounds are provisional physical
limits (a processed Y/Q beyond Nadal's limit means a lifted wheel, a force beyond four
static wheel loads a unit or scaling error), stated with their sources in the profile.

A characteristic value that is not finite or outside its range is *implausible*: Method 2
flags it with its section and signal (finding ``implausible_value``) and the verdict can
never be ``validated`` while one is present (:func:`railval.method2.score`); the
section-selection study counts it as an outlier that fails every combination holding it.
A measured sample outside its signal range is an input error (exit 2).
"""

from __future__ import annotations

import numpy as np

from railval.profile import Quantity


def implausible(quantity: Quantity, values: np.ndarray) -> np.ndarray:
    """True where a characteristic value is not finite or outside the quantity's
    plausible range (NaN is implausible)."""
    low, high = quantity.plausible_range()
    v = np.asarray(values, dtype=float)
    with np.errstate(invalid="ignore"):
        return ~((v >= low) & (v <= high))


def implausible_samples(quantity: Quantity, values: np.ndarray) -> np.ndarray:
    """True where a raw signal sample (in ``quantity.signal_unit``) is not finite or
    outside the quantity's plausible signal range."""
    low, high = quantity.signal_plausible_range()
    v = np.asarray(values, dtype=float)
    with np.errstate(invalid="ignore"):
        return ~((v >= low) & (v <= high))
