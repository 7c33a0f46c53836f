"""Helpers shared by the case-folder tests: a small synthetic coach case and copies."""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from railval.synth import synthesize_case

ROOT = Path(__file__).parents[1]

RECIPE = """
[recipe]
name = "{name}"
description = "test case"
vehicle = "RailCoach"
fmu = "{fmu}"
seed = 7
sections_per_zone = [3, 3, 3, 3]
radius_m = [[inf, inf], [700.0, 1200.0], [400.0, 500.0], [250.0, 300.0]]
cant_mm = [0.0, 100.0, 130.0, 150.0]
cant_deficiency_mm = [0.0, 130.0, 130.0, 130.0]
speed_kmh_zone1 = 160.0
section_length_m = [250.0, 250.0, 100.0, 100.0]
lead_in_m = 120.0
lead_out_m = 135.0
output_rate_hz = 100.0
irregularity = "low"

[model]
mu_tread = 0.45
mu_flange = 0.45

[truth]
{truth}
"""


@contextlib.contextmanager
def copy_of(case: Path, name: str) -> Iterator[Path]:
    """A throw-away copy of a case beside it (its FMU path is relative to the folder)."""
    folder = case.parent / name
    shutil.rmtree(folder, ignore_errors=True)
    shutil.copytree(case, folder, ignore=shutil.ignore_patterns("runs"))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def make_case(base: Path, name: str, truth: str) -> Path:
    """Synthesise the test case ``name`` in ``base`` with ``truth`` (TOML lines)."""
    recipe = base / f"{name}.toml"
    recipe.write_text(
        RECIPE.format(name=name, fmu=ROOT / "fmus" / "RailCoach" / "fmi2", truth=truth)
    )
    return synthesize_case(recipe, base / name).root


def alive(pid: int) -> bool:
    """True while process ``pid`` runs (Linux /proc; a zombie has ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def temp_leftovers() -> set[Path]:
    """railval's folders in the temporary directory (extracted FMUs, builds). Tests
    compare what is new after a run: another session's folders may come and go."""
    return set(Path(tempfile.gettempdir()).glob("railval-*"))


FAULTY_SECTIONS = {"Z1S02": 1, "Z2S02": 2, "Z3S02": 3, "Z4S02": 4}  # segfault, hang, FMI error, NaN
FAULTY_TOML = """# SYNTHETIC test case over the deliberately faulty test FMU
[case]
name = "faulty"
vehicle = "Faulty test FMU"
synthetic = true

[fmu]
path = "{fmu}"
interface = "CoSimulation"

[simulation]
lead_in_m = 20.0
output_rate_hz = 100.0

[wheelsets]
ws1 = 0.0
ws2 = 2.0

[track_inputs]
curvature = "track.{{ws}}.curvature"

[signals.y1]
fmu_output = "y1"
fmu_unit = "N"
measured_column = "y1"
measured_unit = "N"

[signals.y2]
fmu_output = "y2"
fmu_unit = "N"
measured_column = "y2"
measured_unit = "N"

[quantities]
q_qst = ["y1", "y2"]
q_max = ["y1", "y2"]
"""


def make_faulty_case(
    folder: Path, faults: dict[str, int] | None = None, fmu: Path | None = None
) -> Path:
    """A small case (3 sections of 60 m per zone at 72 km/h) over tests/fmus/Faulty_fmi2,
    whose per-section parameter ``fault`` makes the sections of ``faults`` segfault,
    hang, fail with an FMI error or return NaN; the others are healthy and their
    "measurements" are the FMU's closed form (y = 1000 curvature + speed). ``fmu``: a
    built Faulty FMU (else the case builds the sources itself)."""
    import numpy as np
    import pandas as pd

    faults = FAULTY_SECTIONS if faults is None else faults
    folder.mkdir(parents=True)
    (folder / "track").mkdir()
    (folder / "measured").mkdir()
    source = fmu if fmu is not None else ROOT / "tests" / "fmus" / "Faulty_fmi2"
    (folder / "case.toml").write_text(FAULTY_TOML.format(fmu=source.as_posix()))
    speed = 20.0  # [m/s]
    rows = []
    for zone, radius in zip((1, 2, 3, 4), (np.inf, 1000.0, 500.0, 300.0), strict=True):
        for k in range(1, 4):
            sid = f"Z{zone}S{k:02d}"
            start = 1000.0 * len(rows) + 500.0
            rows.append(
                {
                    "id": sid,
                    "zone": zone,
                    "start_m": start,
                    "end_m": start + 60.0,
                    "speed_kmh": speed * 3.6,
                    "radius_m": radius,
                    "cant_mm": 0.0,
                    "start:fault": float(faults.get(sid, 0)),
                }
            )
            x = np.arange(start - 30.0, start + 70.0, 0.5)
            curvature = np.full(x.size, 0.0 if np.isinf(radius) else 1.0 / radius)
            pd.DataFrame({"distance_m": x, "curvature": curvature}).to_csv(
                folder / "track" / f"{sid}.csv", index=False
            )
            t = np.arange(0.0, 60.0 / speed + 0.005, 0.01)
            y = np.full(t.size, 1000.0 * curvature[0] + speed)
            pd.DataFrame({"time_s": t, "y1": y, "y2": y}).to_csv(
                folder / "measured" / f"{sid}.csv", index=False
            )
    pd.DataFrame(rows).to_csv(folder / "sections.csv", index=False)
    return folder


def outputs(run: Path) -> Path:
    """A run bag's outputs folder."""
    return run / "data" / "outputs"


def record_of(run: Path) -> dict:  # type: ignore[type-arg]
    """A run bag's run record (``data/provenance.json``, key ``record``)."""
    import json

    return json.loads((run / "data" / "provenance.json").read_text())["record"]
