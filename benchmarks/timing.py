"""Shared timing helper of the benchmark scripts."""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


def per_run(fn: Callable[[], Any], runs: int) -> tuple[float, Any]:
    """Mean wall time of ``fn()`` over ``runs`` calls after one warm-up call [s], and the
    warm-up call's result."""
    result = fn()  # warm-up: compilation, caches
    began = time.perf_counter()
    for _ in range(runs):
        fn()
    return (time.perf_counter() - began) / runs, result


def demo_copy(target: Path) -> Path:
    """A fresh copy of cases/coach-demo at ``target`` (its runs left out) whose FMU path
    points at the repository's sources, so that it runs from anywhere."""
    root = Path(__file__).parents[1]
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(root / "cases" / "coach-demo", target, ignore=shutil.ignore_patterns("runs"))
    toml = target / "case.toml"
    fmu = (root / "fmus" / "RailCoach" / "fmi2").as_posix()
    toml.write_text(
        toml.read_text().replace('path = "../../fmus/RailCoach/fmi2"', f'path = "{fmu}"')
    )
    return target
