"""``railval synth``: a virtual on-track test that writes a synthetic case folder.

"Measured" signals come from running the vehicle FMU in a **truth configuration** that
differs from the nominal model the case validates (discrepancy features, per-section
scatter, sensor noise and bandwidth), on track with design geometry and irregularities
synthesised from the German spectra. Everything is deterministic from the recipe's seed,
and the case says it is synthetic and carries its recipe.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import tomli_w
from scipy import signal as sps

from railval.case import Case, Section, load_case
from railval.characteristic import filter_extent
from railval.errors import InputError, SimulationError
from railval.io import atomic_directory, read_toml
from railval.schema import Key, read_table, unknown_key
from railval.simulation import prepare_fmu, simulate_section
from railval.track import INPUT_CHANNELS, LEVELS, design_geometry, synthesize

TRACK_INPUTS = {c: f"track.{{ws}}.{c}" for c in INPUT_CHANNELS}  # the vehicles' input names


def _vehicle_tables() -> tuple[
    dict[str, tuple[str, str | None, float, str]], dict[str, tuple[str, ...]], dict[str, Any]
]:
    """The example vehicles' tables, as data (``railval/synth_vehicles.toml``): each
    measured signal's FMU output (over another for a Y/Q), sign and unit; each quantity's
    signals; each vehicle's wheelset positions [m]."""
    from importlib import resources

    tables = tomllib.loads(
        resources.files("railval").joinpath("synth_vehicles.toml").read_text(encoding="utf-8")
    )
    signals = {
        sid: (t["fmu_output"], t.get("fmu_divide_by"), float(t["sign"]), t["unit"])
        for sid, t in tables["signals"].items()
    }
    quantities = {q: tuple(ids) for q, ids in tables["quantity_signals"].items()}
    return signals, quantities, tables["wheelsets"]


# signals of the example vehicles for left-hand curves (the outer wheel is the right one)
SIGNALS, QUANTITY_SIGNALS, WHEELSETS = _vehicle_tables()


def _positive_counts(value: list[Any]) -> str | None:
    if value and all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in value):
        return None
    return f"expected a list of positive whole numbers (sections per zone), got {value!r}"


def _numbers(value: list[Any]) -> str | None:
    ok = all(isinstance(x, int | float) and not isinstance(x, bool) for x in value)
    return None if ok else f"expected a list of numbers, got {value!r}"


def _ranges(value: list[Any]) -> str | None:
    ok = all(
        isinstance(pair, list) and len(pair) == 2 and not _numbers(pair) and pair[0] <= pair[1]
        for pair in value
    )
    return None if ok else f"expected a list of [low, high] radius pairs in m, got {value!r}"


# how the measurements' random draws (per-section scatter, sensor noise) are made:
# "sequential": one generator for the whole case, section after section, the truth runs
# one after the other in this process (the order of the recipes written before);
# "per-section": a generator of its own per section (seed and section index), so that
# the truth runs go to an executor, in parallel, in any order, with the same result
DRAWS = ("sequential", "per-section")
PER_ZONE = ("radius_m", "cant_mm", "cant_deficiency_mm", "section_length_m")
RECIPE_SCHEMA: dict[str, dict[str, Key]] = {
    "recipe": {
        "name": Key(str),
        "description": Key(str, ""),
        "vehicle": Key(str, choices=tuple(WHEELSETS)),
        "fmu": Key(str),
        "interface": Key(str, "ModelExchange", choices=("ModelExchange", "CoSimulation")),
        "seed": Key(int, 0),
        "sections_per_zone": Key(list, check=_positive_counts),
        "radius_m": Key(list, check=_ranges),
        "cant_mm": Key(list, check=_numbers),
        "cant_deficiency_mm": Key(list, check=_numbers),
        "speed_kmh_zone1": Key(float, positive=True),
        "section_length_m": Key(list, check=_numbers),
        "lead_in_m": Key(float, minimum=0.0),
        "lead_out_m": Key(float, 0.0, minimum=0.0),
        "output_rate_hz": Key(float, positive=True),
        "input_interpolation": Key(str, "linear", choices=("linear", "cubic")),
        "irregularity": Key(str, "low", choices=tuple(LEVELS)),
        "measured_as": Key(str, "sections", choices=("sections", "recording")),
        "draws": Key(str, "sequential", choices=DRAWS),
    },
    "sensor": {
        "noise_fraction": Key(float, 0.0, minimum=0.0),
        "offset_fraction": Key(float, 0.0),
        "bandwidth_hz": Key(float, 0.0, minimum=0.0),
    },
    "model": {},  # free: FMU start values of the nominal model
    "truth": {},  # free: what the "real" vehicle differs in
    "scatter": {},  # free: relative uniform scatter per section
}


@dataclasses.dataclass(frozen=True)
class Sensor:
    """``[sensor]``: what the synthetic sensors add to a truth run (fractions of each
    signal's standard deviation; a second-order low-pass of ``bandwidth_hz``, 0: none)."""

    noise_fraction: float = 0.0
    offset_fraction: float = 0.0
    bandwidth_hz: float = 0.0


@dataclasses.dataclass(frozen=True)
class Recipe:
    """A checked recipe (:func:`read_recipe`): the ``[recipe]`` keys (docs/case-format.md),
    the sensor, and the free tables ``[model]`` (the nominal model's start values),
    ``[truth]`` (what the "real" vehicle differs in) and ``[scatter]`` (relative uniform
    scatter per section)."""

    name: str
    description: str
    vehicle: str
    fmu: str
    interface: str
    seed: int
    sections_per_zone: tuple[int, ...]
    radius_m: tuple[tuple[float, float], ...]
    cant_mm: tuple[float, ...]
    cant_deficiency_mm: tuple[float, ...]
    speed_kmh_zone1: float
    section_length_m: tuple[float, ...]
    lead_in_m: float
    lead_out_m: float
    output_rate_hz: float
    input_interpolation: str
    irregularity: str
    measured_as: str
    draws: str
    sensor: Sensor
    model: Mapping[str, float]
    truth: Mapping[str, float]
    scatter: Mapping[str, float]

    @classmethod
    def of(cls, checked: dict[str, Any]) -> Recipe:
        """From the tables :func:`read_recipe` checked (lists become tuples)."""
        r = checked["recipe"]
        tuples = {"sections_per_zone", "cant_mm", "cant_deficiency_mm", "section_length_m"}
        values: dict[str, Any] = {k: tuple(v) if k in tuples else v for k, v in r.items()}
        values["radius_m"] = tuple(tuple(pair) for pair in r["radius_m"])
        return cls(
            **values,
            sensor=Sensor(**checked["sensor"]),
            model=dict(checked["model"]),
            truth=dict(checked["truth"]),
            scatter=dict(checked["scatter"]),
        )


def read_recipe(path: str | Path) -> Recipe:
    """The recipe, typed and checked: every problem at once, each naming the key
    (unknown keys included, with close matches).

    Raises
    ------
    InputError
        Unreadable file, not TOML, or any problem of the recipe.
    """
    path = Path(path)
    raw = read_toml(path, "recipe")
    problems: list[str] = []
    for table in raw:
        if table not in RECIPE_SCHEMA:
            problems.append(unknown_key(table, "", list(RECIPE_SCHEMA)))
    if "recipe" not in raw:
        problems.append("[recipe] is missing")
    recipe: dict[str, Any] = {}
    for table, keys in RECIPE_SCHEMA.items():
        node = raw.get(table, {})
        if keys:
            recipe[table] = read_table(node, keys, f"{table}.", problems)
        elif not isinstance(node, dict):
            problems.append(f"{table}: expected a table")
        else:
            for name, value in node.items():
                if isinstance(value, bool) or not isinstance(value, int | float):
                    problems.append(f"{table}.{name}: expected a number, got {value!r}")
            recipe[table] = {k: v for k, v in node.items() if isinstance(v, int | float)}
    r = recipe["recipe"]
    zones = len(r["sections_per_zone"] or [])
    for key in PER_ZONE:
        if zones and r[key] is not None and len(r[key]) != zones:
            problems.append(
                f"recipe.{key}: {len(r[key])} value(s) for {zones} zones (sections_per_zone)"
            )
    for name, spread in recipe["scatter"].items():
        if not 0 <= spread < 1:
            problems.append(f"scatter.{name}: a relative spread in [0, 1), got {spread!r}")
    if problems:
        raise InputError("invalid recipe", path=path, problems=problems)
    return Recipe.of(recipe)


def _sections(r: Recipe, rng: np.random.Generator) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for zone, count in enumerate(r.sections_per_zone, start=1):
        lo, hi = r.radius_m[zone - 1]
        for k in range(count):
            radius = math.inf if math.isinf(lo) else float(rng.uniform(lo, hi))
            cant = float(r.cant_mm[zone - 1])
            if math.isinf(radius):
                speed = float(r.speed_kmh_zone1)
            else:
                speed = math.sqrt((r.cant_deficiency_mm[zone - 1] + cant) * radius / 11.8)
            length = float(r.section_length_m[zone - 1])
            start = 2000.0 * len(rows) + 1000.0
            speed = round(speed, 3)
            deficiency = 0.0 if math.isinf(radius) else 11.8 * speed**2 / radius - cant
            rows.append(
                {
                    "id": f"Z{zone}S{k + 1:02d}",
                    "zone": zone,
                    "start_m": start,
                    "end_m": start + length,
                    "speed_kmh": speed,
                    "radius_m": radius,
                    "cant_mm": cant,
                    "cant_deficiency_mm": round(deficiency, 2),
                }
            )
    return rows


def _track(
    row: dict[str, Any],
    lead_in: float,
    lead_out: float,
    margin: float,
    level: str,
    rng: np.random.Generator,
) -> pd.DataFrame:
    x = np.arange(row["start_m"] - lead_in - margin, row["end_m"] + lead_out + 5.0, 0.25)
    transition = (row["start_m"] - lead_in, row["start_m"] - lead_in + 60.0)
    kappa, cant = design_geometry(
        x, row["radius_m"], math.asin(row["cant_mm"] / 1500.0), transition
    )
    spectra = LEVELS[level]
    frame = {"distance_m": x, "curvature": kappa, "cant": cant}
    for kind in ("lateral_alignment", "vertical_level", "cross_level", "gauge_deviation"):
        frame[kind] = synthesize(kind, x, rng, spectra, wavelengths_m=(3.0, 150.0))
    return pd.DataFrame(frame)


def _toml_key(key: str) -> str:
    """``key`` as TOML writes it: bare where it can be, else quoted (an FMU variable name
    such as ``body.mass`` is one key, not a table ``body`` with a key ``mass``)."""
    return tomli_w.dumps({key: 0})[: -len(" = 0\n")]


def _toml_value(value: Any) -> str:
    """``value`` as a TOML literal (strings escaped: a description with a quote or a
    backslash stays the description)."""
    return tomli_w.dumps({"v": value})[len("v = ") : -1]


def _toml_verbatim(text: str) -> str:
    """``text`` as a multi-line TOML string that reads back as ``text``: a literal string
    (readable, nothing escaped) where ``text`` allows one, else a basic one escaped by
    tomli-w."""
    quotes = "'" * 3
    if quotes not in text and not text.endswith("'") and "\r" not in text:
        if all(c.isprintable() or c in "\n\t" for c in text):
            return f"{quotes}\n{text}{quotes}"
    return tomli_w.dumps({"v": text}, multiline_strings=True)[len("v = ") : -1]


def _case_toml(r: Recipe, fmu_rel: str, recipe_text: str) -> str:
    """The synthetic case's case.toml: laid out and commented for a reader, every key and
    value written by tomli-w, checked by reading the text back.

    Long by reason: case.toml's tables are written in the order a reader meets them,
    each with its comment."""
    k, v = _toml_key, _toml_value
    lines = [
        "# Synthetic case written by `railval synth`: the measured data are NOT real.",
        "[case]",
        f"name = {v(r.name)}",
        f"description = {v(r.description)}",
        f"vehicle = {v(r.vehicle)}",
        'profile = "en14363-2016-method2"',
        "synthetic = true",
        "",
        "[fmu]",
        f"path = {v(fmu_rel)}",
        f"interface = {v(r.interface)}",
        'engine = "native"',
        "start_values = { "
        + ", ".join(f"{k(name)} = {v(value)}" for name, value in r.model.items())
        + " }",
        "",
        "[simulation]",
        f"lead_in_m = {v(float(r.lead_in_m))}",
        f"lead_out_m = {v(float(r.lead_out_m))}",
        f"output_rate_hz = {v(float(r.output_rate_hz))}",
        f"input_interpolation = {v(r.input_interpolation)}",
        "",
        *(
            [
                "[recordings.run]  # every section is cut from this whole-run recording",
                f"path = {v(RECORDING)}",
                'position_channel = "odometer"',
                "",
            ]
            if r.measured_as == "recording"
            else []
        ),
        "[wheelsets]",
        *(f"{k(ws)} = {v(x)}" for ws, x in WHEELSETS[r.vehicle].items()),
        "",
        "[track_inputs]",
        *(f"{k(c)} = {v(p)}" for c, p in TRACK_INPUTS.items()),
        "",
    ]
    for sid, (out, div, sign, unit) in SIGNALS.items():
        lines += [
            f"[signals.{k(sid)}]",
            f"fmu_output = {v(out)}",
            f"fmu_unit = {v(unit)}",
            f"measured_column = {v(sid)}",
            f"measured_unit = {v(unit)}",
            f"sign = {v(sign)}",
        ]
        if div:
            lines.append(f"fmu_divide_by = {v(div)}")
        lines.append("")
    lines.append("[quantities]")
    lines += [f"{k(q)} = [{', '.join(v(s) for s in ids)}]" for q, ids in QUANTITY_SIGNALS.items()]
    lines += [
        "",
        "# the recipe that generated this case, verbatim",
        "[synthetic]",
        f"recipe = {_toml_verbatim(recipe_text)}",
        "",
    ]
    text = "\n".join(lines)
    back = tomllib.loads(text)
    if back["case"]["description"] != r.description or back["synthetic"]["recipe"] != recipe_text:
        raise AssertionError("synth: case.toml does not read back as written")  # a bug
    return text


def synthesize_case(
    recipe_path: str | Path,
    out: str | Path,
    *,
    force: bool = False,
    progress: Any = None,
    workers: int = 0,
) -> Case:
    """Write the synthetic case of ``recipe_path`` into ``out`` (atomically); the truth
    runs of a recipe with ``draws = "per-section"`` on ``workers`` processes (0: one
    per core).

    Raises
    ------
    InputError
        Unreadable recipe, an existing ``out`` without ``force``, unknown vehicle.
    """
    recipe_path = Path(recipe_path).resolve()
    recipe_text = recipe_path.read_text(encoding="utf-8") if recipe_path.is_file() else ""
    recipe = r = read_recipe(recipe_path)
    out = Path(out).resolve()
    if out.exists() and not force:
        raise InputError("already exists (use --force to replace it)", path=out)
    fmu_source = (recipe_path.parent / r.fmu).resolve()
    with atomic_directory(out, replace=True) as partial:
        (partial / "track").mkdir()
        (partial / "measured").mkdir()
        rng = np.random.default_rng(int(r.seed))
        rows = _sections(recipe, rng)
        as_recording = r.measured_as == "recording"
        table = pd.DataFrame(rows)
        if as_recording:
            table["recording"] = "run"
            (partial / "recordings").mkdir()
        table.to_csv(partial / "sections.csv", index=False)
        lead_in = float(r.lead_in_m)
        margin = max(WHEELSETS[r.vehicle].values()) + 5.0
        for row in rows:
            _track(row, lead_in, float(r.lead_out_m), margin, r.irregularity, rng).to_parquet(
                partial / "track" / f"{row['id']}.parquet", index=False
            )
        fmu_rel = os.path.relpath(fmu_source, out)
        (partial / "case.toml").write_text(_case_toml(r, fmu_rel, recipe_text))
        case = load_case(partial)
        case = dataclasses.replace(case, fmu_path=fmu_source)
        frames = _measure(case, recipe, rng, progress, workers)
        if as_recording:
            _write_recording(case, frames, partial / RECORDING)
            (partial / "measured").rmdir()
        else:
            for section in case.sections:
                frames[section.id].reset_index().to_parquet(
                    partial / "measured" / f"{section.id}.parquet", index=False
                )
    return load_case(out)


RECORDING = "recordings/run.parquet"
GAP_S = 1.0  # between two sections of a synthetic recording: missing samples [s]


def _write_recording(case: Case, frames: dict[str, pd.DataFrame], path: Path) -> None:
    """The sections' measured frames as one recording on one clock, in the order of their
    positions: each from its filter margin to the end of its lead-out, ``GAP_S`` of
    missing samples between two (a recorder's drop-out, where the processing's margins
    end) while the odometer runs on; headers ``name [unit]``."""
    rate = case.output_rate_hz
    n_gap = max(round(GAP_S * rate), 1)
    times, position, last, clock = [], [], 0.0, 0.0
    columns: dict[str, list[np.ndarray]] = {}
    for section in sorted(case.sections, key=lambda s: s.start_m):
        frame = frames[section.id]
        t = frame.index.to_numpy(dtype=float)
        gap = clock + np.arange(n_gap) / rate
        offset = clock + n_gap / rate - t[0]
        first = section.start_m + section.speed * t[0]
        times += [gap, offset + t]
        position += [np.linspace(last, first, n_gap + 1)[:-1], section.start_m + section.speed * t]
        for c in frame.columns:
            columns.setdefault(c, []).extend([np.full(n_gap, np.nan), frame[c].to_numpy()])
        clock, last = offset + t[-1] + 1.0 / rate, float(position[-1][-1])
    units = {spec.measured_column: spec.measured_unit for spec in case.signals.values()}
    data = {"time_s": np.concatenate(times), "odometer [m]": np.concatenate(position)}
    for c, parts in columns.items():
        unit = units.get(c, "")
        data[f"{c} [{unit}]" if unit not in ("", "1", "-") else c] = np.concatenate(parts)
    pd.DataFrame(data).to_parquet(path, index=False)


def _measure(
    case: Case,
    recipe: Recipe,
    rng: np.random.Generator,
    progress: Any,
    workers: int = 0,
) -> dict[str, pd.DataFrame]:
    """Run the truth configuration: each section's noisy, band-limited 'measurements',
    indexed by ``time_s`` from the section start. With ``draws = "per-section"`` the
    truth runs go to an executor of ``workers`` processes (0: one per core), each
    section's draws from its own generator; else one after the other here, every draw
    from ``rng``."""
    truth = {**case.start_values, **recipe.truth}
    truth_case = dataclasses.replace(case, start_values=truth)
    if recipe.draws == "per-section":
        return _measure_on_executor(truth_case, recipe, progress, workers)
    from railval.fmu import Fmu

    frames: dict[str, pd.DataFrame] = {}
    with Fmu(prepare_fmu(case), **case.fmu_options()) as fmu:
        for section in case.sections:
            values = _scattered(section, recipe, truth, fmu, rng)
            run = simulate_section(
                truth_case, dataclasses.replace(section, start_values=values), fmu
            )
            frames[section.id] = _measured_frame(truth_case, section, run, recipe, rng)
            if progress:
                progress(section.id)
    return frames


def section_generator(seed: int, index: int) -> np.random.Generator:
    """The generator of the ``index``-th section's draws (``draws = "per-section"``)."""
    return np.random.default_rng([seed, index])


def _measure_on_executor(
    truth_case: Case, recipe: Recipe, progress: Any, workers: int
) -> dict[str, pd.DataFrame]:
    from railval.execution import Job, make_executor
    from railval.fmu import FmuPackage
    from railval.record import RunSettings

    seed = int(recipe.seed)
    rngs = {s.id: section_generator(seed, k) for k, s in enumerate(truth_case.sections)}
    fmu_path = prepare_fmu(truth_case)
    with FmuPackage(fmu_path) as package:
        variables = {v.name: v for v in package.description.variables}
    truth = dict(truth_case.start_values)
    sections = [
        dataclasses.replace(s, start_values=_scattered(s, recipe, truth, variables, rngs[s.id]))
        for s in truth_case.sections
    ]
    by_id = {s.id: s for s in sections}
    executor = make_executor(RunSettings(workers=workers), len(sections))
    frames: dict[str, pd.DataFrame] = {}
    for _, outcome in executor.run(fmu_path, [Job(truth_case, sections)]):
        if outcome.run is None:
            if outcome.error is not None:
                raise outcome.error
            raise SimulationError(f"the truth run failed: {outcome.reason}")
        section = by_id[outcome.section]
        frames[section.id] = _measured_frame(
            truth_case, section, outcome.run, recipe, rngs[section.id]
        )
        if progress:
            progress(section.id)
    return {s.id: frames[s.id] for s in sections}


def _scattered(
    section: Section, recipe: Recipe, truth: dict[str, Any], fmu: Any, rng: Any
) -> dict[str, Any]:
    """The section's start values with the truth's parameters scattered (``[scatter]``:
    relative, uniform); ``fmu``: the FMU's variables by name (or an open FMU)."""
    values = dict(section.start_values)
    for name, spread in recipe.scatter.items():
        base = truth.get(name, _default(fmu, name))
        values[name] = base * (1.0 + float(rng.uniform(-spread, spread)))
    return values


def _measured_frame(
    truth_case: Case, section: Section, run: Any, recipe: Recipe, rng: Any
) -> pd.DataFrame:
    """What the sensors record of a truth run: the section and the processing's filter
    margin before it (the rest of the lead-in is the model settling from rest) and the
    whole lead-out, with noise, offset and bandwidth (``[sensor]``)."""
    sensor = recipe.sensor
    rate = truth_case.output_rate_hz
    bandwidth = float(sensor.bandwidth_hz)  # 0: an ideal sensor
    sos = sps.butter(2, bandwidth, fs=rate, output="sos") if bandwidth > 0 else None
    keep = filter_extent(
        run.time,
        section.duration_s,
        float(truth_case.profile.design.filter_margin_s.value),
        [
            (truth_case.profile.quantities[qid], values)
            for qid, _, values in truth_case.simulated_signals(run.outputs)
        ],
    )
    keep = slice(keep.start, None)  # the whole lead-out: a recording goes on
    columns = {}
    for sid, spec in truth_case.signals.items():
        sim = spec.simulated(run.outputs)[keep]
        # a truth whose wheel lifts gives a Y/Q that is not finite: the file keeps it (as
        # a recording would show the failure) and `railval case check` refuses that
        # section; no numpy warning on the way
        with np.errstate(all="ignore"):
            spread = np.std(sim)
            noisy = sim + float(sensor.noise_fraction) * spread * (rng.standard_normal(sim.size))
            noisy = noisy + float(sensor.offset_fraction) * spread
            if sos is not None:
                noisy = sps.sosfilt(sos, noisy - noisy[0]) + noisy[0]
        columns[sid] = noisy
    return pd.DataFrame(columns, index=pd.Index(run.time[keep], name="time_s"))


def _default(fmu: Any, name: str) -> float:
    variables = fmu if isinstance(fmu, dict) else fmu.variables
    variable = variables.get(name)
    if variable is None or variable.start is None:
        raise InputError(f"recipe scatter: '{name}' is not a parameter of the FMU")
    return float(variable.start)


__all__ = ["Recipe", "Section", "Sensor", "read_recipe", "synthesize_case"]
