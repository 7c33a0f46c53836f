"""Plausible ranges of a case's inputs: values outside them are refused by ``case check``
(exit 2) before anything is simulated, never run into a result.

They catch typing errors and unit mistakes (a speed in m/h, a curvature in 1/mm), not
the limits of a standard; each is data with a status and a source (``docs/sources.md``)
and all are ``provisional``: railval's engineering choice, stated so.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Plausible:
    """The closed range ``low`` .. ``high`` [unit] of an input, with its source."""

    low: float
    high: float
    unit: str
    source: str
    status: str = "provisional"

    def holds(self, value: float) -> bool:
        """True for a number inside the range (False for NaN)."""
        return self.low <= value <= self.high

    def describe(self) -> str:
        """``0 .. 600 km/h``."""
        return f"{self.low:g} .. {self.high:g} {self.unit}".rstrip()


PLAUSIBLE = {
    "speed_kmh": Plausible(
        0.5,
        600.0,
        "km/h",
        "[railval] choice: above the highest speed a railway vehicle has run on rails "
        "(574.8 km/h, TGV V150, 2007); below 0.5 km/h a section's time axis is no test run",
    ),
    "abs_radius_m": Plausible(
        50.0,
        float("inf"),
        "m",
        "[railval] choice: well below the tightest curves of on-track tests (EN 14363's "
        "zone 4 of the running tests starts at 250 m; its test for safety against "
        "derailment on twisted track uses about 150 m)",
    ),
    "abs_cant_mm": Plausible(
        0.0,
        250.0,
        "mm",
        "[railval] choice: above the largest cant of standard-gauge lines (EN 13803 "
        "allows at most about 180 to 200 mm)",
    ),
    "abs_curvature_1_m": Plausible(
        0.0,
        0.02,
        "1/m",
        "[railval] choice: 1 / 50 m, the curvature of the tightest plausible radius (as "
        "abs_radius_m)",
    ),
    "abs_cant_rad": Plausible(
        0.0,
        0.17,
        "rad",
        "[railval] choice: 250 mm over 1.5 m between the rails (as abs_cant_mm)",
    ),
    "abs_irregularity_m": Plausible(
        0.0,
        0.1,
        "m",
        "[railval] choice: track irregularities (alignment, level, cross level, gauge) "
        "beyond 100 mm are far beyond any maintenance limit (EN 13848-5's immediate-action "
        "limits are some tens of millimetres): a unit mistake, not a track",
    ),
    "output_rate_hz": Plausible(
        10.0,
        10_000.0,
        "Hz",
        "[railval] choice: EN 14363's filters need at most a few hundred Hz; 10 kHz "
        "keeps a section's outputs within memory",
    ),
    "lead_m": Plausible(
        0.0,
        5_000.0,
        "m",
        "[railval] choice: a lead-in or lead-out settles the vehicle or takes the filters' "
        "transients; 5 km is minutes of running at line speed",
    ),
    "samples_per_run": Plausible(
        2.0,
        2_000_000.0,
        "",
        "[railval] choice: a section's simulated run (lead-in, section and lead-out at "
        "output_rate_hz); 2 million samples of each output are some tens of MB per "
        "output: beyond, lower output_rate_hz or split the section",
    ),
}

# the track channels' ranges (track files), by channel
TRACK_CHANNEL_RANGE = {
    "curvature": "abs_curvature_1_m",
    "cant": "abs_cant_rad",
    "lateral_alignment": "abs_irregularity_m",
    "vertical_level": "abs_irregularity_m",
    "cross_level": "abs_irregularity_m",
    "gauge_deviation": "abs_irregularity_m",
}
