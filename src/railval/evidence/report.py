"""The run report: one self-contained HTML file (no external resources), rendered with
Jinja2 from a run's archived inputs and outputs; its plots are drawn in the browser by
BokehJS, inlined from the bokeh package, from the data embedded once (the sections'
signals at display resolution, :mod:`railval.display`; the diagnosis, :mod:`railval.diagnosis`).

:func:`write_report` reads a bag's payload folder (``inputs/``, ``outputs/``,
``provenance.json``), so it works on a run being archived and on any archived run
(``railval report RUN``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import pandas as pd

from railval.display import POINTS
from railval.errors import InputError
from railval.io import write_text_atomic

SYMBOL_LIMIT = 20.0  # largest normalised value drawn in the bar chart


def _fixed(x: float | None, decimals: int) -> str:
    from railval.method2.result import display_fixed

    return display_fixed(x, decimals)


def _normalised(x: float | None) -> str:
    """A normalised value; "not finite" where method2.json holds null (an infinite or
    undefined value, e.g. Y/Q of a wheel that lifted off), which fails its limit."""
    from railval.method2.result import display_normalised

    return display_normalised(x)


def _archived_case(inputs: Path) -> Any:
    """The case of an archived run's inputs (its case.toml names the bag's FMU and
    profile), or ``None`` where it cannot be read (the report then shows no signals)."""
    from railval.case import load_case

    try:
        return load_case(inputs, profile_file=inputs / "profile.toml")
    except InputError:
        return None


def _bokeh_js() -> str:
    """BokehJS and its plotting API, inlined from the installed bokeh package (the
    version the lockfile pins), so that the report needs no network."""
    js = resources.files("bokeh").joinpath("server", "static", "js")
    return "\n".join(
        js.joinpath(name).read_text("utf-8") for name in ("bokeh.min.js", "bokeh-api.min.js")
    )


def _json_for_script(data: Any) -> str:
    """JSON safe inside ``<script>``: no ``</`` or ``<!--`` that would end it."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    return text.replace("</", "<\\/").replace("<!--", "<\\!--")


def _finite(x: Any) -> float | None:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def _boxes(table: pd.DataFrame, profile: Any, method2: dict[str, Any]) -> dict[str, Any] | None:
    """Box-plot statistics of the normalised values over balanced selections of 3
    sections per zone (all of them up to 20,000, else a sample), or ``None``."""
    from railval.robustness import balanced_setting, build_pool, run_setting

    try:
        pool = build_pool(table, profile)
        if min(pool.sizes, default=0) < 1:
            return None
        setting = run_setting(pool, balanced_setting(pool), samples=20_000, exact_limit=20_000)
    except Exception:  # the study needs a usable pool; the report goes on without it
        return None
    symbols = {q["quantity"]: q["symbol"] for q in method2["quantities"]}
    rows = []
    for qid, stats in setting.box.items():
        row: dict[str, Any] = {"symbol": symbols.get(qid, qid)}
        for stat, b in stats.items():
            row[stat] = {
                k: _finite(getattr(b, k)) or 0.0
                for k in ("q1", "median", "q3", "whisker_low", "whisker_high")
            }
        rows.append(row)
    per_zone = "/".join(str(v) for v in setting.per_zone.values())
    label = (
        f"{setting.evaluated:,} "
        + ("selections" if setting.exact else "sampled selections")
        + f" of {per_zone} sections per zone"
    )
    return {"label": label, "quantities": rows}


def _chain(q: Any) -> tuple[str, str]:
    """How a quantity's signal is evaluated, in words: (sliding mean, statistic)."""
    sm = q.sliding_mean
    sliding = f"a {sm.window_m.value:g} m sliding mean" if sm is not None else ""
    stat = q.statistic
    if stat.kind.value == "rms":
        statistic = "rms"
    elif stat.kind.value == "percentile":
        statistic = f"{stat.percentiles.value[0]:g} % percentile"
    else:
        lo, hi = stat.percentiles.value
        statistic = f"the larger of the {lo:g} % and {hi:g} % percentiles"
    return sliding, statistic


def render_report(root: Path, display: Mapping[str, dict[str, Any]] | None = None) -> str:
    """The report's HTML for a bag's payload folder ``root`` (a run's ``data/``).

    ``display``: each section's plot data (:func:`railval.display.section_display`) as the run
    built it while processing; when ``None`` it is built again from the bag's simulated
    signals and the case's measured data (:func:`railval.display.display_from_bag`).

    Long by reason: the template's context is gathered here, one key per part of the
    report, so that everything the template reads is in one place.
    """
    from jinja2 import Environment, select_autoescape

    from railval.diagnosis import diagnose
    from railval.display import display_from_bag
    from railval.evidence.archive import ArchivedRun, BagFiles

    with BagFiles(root) as files:
        run = ArchivedRun.read(files, data="")
    provenance, record, method2, table = run.provenance, run.record, run.method2, run.values
    profile = run.profile()
    case = _archived_case(root / "inputs")
    failed = record.get("failed_sections", {})
    missing: list[str] = []
    if display is None:
        display, missing = (
            display_from_bag(case, root / "outputs") if case is not None else ({}, [])
        )
    quantities = [_quantity_row(q) for q in method2["quantities"]]
    try:
        diagnosed = diagnose(table, profile)
    except InputError:
        diagnosed = []
    diagnosis = [{**d.as_dict(), "warnings": d.warnings()} for d in diagnosed]
    lines = [_robustness_line(r) for r in run.robustness]
    sections = [] if case is None else case.sections
    zones = _zone_rows(sections, failed)
    data = {
        "cap": SYMBOL_LIMIT,
        "quantities": _plotted_quantities(quantities, profile),
        "sections": _section_entries(sections, failed, dict(m.split(": ", 1) for m in missing)),
        "quantity_signals": {} if case is None else dict(case.quantities),
        "values": {
            f"{r.section}|{r.quantity}|{r.signal}": [_finite(r.simulated), _finite(r.measured)]
            for r in table.itertuples(index=False)
        },
        "display": dict(display),
        "diagnosis": diagnosis,
        "boxes": _boxes(table, profile, method2) if lines else None,
    }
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
        fmu_logs=_fmu_logs(record.get("section_logs", {})),
        section_count=sum(z["sections"] for z in zones),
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
        zones=zones,
        findings=[f for f in method2.get("findings", []) if f["severity"] != "notice"],
        robustness=lines,
        failed=failed,
        missing=missing,
        influence=[_influence_row(d) for d in diagnosis],
        points=POINTS,
        bokeh_js=_bokeh_js(),
        report_js=resources.files("railval.templates").joinpath("report.js").read_text("utf-8"),
        data_json=_json_for_script(data),
    )


def _quantity_row(q: dict[str, Any]) -> dict[str, Any]:
    """One row of the report's Method 2 table from the archived quantity ``q``: means and
    stds to 1 % of their limits, normalised values as displayed and raw."""
    decimals = max(0, 2 - math.floor(math.log10(q["limit_std"]))) if q["limit_std"] else 3
    return {
        "quantity": q["quantity"],
        "label": q["symbol"] if q["unit"] in ("", "-", "1") else f"{q['symbol']} [{q['unit']}]",
        "symbol": q["symbol"],
        "unit": q["unit"],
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


def _robustness_line(r: dict[str, Any]) -> str:
    """An archived robustness setting as the report's sentence."""
    return (
        f"{100 * r['share_validated']:.1f} % of the {r['combinations']:,} selections of "
        f"{'/'.join(str(v) for v in r['per_zone'].values())} sections per zone validate"
        + (" (all enumerated)" if r["exact"] else f" ({r['evaluated']:,} sampled)")
    )


def _zone_rows(sections: Sequence[Any], failed: Mapping[str, str]) -> list[dict[str, int]]:
    """Sections and failed sections per zone, in the zones' order."""
    section_zones = {s.id: s.zone for s in sections}
    rows = []
    for zone in sorted(set(section_zones.values())):
        ids = [i for i, z in section_zones.items() if z == zone]
        rows.append(
            {"zone": int(zone), "sections": len(ids), "failed": sum(i in failed for i in ids)}
        )
    return rows


def _plotted_quantities(quantities: list[dict[str, Any]], profile: Any) -> list[dict[str, Any]]:
    """The quantities as the page's script draws them: raw normalised values and each
    one's processing chain (sliding mean, statistic)."""
    chains = {}
    for qid in (q["quantity"] for q in quantities):
        if qid in profile.quantities:
            sliding, statistic = _chain(profile.quantities[qid])
            chains[qid] = {"sliding_mean": sliding, "statistic": statistic}
    return [
        {
            "quantity": q["quantity"],
            "symbol": q["symbol"],
            "label": q["label"],
            "unit": q["unit"],
            "normalised_mean": q["normalised_mean_raw"],
            "normalised_std": q["normalised_std_raw"],
            **chains.get(q["quantity"], {"sliding_mean": "", "statistic": ""}),
        }
        for q in quantities
    ]


def _section_entries(
    sections: Sequence[Any], failed: Mapping[str, str], missing: Mapping[str, str]
) -> list[dict[str, Any]]:
    """Each section as the page's script lists it: zone, speed, length, why it has no
    values (failed) or no plot (missing)."""
    return [
        {
            "id": s.id,
            "zone": int(s.zone),
            "speed_kmh": round(s.speed * 3.6, 1),
            "length_m": round(s.length_m, 1),
            "failed": failed.get(s.id),
            "missing": missing.get(s.id),
        }
        for s in sections
    ]


def _influence_row(d: dict[str, Any]) -> dict[str, Any]:
    """A quantity's diagnosis as the report's influence table row (the three sections
    that move it most)."""
    return {
        "symbol": d["symbol"],
        "normalised_mean": _normalised(d["normalised_mean"]),
        "normalised_std": _normalised(d["normalised_std"]),
        "top": d["influence"][:3],
        "warnings": d["warnings"],
    }


def _fmu_logs(logs: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The sections whose FMU logged warnings or errors or wrote output, with the counts."""
    rows = [
        {
            "section": sid,
            "warnings": entry.get("warnings", 0),
            "errors": entry.get("errors", 0),
            "output_chars": entry.get("output_chars", 0),
        }
        for sid, entry in sorted(logs.items())
    ]
    return [g for g in rows if g["warnings"] or g["errors"] or g["output_chars"]]


def write_report(
    root: Path, out: Path, display: Mapping[str, dict[str, Any]] | None = None
) -> Path:
    """Render the report of the payload folder ``root`` into ``out`` (atomically)."""
    write_text_atomic(render_report(root, display), out)
    return out
