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


def temp_leftovers() -> set[Path]:
    """railval's folders in the temporary directory (extracted FMUs, builds)."""
    return set(Path(tempfile.gettempdir()).glob("railval-*"))
