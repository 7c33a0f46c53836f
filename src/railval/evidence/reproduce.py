"""``railval reproduce``: run an archived run again from its bag alone and compare
everything it archived, with a tolerance stated per kind (``docs/evidence.md``).

* characteristic values, every section, quantity and signal: 1e-9 of the quantity's
  std limit;
* Method 2 (method2.json), every number of every quantity: 1e-9 of the std limit (mean,
  std), 1e-9 (normalised values); counts, flags and text exact;
* the verdict, in method2.json, provenance.json and bag-info.txt: exact;
* robustness, every line: 1e-9 (share, interval); counts exact;
* simulated signals, every section, output and sample: 1e-9 of the output's largest
  magnitude in the section.

``identical``: everything equal bit for bit; ``within tolerance``: every difference within
its tolerance and the same verdicts; else ``different``, each difference named by file,
quantity, signal and section.
"""

from __future__ import annotations

import io
import math
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from railval.errors import InputError
from railval.evidence.archive import ArchivedRun, BagFiles
from railval.evidence.verify import verify

TOLERANCE = 1e-9


@dataclass
class Reproduction:
    """What :func:`reproduce` found: ``differences`` each with ``file``, ``what``,
    ``archived``, ``now`` and ``of_tolerance`` (the difference in units of its kind's
    tolerance: at most 1 is within it)."""

    outcome: str  # identical, within tolerance, different
    verdict_archived: str
    verdict_now: str
    differences: list[dict[str, Any]] = field(default_factory=list)
    tolerance: float = TOLERANCE
    inconsistencies: list[str] = field(default_factory=list)

    @property
    def largest(self) -> list[dict[str, Any]]:
        """The ten largest differences."""
        return sorted(self.differences, key=lambda d: -d["of_tolerance"])[:10]


def reproduce(path: str | Path, workers: int = 0) -> Reproduction:
    """Run a bag again from its own payload only (copied to a temporary case folder:
    the bag's case.toml names the bag's FMU and effective profile) and compare.

    Raises
    ------
    InputError
        The bag's checksums fail (run ``railval verify``), or it is not a bag.
    """
    from railval.pipeline import load_and_check, run_case
    from railval.record import RunSettings

    check = verify(path)
    if not check.checksums_ok:
        raise InputError(
            "the bag's files are not what its manifests say; run 'railval verify' for the list",
            path=path,
        )
    with tempfile.TemporaryDirectory(prefix="railval-reproduce-") as tmp, BagFiles(path) as files:
        run = ArchivedRun.read(files)
        case_dir = Path(tmp) / "case"
        files.extract(case_dir, "data/inputs")
        _point_to_bag(case_dir)
        case, fmu, checked = load_and_check(case_dir)
        # the archived settings whole, but where it runs now: this machine's workers, no
        # cluster of the original run's, nothing saved
        settings = replace(
            RunSettings.from_dict(run.record.get("settings", {})),
            workers=workers,
            save=False,
            scheduler=None,
            dask_local=None,
        )
        now = run_case(case, fmu, settings, check=checked)
        simulated = {
            name.split("/")[-1].removesuffix(".parquet"): pd.read_parquet(
                io.BytesIO(files.read_bytes(name))
            )
            for name in sorted(files.names())
            if name.startswith("data/outputs/simulated/") and name.endswith(".parquet")
        }
    result = compare(run, now, case, simulated)
    result.inconsistencies = list(check.inconsistencies)
    return result


def reproduce_sweep(path: str | Path, workers: int = 0) -> list[tuple[str, Reproduction]]:
    """Run every variant of a sweep's bag (:mod:`railval.evidence.sweep_bag`) again from
    its own run bag, as :func:`reproduce` does; ``(folder, its reproduction)`` each, in
    the sweep table's order.

    Raises
    ------
    InputError
        The sweep bag's checksums fail, or it is not a sweep's bag.
    """
    from railval.evidence.sweep_bag import is_sweep, variant_folders

    check = verify(path)
    if not check.checksums_ok:
        raise InputError(
            "the bag's files are not what its manifests say; run 'railval verify' for the list",
            path=path,
        )
    with BagFiles(path) as files:
        if not is_sweep(files):
            raise InputError("not a sweep's bag (no data/sweep.json)", path=path)
        _, folders = variant_folders(files)
        if not files.is_zip:
            return [(f, reproduce(Path(path) / f, workers)) for f in folders]
        with tempfile.TemporaryDirectory(prefix="railval-reproduce-sweep-") as tmp:
            root = files.extract(Path(tmp) / "sweep")
            return [(f, reproduce(root / f, workers)) for f in folders]


def _point_to_bag(case_dir: Path) -> None:
    """Bags before this release kept the original FMU path and profile name in their
    case.toml: point them to the bag's own copies."""
    import tomllib

    import tomli_w

    config = tomllib.loads((case_dir / "case.toml").read_text(encoding="utf-8"))
    fmu_file = next((case_dir / "fmu").iterdir())
    config.setdefault("fmu", {})["path"] = f"fmu/{fmu_file.name}"
    config.setdefault("case", {})["profile"] = "profile.toml"
    (case_dir / "case.toml").write_text(tomli_w.dumps(config), encoding="utf-8")


class _Differences:
    """The differences found so far, each in units of its kind's tolerance."""

    def __init__(self) -> None:
        self.found: list[dict[str, Any]] = []

    def add(self, file: str, what: str, a: Any, b: Any, scale: float | None) -> None:
        """Record a difference; ``scale``: the tolerance's unit (None: exact only)."""
        same = (a == b) or (
            isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
        )
        if same:
            return
        try:
            delta = abs(float(b) - float(a))
        except (TypeError, ValueError):
            delta = math.inf
        of = delta / (TOLERANCE * scale) if scale and math.isfinite(delta) else math.inf
        if not math.isfinite(of) and scale is not None and delta == 0:
            of = 0.0
        self.found.append({"file": file, "what": what, "archived": a, "now": b, "of_tolerance": of})


def compare(
    run: ArchivedRun, now: Any, case: Any, simulated: dict[str, pd.DataFrame]
) -> Reproduction:
    """Everything archived in ``run`` against the new run ``now``."""
    diffs = _Differences()
    _values(run, now, case.profile, diffs)
    _method2(run, now, diffs)
    # the verdict, wherever it is written
    for where, value in (
        ("method2.json", run.method2.get("verdict")),
        ("provenance.json", run.record.get("verdict")),
        ("bag-info.txt", run.bag_info.get("Railval-Verdict")),
    ):
        want = now.method2.verdict_text if where == "bag-info.txt" else now.method2.verdict
        diffs.add(where, "verdict", value, want, None)
    _robustness(run, now, diffs)
    _simulated(simulated, now, diffs)
    verdict_old = str(run.record.get("verdict", ""))
    if not diffs.found:
        outcome = "identical"
    elif all(d["of_tolerance"] <= 1.0 for d in diffs.found):
        outcome = "within tolerance"
    else:
        outcome = "different"
    return Reproduction(outcome, verdict_old, now.method2.verdict, diffs.found)


def _values(run: ArchivedRun, now: Any, profile: Any, diffs: _Differences) -> None:
    """Every characteristic value, to 1e-9 of its quantity's std limit."""
    keys = ["section", "quantity", "signal"]
    merged = run.values.merge(
        now.characteristic, on=keys, how="outer", suffixes=("_archived", "_now"), indicator=True
    )
    for row in merged.to_dict("records"):
        what = f"{row['quantity']} {row['signal']} section {row['section']}"
        limit = profile.quantities[row["quantity"]].limit_std.value
        for column in ("simulated", "measured"):
            a, b = row.get(f"{column}_archived"), row.get(f"{column}_now")
            if row["_merge"] != "both":
                diffs.add("characteristic_values", f"{what} ({column})", a, b, None)
            else:
                diffs.add("characteristic_values", f"{what} ({column})", float(a), float(b), limit)  # type: ignore[arg-type]


def _method2(run: ArchivedRun, now: Any, diffs: _Differences) -> None:
    """Every number of every quantity of method2.json."""
    new = now.method2.to_dict()
    old_q = {q["quantity"]: q for q in run.method2.get("quantities", [])}
    for q in new["quantities"]:
        old = old_q.get(q["quantity"], {})
        limit = float(q["limit_std"])
        for k, v in q.items():
            a = old.get(k)
            scale = limit if k in ("mean", "std") else 1.0 if k.startswith("normalised") else None
            if isinstance(v, float) and isinstance(a, float | int) and scale:
                diffs.add("method2.json", f"{q['quantity']}.{k}", float(a), v, scale)
            else:
                diffs.add("method2.json", f"{q['quantity']}.{k}", a, v, None)


def _robustness(run: ArchivedRun, now: Any, diffs: _Differences) -> None:
    """Every robustness line: shares and intervals to 1e-9, counts exact."""
    from railval.evidence.bag import robustness_dict

    lines_now = [robustness_dict(r) for r in now.robustness]
    if len(lines_now) != len(run.robustness):
        diffs.add("robustness.json", "lines", len(run.robustness), len(lines_now), None)
    for i, (a, b) in enumerate(zip(run.robustness, lines_now, strict=False)):
        for k, v in b.items():
            what = f"line {i + 1}: {k}"
            if isinstance(v, float):
                diffs.add("robustness.json", what, float(a.get(k, math.nan)), v, 1.0)
            elif isinstance(v, list):
                for j, (x, y) in enumerate(zip(a.get(k, []), v, strict=False)):
                    diffs.add("robustness.json", f"{what}[{j}]", float(x), float(y), 1.0)
            else:
                diffs.add("robustness.json", what, _jsonish(a.get(k)), _jsonish(v), None)


def _simulated(simulated: dict[str, pd.DataFrame], now: Any, diffs: _Differences) -> None:
    """Every simulated signal, to 1e-9 of the output's largest magnitude in the section
    (the largest difference of each output named)."""
    for sid, frame in sorted(now.simulated.items()):
        old = simulated.get(sid)
        if old is None:
            diffs.add(f"simulated/{sid}.parquet", "file", None, "written now", None)
            continue
        if len(old) != len(frame) or list(old.columns) != list(frame.columns):
            diffs.add(f"simulated/{sid}.parquet", "shape", list(old.shape), list(frame.shape), None)
            continue
        for column in frame.columns:
            a, b = old[column].to_numpy(dtype=float), frame[column].to_numpy(dtype=float)
            if np.array_equal(a, b, equal_nan=True):
                continue
            with np.errstate(invalid="ignore"):
                delta = np.abs(b - a)
            k = int(np.nanargmax(delta)) if np.any(np.isfinite(delta)) else 0
            scale = float(np.nanmax(np.abs(a))) if np.any(np.isfinite(a)) else 1.0
            diffs.add(
                f"simulated/{sid}.parquet",
                f"{column} at t = {float(old.index[k]):g} s (section {sid})",
                float(a[k]),
                float(b[k]),
                max(scale, 1e-300),
            )
    for sid in sorted(set(simulated) - set(now.simulated)):
        diffs.add(f"simulated/{sid}.parquet", "file", "archived", None, None)


def _jsonish(x: Any) -> Any:
    import json

    from railval.io import json_safe

    return json.loads(json.dumps(json_safe(x)))
