"""Simulation: one section through the FMU, and the FMU a case runs.

Each wheelset sees the track at its own position (lead-in and lead-out included, built
by :mod:`railval.track`); the FMU gets the section's speed in its ``speed_parameter``
and the case's and section's start values; what comes back is the whole run, time from
the section start (negative in the lead-in), each output with the unit the FMU
declares: the processing filters it whole and evaluates the section proper, so that
the filters' edge transients fall into the margins (``docs/processing.md``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from railval.case import Case, Section, read_track
from railval.errors import InputError, SimulationError
from railval.track import wheelset_inputs

if TYPE_CHECKING:
    from railval.fmu.log import LogRecord


@dataclass(frozen=True)
class SectionRun:
    """One section's simulated outputs, lead-in and lead-out included.

    Attributes
    ----------
    section
        Section id.
    time
        Time from the section start (the first output sample at or after it):
        negative in the lead-in, beyond the section's duration in the lead-out. [s]
    rate_hz
        The rate of ``time``, the output rate the FMU ran at (the processing's filters
        and sliding means count samples at it); checked against ``time``. [Hz]
    outputs
        FMU output name -> samples (in ``units``).
    units
        FMU output name -> unit the FMU declares (``""`` where none).
    wall_s
        Wall time of the FMU run. [s]
    warnings
        What the FMU layer reported for the run.
    engine
        Engine and why it was chosen.
    fmu_log
        What the FMU logged through the FMI logger during the run (``None``: not known).
    solver
        What the FMU's engine integrated with, as run (engine, method, tolerances,
        steps; :meth:`railval.fmu.engine.Engine.solver_settings`).
    """

    section: str
    time: np.ndarray
    rate_hz: float
    outputs: dict[str, np.ndarray]
    wall_s: float
    warnings: tuple[str, ...] = ()
    engine: str = ""
    units: dict[str, str] = field(default_factory=dict)
    fmu_log: LogRecord | None = None
    solver: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # the processing counts samples at rate_hz: a time axis at another rate (or with
        # a repeated or missing sample) would give wrong filters without a word
        interval = 1.0 / self.rate_hz if self.rate_hz > 0 else math.nan
        step = np.diff(self.time)
        wrong = ~(np.abs(step - interval) <= 1e-6 * interval)
        if wrong.any() or not self.rate_hz > 0:
            at = int(np.flatnonzero(wrong)[0]) if wrong.any() else 0
            raise SimulationError(
                f"section {self.section}: the simulated time axis is not sampled at "
                f"{self.rate_hz:g} Hz"
                + (f" (step {float(step[at]):.6g} s after sample {at})" if wrong.any() else "")
            )


def simulate_section(
    case: Case,
    section: Section,
    fmu: Any,
    track: pd.DataFrame | None = None,
    *,
    input_interpolation: str | None = None,
) -> SectionRun:
    """Simulate one section (lead-in and lead-out included) with an open
    :class:`railval.fmu.Fmu`, time from the section start; ``track`` (distance-indexed,
    as :func:`read_track` gives it) when already read, else it is read from the case
    folder. ``input_interpolation`` (default the case's ``[simulation]
    input_interpolation``): of the track inputs between samples, ``linear`` or ``cubic``.

    Raises
    ------
    SimulationError
        The FMU failed (FMI error, solver failure, non-finite output).
    """
    track = read_track(case, section) if track is None else track
    lead_in = case.lead_in_m
    # one sample beyond the section's end (and its lead-out), so the output grid covers
    # all of it
    duration = (
        lead_in + section.length_m + case.lead_out_m
    ) / section.speed + 1.0 / case.output_rate_hz
    inputs = wheelset_inputs(
        track,
        section.speed,
        case.wheelsets,
        section.start_m - lead_in,
        duration,
        case.output_rate_hz,
        case.track_inputs,
    )
    began = time.perf_counter()
    result = fmu.simulate(
        inputs,
        start_values=case.section_start_values(section),
        stop_time=float(inputs.index[-1]),
        output_interval=1.0 / case.output_rate_hz,
        outputs=case.fmu_outputs(),
        input_interpolation=input_interpolation or case.input_interpolation,
    )
    wall = time.perf_counter() - began
    signals = result.signals
    t = signals.index.to_numpy()
    first = int(np.searchsorted(t, lead_in / section.speed - 1e-9))  # the section's start
    return SectionRun(
        section.id,
        t - t[first],
        case.output_rate_hz,
        {c: signals[c].to_numpy() for c in signals.columns},
        wall,
        tuple(f"FMU: {w}" for w in result.warnings),
        fmu.engine_detail,
        {c: str(result.units.get(c, "")) for c in signals.columns},
        result.log,
        result.solver,
    )


def prepare_fmu(case: Case) -> Path:
    """The FMU to run: the case's ``.fmu``, or its source folder built into
    ``CASE/.railval``.

    Raises
    ------
    InputError
        No FMU at the case's ``[fmu] path``.
    """
    path = case.fmu_path
    if path.is_file():
        return path
    if path.is_dir() and (path / "sources").is_dir() and not (path / "binaries").is_dir():
        from railval.fmu import build_fmu

        out = case.root / ".railval" / f"{path.parent.name}_{path.name}.fmu"
        return build_fmu(path, out).fmu
    if path.is_dir():
        return path
    raise InputError("FMU not found (case.toml fmu.path)", path=path)
