"""The run report: one self-contained HTML file (no external resources, plots embedded
as PNG), rendered with Jinja2 from a run's archived inputs and outputs.

:func:`write_report` reads a bag's payload folder (``inputs/``, ``outputs/``,
``provenance.json``), so it works on a run being archived and on any archived run
(``railval report RUN``).
"""

from __future__ import annotations

import base64
import io
import math
from importlib import resources
from pathlib import Path
from typing import Any

import pandas as pd

from railval.io import write_text_atomic

SYMBOL_LIMIT = 20.0  # largest normalised value drawn in the bar chart


def _png(fig: Any, tight: bool = True) -> str:
    buffer = io.BytesIO()
    # a fixed layout for the many-axes section figures: a tight bounding box costs seconds
    fig.savefig(buffer, format="png", dpi=60, bbox_inches="tight" if tight else None)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _bar_chart(quantities: list[dict[str, Any]]) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    labels = [q["symbol"] for q in quantities]
    means = [min(abs(q["normalised_mean"]), SYMBOL_LIMIT) for q in quantities]
    stds = [min(q["normalised_std"], SYMBOL_LIMIT) for q in quantities]
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(11, 3.8))
    ax.bar(x - 0.2, means, 0.4, label="|mean| / limit")
    ax.bar(x + 0.2, stds, 0.4, label="std / limit")
    ax.axhline(1.0, color="#b00020", linewidth=1.5, label="validation limit")
    ax.set_xticks(x, labels, rotation=30, ha="right")
    ax.set_ylabel("normalised value [-]")
    ax.legend(loc="upper right")
    ax.set_title("Normalised mean and standard deviation per quantity (validated: all <= 1)")
    return _png(fig)


def _section_plot(sid: str, traces: dict[str, tuple[pd.Series, pd.Series | None, str]]) -> str:
    """Each signal of a section: simulated and measured over the section proper."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(traces)
    cols = 3
    rows = max(1, math.ceil(len(names) / cols))
    # shared time axes and few ticks: drawing tick labels is most of the time it takes
    fig, axes = plt.subplots(rows, cols, figsize=(12, 2.1 * rows), squeeze=False, sharex=True)
    for ax, name in zip(axes.flat, names, strict=False):
        sim, meas, unit = traces[name]
        # at most about 1500 points a line: a picture of the signals, not their data
        # (which the bag holds)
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

    try:
        pool = build_pool(table, profile)
        if min(pool.sizes, default=0) < 1:
            return None
        result = study(table, profile, [balanced_setting(pool)], name="run", samples=20_000)
    except Exception:  # the study needs a usable pool; the report goes on without it
        return None
    import tempfile

    with tempfile.TemporaryDirectory(prefix="railval-report-") as tmp:
        path = box_plots([result], Path(tmp) / "box.png")
        return base64.b64encode(path.read_bytes()).decode("ascii")


def _fixed(x: float | None, decimals: int) -> str:
    from railval.method2.result import display_fixed

    return display_fixed(x, decimals)


def _normalised(x: float | None) -> str:
    """A normalised value; "not finite" where method2.json holds null (an infinite or
    undefined value, e.g. Y/Q of a wheel that lifted off), which fails its limit."""
    from railval.method2.result import display_normalised

    return display_normalised(x)


def _drawn(x: float | None) -> float:
    return SYMBOL_LIMIT if x is None else float(x)


def _archived_case(inputs: Path) -> Any:
    """The case of an archived run's inputs (its case.toml names the bag's FMU and
    profile), or ``None`` where it cannot be read (the report then shows no signals)."""
    from railval.case import load_case
    from railval.errors import InputError

    try:
        return load_case(inputs, profile_file=inputs / "profile.toml")
    except InputError:
        return None


def _section_plots(case: Any, outputs: Path) -> list[dict[str, Any]]:
    """Each section's simulated and measured signals over the section proper, read as the
    run read them (the case's signal rules; measured files or recordings)."""
    from railval.case import read_measured_data

    plots: list[dict[str, Any]] = []
    if case is None:
        return plots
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
        plots.append(
            {"id": section.id, "zone": section.zone, "png": _section_plot(section.id, traces)}
        )
    return plots


def render_report(root: Path) -> str:
    """The report's HTML for a bag's payload folder ``root`` (a run's ``data/``)."""
    from jinja2 import Environment, select_autoescape

    from railval.evidence.archive import ArchivedRun, BagFiles

    with BagFiles(root) as files:
        run = ArchivedRun.read(files, data="")
    provenance, record, method2, table = run.provenance, run.record, run.method2, run.values
    outputs, inputs = root / "outputs", root / "inputs"
    profile = run.profile()
    case = _archived_case(inputs)
    failed = record.get("failed_sections", {})
    quantities = []
    for q in method2["quantities"]:
        decimals = max(0, 2 - math.floor(math.log10(q["limit_std"]))) if q["limit_std"] else 3
        quantities.append(
            {
                "label": q["symbol"]
                if q["unit"] in ("", "-", "1")
                else f"{q['symbol']} [{q['unit']}]",
                "symbol": q["symbol"],
                "n": q["n"],
                "mean": _fixed(q["mean"], decimals),
                "std": _fixed(q["std"], decimals),
                "limit_mean": f"{q['limit_mean']:g}",
                "limit_std": f"{q['limit_std']:g}",
                "normalised_mean": _normalised(q["normalised_mean"]),
                "normalised_std": _normalised(q["normalised_std"]),
                "ok_mean": q["normalised_mean"] is not None
                and abs(q["normalised_mean"]) <= 1
                and not q.get("implausible"),
                "ok_std": q["normalised_std"] is not None
                and q["normalised_std"] <= 1
                and not q.get("implausible"),
                "implausible": int(q.get("implausible") or 0),
                "normalised_mean_raw": q["normalised_mean"],
                "normalised_std_raw": q["normalised_std"],
                "status": q["limit_status"],
            }
        )
    bar_png = _bar_chart(
        [
            {
                "symbol": q["symbol"],
                # not finite (stored as null): drawn at the chart's top, as failing
                "normalised_mean": _drawn(q["normalised_mean_raw"]),
                "normalised_std": _drawn(q["normalised_std_raw"]),
            }
            for q in quantities
        ]
    )
    plots = _section_plots(case, outputs)
    robust = run.robustness
    lines = [
        f"{100 * r['share_validated']:.1f} % of the {r['combinations']:,} selections of "
        f"{'/'.join(str(v) for v in r['per_zone'].values())} sections per zone validate"
        + (" (all enumerated)" if r["exact"] else f" ({r['evaluated']:,} sampled)")
        for r in robust
    ]
    zones = []
    section_zones = {} if case is None else {s.id: s.zone for s in case.sections}
    for zone in sorted(set(section_zones.values())):
        ids = [i for i, z in section_zones.items() if z == zone]
        zones.append(
            {"zone": int(zone), "sections": len(ids), "failed": sum(i in failed for i in ids)}
        )
    env = Environment(autoescape=select_autoescape(default=True, default_for_string=True))
    template = env.from_string(
        resources.files("railval.templates").joinpath("report.html.j2").read_text("utf-8")
    )
    provisional = [
        profile.quantities[q].symbol
        for q in record.get("provisional_limits", [])
        if q in profile.quantities
    ]
    return template.render(
        record=record,
        software=provenance["software"],
        fmu=provenance["fmu"],
        profile=provenance["profile"],
        command=" ".join(provenance.get("command", [])),
        started=provenance.get("started_utc", ""),
        ended=provenance.get("ended_utc", ""),
        warnings=provenance.get("warnings", []),
        synthetic=provenance.get("synthetic", False),
        provisional=provisional,
        provisional_values=len(profile.provisional_values()),
        all_values=len(profile.all_values()),
        verdict_class=record["verdict"].replace(" ", "-"),
        relaxed=method2.get("relaxed_design_rules") or [],
        quantities=quantities,
        bar_png=bar_png,
        zones=zones,
        findings=[f for f in method2.get("findings", []) if f["severity"] != "notice"],
        sections=plots,
        robustness=lines,
        box_png=_box_plot(table, profile) if lines else None,
        failed=failed,
    )


def write_report(root: Path, out: Path) -> Path:
    """Render the report of the payload folder ``root`` into ``out`` (atomically)."""
    write_text_atomic(render_report(root), out)
    return out
