"""The case as railval holds it inside: frozen dataclasses, units in the names.

Built once by :func:`railval.case.load_case` from ``case.toml`` and ``sections.csv``;
nothing downstream reads a case file again except the section data files, through the
paths :class:`Case` gives (always inside the case folder).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from railval.errors import InputError
from railval.profile import Profile

SECTION_COLUMNS = ("id", "zone", "start_m", "end_m", "speed_kmh", "radius_m", "cant_mm")
START_PREFIX = "start:"  # sections.csv columns giving per-section FMU start values
DATA_SUFFIXES = (".parquet", ".csv", ".mf4")  # track and measured files, in this order


class CaseError(InputError):
    """A case folder cannot be used; ``problems`` lists every problem found."""


@dataclass(frozen=True)
class SignalSpec:
    """How one signal is obtained from the FMU and from the measurement.

    The simulated value is ``sign * fmu_output [/ fmu_divide_by]`` in ``fmu_unit``; the
    measured value is column ``measured_column`` in ``measured_unit``.
    """

    id: str
    fmu_output: str
    fmu_unit: str
    measured_column: str
    measured_unit: str
    sign: float = 1.0
    fmu_divide_by: str | None = None

    def simulated(self, outputs: Mapping[str, np.ndarray]) -> np.ndarray:
        """The simulated signal from FMU output arrays, in ``fmu_unit``; a quotient is
        not finite where its divisor is 0 (e.g. Y/Q at a simulation's first instant,
        before the wheels carry load): the processing leaves such samples out of the
        filter margins and fails a section that has them inside."""
        values = self.sign * outputs[self.fmu_output]
        if self.fmu_divide_by:
            with np.errstate(divide="ignore", invalid="ignore"):
                values = values / outputs[self.fmu_divide_by]
        return values


@dataclass(frozen=True)
class Section:
    """One test section. Distances [m], speed [m/s], radius [m] (inf = straight)."""

    id: str
    zone: int
    start_m: float
    end_m: float
    speed: float
    radius_m: float
    cant_mm: float
    start_values: Mapping[str, Any] = field(default_factory=dict)
    measured_t0_s: float | None = None  # MDF: time of the section start in the file [s]
    stated_cant_deficiency_mm: float | None = None  # as written in sections.csv [mm]

    @property
    def length_m(self) -> float:
        """Section length. [m]"""
        return self.end_m - self.start_m

    @property
    def duration_s(self) -> float:
        """Time to run through the section proper at its constant speed. [s]"""
        return self.length_m / self.speed

    @property
    def cant_deficiency_mm(self) -> float:
        """Cant deficiency I = 11.8 V² / R - D, V in km/h, R in m, D in mm (the usual
        approximation for standard gauge; docs/sources.md, [primer]). [mm]"""
        if math.isinf(self.radius_m):
            return 0.0
        return 11.8 * (self.speed * 3.6) ** 2 / abs(self.radius_m) - self.cant_mm


@dataclass(frozen=True)
class Case:
    """A case folder read and checked."""

    root: Path
    name: str
    description: str
    vehicle: str
    synthetic: bool
    recipe: Mapping[str, Any]
    profile: Profile
    fmu_path: Path
    interface: str | None
    engine: str
    start_values: Mapping[str, Any]
    lead_in_m: float
    output_rate_hz: float
    mdf_raster_s: float | None
    wheelsets: Mapping[str, float]
    track_inputs: Mapping[str, str]
    signals: Mapping[str, SignalSpec]
    quantities: Mapping[str, tuple[str, ...]]
    sections: tuple[Section, ...]
    reuse: str = "fresh"
    allow_execution_tool: bool = False
    validate_fmu: bool = True
    speed_parameter: str = "speed"
    profile_ref: str = ""  # as written in case.toml: a shipped name or a file in the case
    lead_out_m: float = 0.0  # simulated beyond the section end, a filter margin [m]

    def fmu_options(self) -> dict[str, Any]:
        """Keyword arguments of :class:`railval.fmu.Fmu` for this case."""
        return {
            "interface": self.interface,
            "engine": self.engine,
            "reuse": self.reuse,
            "allow_execution_tool": self.allow_execution_tool,
            "validate": self.validate_fmu,
        }

    def track_file(self, section: Section) -> Path:
        """The section's track file (inside ``track/``)."""
        return data_file(self.root / "track", section.id)

    def measured_file(self, section: Section) -> Path:
        """The section's measured-signal file (inside ``measured/``)."""
        return data_file(self.root / "measured", section.id)

    def fmu_outputs(self) -> list[str]:
        """FMU outputs the case's signals need, in first-use order."""
        names: list[str] = []
        for spec in self.signals.values():
            for name in (spec.fmu_output, spec.fmu_divide_by):
                if name and name not in names:
                    names.append(name)
        return names

    def simulated_signals(
        self, outputs: Mapping[str, np.ndarray]
    ) -> list[tuple[str, str, np.ndarray]]:
        """Every (quantity id, signal id, simulated signal in the quantity's signal unit)
        of the case, from FMU output arrays."""
        from railval.units import factor

        pairs = []
        for qid, ids in self.quantities.items():
            unit = self.profile.quantities[qid].signal_unit
            for sid in ids:
                spec = self.signals[sid]
                pairs.append((qid, sid, spec.simulated(outputs) * factor(spec.fmu_unit, unit)))
        return pairs

    def measured_signals(self, frame: Any) -> list[tuple[str, str, np.ndarray]]:
        """Every (quantity id, signal id, measured signal in the quantity's signal unit)
        of the case whose column ``frame`` (a measured DataFrame) has; a sample that is
        not a number becomes NaN (the check reports it as missing)."""
        import pandas as pd

        from railval.units import factor

        pairs = []
        for qid, ids in self.quantities.items():
            unit = self.profile.quantities[qid].signal_unit
            for sid in ids:
                spec = self.signals[sid]
                if spec.measured_column in frame.columns:
                    column = pd.to_numeric(frame[spec.measured_column], errors="coerce")
                    values = column.to_numpy(dtype=float)
                    pairs.append((qid, sid, values * factor(spec.measured_unit, unit)))
        return pairs

    def section_start_values(self, section: Section) -> dict[str, Any]:
        """Start values of one section's run: the speed, the case's, the section's."""
        return {self.speed_parameter: section.speed, **self.start_values, **section.start_values}


def data_file(folder: Path, stem: str) -> Path:
    """``folder/stem`` with the first data suffix that exists (else ``.csv``); refuses a
    stem that would leave ``folder`` (the loader only accepts safe ids, this is the
    second line of defence)."""
    for suffix in DATA_SUFFIXES:
        path = folder / f"{stem}{suffix}"
        if path.is_file():
            break
    else:
        path = folder / f"{stem}.csv"
    inside(path, folder)
    return path


def inside(path: Path, folder: Path) -> Path:
    """``path`` resolved, after checking that it stays inside ``folder`` (symbolic links
    resolved too). Raises InputError naming both."""
    resolved = path.resolve()
    if not resolved.is_relative_to(folder.resolve()):
        raise InputError(f"leads outside {folder} (resolves to {resolved})", path=path)
    return resolved
