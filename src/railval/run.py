"""``railval run``: from a case folder to a Method 2 verdict.

Each section's per-wheelset inputs are built from its track (each wheelset sees the
track at its own position, lead-in included), all sections are simulated in a process
pool with one FMU instance per worker, simulated and measured signals go through the
same EN 14363 chain over the section proper (never the lead-in), and Method 2 scores
the characteristic values. Results go into a new run folder, written under a temporary
name and renamed when complete.
"""

from __future__ import annotations

import concurrent.futures
import json
import logging
import multiprocessing
import multiprocessing.util
import os
import shutil
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railval import __version__
from railval.case import Case, Section, read_table
from railval.errors import InputError, StandardComplianceWarning
from railval.method2 import Method2Result, score
from railval.processing import characteristic_value
from railval.track import wheelset_inputs
from railval.units import factor

log = logging.getLogger(__name__)

_WORKER: dict[str, Any] = {}
# fork is cheap and safe here: workers instantiate their own FMU after the fork, and the
# parent holds no FMU instance or thread; elsewhere spawn
MP_START = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"


@dataclass(frozen=True)
class SectionRun:
    """What a worker sends back for one section: outputs over the section proper."""

    section: str
    time: np.ndarray
    outputs: dict[str, np.ndarray]
    wall_s: float
    warnings: tuple[str, ...] = ()
    engine: str = ""


@dataclass
class RunResult:
    """Everything one run produced."""

    case: Case
    characteristic: pd.DataFrame
    method2: Method2Result
    simulated: dict[str, pd.DataFrame]
    warnings: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    folder: Path | None = None
    engine_used: str = ""
    robustness: list[Any] = field(default_factory=list)  # railval.robustness.Setting


def fmu_outputs(case: Case) -> list[str]:
    """FMU outputs the case's signals need."""
    names: list[str] = []
    for spec in case.signals.values():
        for name in (spec.fmu_output, spec.fmu_divide_by):
            if name and name not in names:
                names.append(name)
    return names


def _init_worker(path: str, options: dict[str, Any]) -> None:
    from railval.fmu import Fmu

    try:
        fmu = Fmu(path, **options)
        # a pool's workers end without Python's atexit, but run multiprocessing's
        # finalizers: free the instance and remove the extracted FMU folder there
        multiprocessing.util.Finalize(fmu, fmu.close, exitpriority=10)
        fmu.instantiate()
        _WORKER["fmu"] = fmu
    except Exception as exc:
        _WORKER["error"] = exc  # an initializer error would only break the pool


def simulate_section(case: Case, section: Section, fmu: Any) -> SectionRun:
    """Simulate one section (lead-in included) and keep the section proper."""
    track = read_table(case.track_file(section), "distance_m")
    lead_in = case.lead_in_m
    # one sample beyond the section's end, so the output grid covers all of it
    duration = (lead_in + section.length_m) / section.speed + 1.0 / case.output_rate_hz
    inputs = wheelset_inputs(
        track,
        section.speed,
        case.wheelsets,
        section.start_m - lead_in,
        duration,
        case.output_rate_hz,
        case.track_inputs,
    )
    start_values = {"speed": section.speed, **case.start_values, **section.start_values}
    began = time.perf_counter()
    result = fmu.simulate(
        inputs,
        start_values=start_values,
        stop_time=float(inputs.index[-1]),
        output_interval=1.0 / case.output_rate_hz,
        outputs=fmu_outputs(case),
    )
    wall = time.perf_counter() - began
    signals = result.signals
    t = signals.index.to_numpy()
    proper = t >= lead_in / section.speed - 1e-9
    return SectionRun(
        section.id,
        t[proper] - t[proper][0],
        {c: signals[c].to_numpy()[proper] for c in signals.columns},
        wall,
        tuple(f"FMU: {w}" for w in result.warnings),
        f"{result.engine} ({fmu.engine_reason})",
    )


def _worker_task(case: Case, section: Section) -> SectionRun:
    if "error" in _WORKER:
        raise _WORKER["error"]
    return simulate_section(case, section, _WORKER["fmu"])


def simulate_all(
    case: Case, fmu_path: Path, workers: int, progress: Callable[[str], None] | None = None
) -> dict[str, SectionRun]:
    """Simulate every section; one FMU instance per worker process."""
    done: dict[str, SectionRun] = {}
    if workers <= 1:
        from railval.fmu import Fmu

        with Fmu(fmu_path, **case.fmu_options()) as fmu:
            for section in case.sections:
                done[section.id] = simulate_section(case, section, fmu)
                if progress:
                    progress(section.id)
        return done
    context = multiprocessing.get_context(MP_START)
    with concurrent.futures.ProcessPoolExecutor(
        max_workers=workers,
        mp_context=context,
        initializer=_init_worker,
        initargs=(str(fmu_path), case.fmu_options()),
    ) as pool:
        futures = {pool.submit(_worker_task, case, s): s.id for s in case.sections}
        for future in concurrent.futures.as_completed(futures):
            run = future.result()
            done[run.section] = run
            if progress:
                progress(run.section)
    return done


def characteristic_values(
    case: Case, runs: dict[str, SectionRun]
) -> tuple[pd.DataFrame, list[str]]:
    """The tidy table of characteristic values, and the compliance warnings raised."""
    rows = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", StandardComplianceWarning)
        for section in case.sections:
            run = runs[section.id]
            measured = case.read_measured(section)
            duration = section.length_m / section.speed
            t_m = measured.index.to_numpy(dtype=float)
            in_section = (t_m >= -1e-9) & (t_m <= duration + 1e-9)
            rate_m = 1.0 / float(np.median(np.diff(t_m)))
            sim_in_section = run.time <= duration + 1e-9  # the same window as measured
            for qid, signal_ids in case.quantities.items():
                q = case.profile.quantities[qid]
                if section.zone not in q.zones.value:
                    continue
                zone = case.profile.zones.get(section.zone)
                for sid in signal_ids:
                    spec = case.signals[sid]
                    sim = spec.simulated(run.outputs)[sim_in_section]
                    sim = sim * factor(spec.fmu_unit, q.signal_unit)
                    meas = measured[spec.measured_column].to_numpy(dtype=float)[in_section]
                    meas = meas * factor(spec.measured_unit, q.signal_unit)
                    context = f"section {section.id}, signal {sid}"
                    common = dict(
                        percentile_method=case.profile.design.percentile_method.value,
                        min_section_length_m=zone.min_section_length_m.value if zone else None,
                    )
                    rows.append(
                        {
                            "section": section.id,
                            "zone": section.zone,
                            "quantity": qid,
                            "signal": sid,
                            "unit": q.unit,
                            "simulated": characteristic_value(
                                sim,
                                case.output_rate_hz,
                                section.speed,
                                q,
                                context=context,
                                **common,
                            ),
                            "measured": characteristic_value(
                                meas, rate_m, section.speed, q, context=context, **common
                            ),
                        }
                    )
    messages = list(dict.fromkeys(str(w.message) for w in caught))
    return pd.DataFrame(rows), messages


def run_case(
    case: Case,
    fmu_path: Path,
    workers: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> RunResult:
    """Simulate, process and score a checked case (see :func:`railval.case.check_case`)."""
    workers = workers or os.cpu_count() or 1
    workers = max(1, min(workers, len(case.sections)))
    began = time.perf_counter()
    runs = simulate_all(case, fmu_path, workers, progress)
    simulated_at = time.perf_counter()
    table, messages = characteristic_values(case, runs)
    processed_at = time.perf_counter()
    result = score(table, case.profile)
    scored_at = time.perf_counter()
    robust = verdict_robustness(table, case.profile)
    robust_at = time.perf_counter()
    simulated = {
        sid: pd.DataFrame(r.outputs, index=pd.Index(r.time, name="time")) for sid, r in runs.items()
    }
    fmu_messages = [w for s in case.sections for w in runs[s.id].warnings]
    messages = list(dict.fromkeys([*fmu_messages, *messages]))
    return RunResult(
        case,
        table,
        result,
        simulated,
        messages,
        {
            "simulation_s": simulated_at - began,
            "processing_s": processed_at - simulated_at,
            "scoring_s": scored_at - processed_at,
            "robustness_s": robust_at - scored_at,
            "fmu_wall_s": sum(r.wall_s for r in runs.values()),
            "workers": float(workers),
        },
        engine_used=", ".join(sorted({r.engine for r in runs.values()})),
        robustness=robust,
    )


ROBUSTNESS_SAMPLES = 100_000  # sampled combinations behind a run's robustness line


def verdict_robustness(table: pd.DataFrame, profile: Any) -> list[Any]:
    """How robust the verdict is to the choice of sections: the share of balanced
    selections that validate, 3 per zone (Method 2's minimum), and, when the zones have
    unequal counts, also the smallest zone's count per zone; exact up to
    ``ROBUSTNESS_SAMPLES`` combinations, else sampled (seed 0). Empty when the values
    cannot be used (the verdict is then incomplete anyway)."""
    from railval.errors import InputError
    from railval.robustness import balanced_setting, build_pool, run_setting

    try:
        pool = build_pool(table, profile)
    except InputError:
        return []
    smallest = min(pool.sizes, default=0)
    if smallest == 0:
        return []
    settings = [balanced_setting(pool)]
    if len(set(pool.sizes)) > 1 and smallest != next(iter(settings[0].values())):
        settings.append(balanced_setting(pool, smallest))
    return [
        run_setting(
            pool,
            setting,
            samples=ROBUSTNESS_SAMPLES,
            seed=0,
            exact_limit=ROBUSTNESS_SAMPLES,
            box=False,
        )
        for setting in settings
    ]


def write_run_folder(result: RunResult) -> Path:
    """Write the run's results into ``CASE/runs/<timestamp>``, atomically."""
    case = result.case
    runs = case.root / "runs"
    runs.mkdir(exist_ok=True)
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S%fZ")
    target = runs / stamp
    partial = runs / f".partial-{stamp}"
    try:
        (partial / "simulated").mkdir(parents=True)
        result.characteristic.to_csv(partial / "characteristic_values.csv", index=False)
        result.characteristic.to_parquet(partial / "characteristic_values.parquet", index=False)
        for sid, frame in result.simulated.items():
            frame.to_parquet(partial / "simulated" / f"{sid}.parquet")
        result.method2.to_json(partial / "method2.json")
        result.method2.to_csv(partial / "method2.csv")
        meta = {
            "railval_version": __version__,
            "case": case.name,
            "synthetic": case.synthetic,
            "fmu": str(case.fmu_path),
            "interface": case.interface,
            "engine": case.engine,
            "engine_used": result.engine_used,
            "fmu_options": {
                k: v for k, v in case.fmu_options().items() if k not in ("interface", "engine")
            },
            "profile": case.profile.id,
            "profile_origin": list(case.profile.origin),
            "provisional_limits": list(result.method2.provisional_limits),
            "verdict": result.method2.verdict,
            "robustness": [
                {
                    "per_zone": r.per_zone,
                    "combinations": r.combinations,
                    "evaluated": r.evaluated,
                    "exact": r.exact,
                    "seed": r.seed,
                    "share_validated": r.share,
                    "ci95": [r.ci_low, r.ci_high],
                }
                for r in result.robustness
            ],
            "warnings": result.warnings,
            "timings_s": result.timings,
            "created_utc": stamp,
        }
        (partial / "run.json").write_text(json.dumps(meta, indent=2, ensure_ascii=False) + "\n")
        os.replace(partial, target)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    result.folder = target
    return target


def prepare_fmu(case: Case) -> Path:
    """The FMU to run: the case's ``.fmu``, or its source folder built into ``CASE/.railval``."""
    path = case.fmu_path
    if path.is_file():
        return path
    if path.is_dir() and (path / "sources").is_dir() and not (path / "binaries").is_dir():
        from railval.fmu import build_fmu

        out = case.root / ".railval" / f"{path.parent.name}_{path.name}.fmu"
        return build_fmu(path, out).fmu
    if path.is_dir():
        return path
    raise InputError("FMU not found (case.toml [fmu] path)", path=path)
