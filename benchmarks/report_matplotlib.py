"""The previous report renderer's plots (railval up to commit 5e7896f), kept as the
baseline of ``bench_report.py``: matplotlib PNGs of the Method 2 bar chart, one figure of
every section's simulated and measured signals, and the robustness box plots. Its
template work (a few ms) is left out: the figures were over 90 % of its time.

Not part of railval: the report now draws in the browser (railval.evidence.report).
"""

from __future__ import annotations

import base64
import io
import math
import tempfile
from pathlib import Path
from typing import Any

import pandas as pd

SYMBOL_LIMIT = 20.0


def _png(fig: Any, tight: bool = True) -> str:
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=60, bbox_inches="tight" if tight else None)
    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _bar_chart(quantities: list[dict[str, Any]]) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    labels = [q["symbol"] for q in quantities]
    means = [min(abs(q["normalised_mean"] or SYMBOL_LIMIT), SYMBOL_LIMIT) for q in quantities]
    stds = [min(q["normalised_std"] or SYMBOL_LIMIT, SYMBOL_LIMIT) for q in quantities]
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(11, 3.8))
    ax.bar(x - 0.2, means, 0.4, label="|mean| / limit")
    ax.bar(x + 0.2, stds, 0.4, label="std / limit")
    ax.axhline(1.0, color="#b00020", linewidth=1.5, label="validation limit")
    ax.set_xticks(x, labels, rotation=30, ha="right")
    ax.set_ylabel("normalised value [-]")
    ax.legend(loc="upper right")
    return _png(fig)


def _section_plot(sid: str, traces: dict[str, tuple[pd.Series, pd.Series | None, str]]) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(traces)
    cols = 3
    rows = max(1, math.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(12, 2.1 * rows), squeeze=False, sharex=True)
    for ax, name in zip(axes.flat, names, strict=False):
        sim, meas, unit = traces[name]
        sim = sim.iloc[:: max(1, len(sim) // 1500)]
        ax.plot(sim.index, sim.to_numpy(), linewidth=0.8, label="simulated")
        if meas is not None:
            meas = meas.iloc[:: max(1, len(meas) // 1500)]
            ax.plot(meas.index, meas.to_numpy(), linewidth=0.8, alpha=0.8, label="measured")
        ax.set_title(f"{name} [{unit}]", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.locator_params(axis="y", nbins=3)
        ax.locator_params(axis="x", nbins=5)
    for ax in list(axes.flat)[len(names) :]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"section {sid}: simulated and measured (time from the section start [s])")
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.06, top=0.9, hspace=0.55, wspace=0.25)
    return _png(fig, tight=False)


def _box_plot(table: pd.DataFrame, profile: Any) -> str | None:
    from railval.robustness import balanced_setting, build_pool, study
    from railval.robustness_plot import box_plots

    pool = build_pool(table, profile)
    result = study(table, profile, [balanced_setting(pool)], name="run", samples=20_000)
    with tempfile.TemporaryDirectory(prefix="railval-bench-") as tmp:
        path = box_plots([result], Path(tmp) / "box.png")
        return base64.b64encode(path.read_bytes()).decode("ascii")


def render(root: Path) -> int:
    """Every figure of the previous report of the payload folder ``root``; their total
    size in bytes (base64, as embedded)."""
    from railval.case import load_case, read_measured_data
    from railval.evidence.archive import ArchivedRun, BagFiles

    with BagFiles(root) as files:
        run = ArchivedRun.read(files, data="")
    profile = run.profile()
    inputs, outputs = root / "inputs", root / "outputs"
    case = load_case(inputs, profile_file=inputs / "profile.toml")
    size = len(_bar_chart(run.method2["quantities"]))
    for section in case.sections:
        sim_file = outputs / "simulated" / f"{section.id}.parquet"
        if not sim_file.is_file():
            continue
        duration = section.duration_s
        simulated = pd.read_parquet(sim_file)
        data = read_measured_data(case, section)
        measured = data.frame if not data.problems else pd.DataFrame()
        signals = {sid: case.signals[sid] for ids in case.quantities.values() for sid in ids}
        outputs_of = {c: simulated[c].to_numpy() for c in simulated.columns}
        proper = (simulated.index >= -1e-9) & (simulated.index <= duration + 1e-9)
        traces = {}
        for sid, spec in signals.items():
            sim = pd.Series(spec.simulated(outputs_of), index=simulated.index)[proper]
            meas = None
            if spec.measured_column in measured.columns:
                column = measured[spec.measured_column]
                inside = (column.index >= -1e-9) & (column.index <= duration + 1e-9)
                meas = column[inside]
            traces[sid] = (sim, meas, spec.fmu_unit)
        size += len(_section_plot(section.id, traces))
    box = _box_plot(run.values, profile)
    return size + len(box or "")
