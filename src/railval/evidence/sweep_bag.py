"""A sweep's evidence: one BagIt bag holding every variant's run and the sweep table.

``CASE/runs/<UTC timestamp>-sweep-<short id>/`` (``docs/sweep.md``)::

    bagit.txt  bag-info.txt  manifest-sha256.txt  tagmanifest-sha256.txt
    data/sweep.json        the sweep table: each variant's parameter values, verdict,
                           normalised values per quantity, robustness share and folder;
                           the bisection's result; railval's version, the command
    data/sweep.csv         the same, one row per variant and quantity
    data/report.html       the table and each quantity's normalised mean and std drawn
                           against the parameter (self-contained: inline SVG)
    data/variants/01/ ...  each variant's run: a complete run bag (:mod:`.bag`), which
                           ``verify``, ``reproduce``, ``report`` and ``compare`` take as
                           it is

Written under a temporary name and renamed when the sweep is complete (an interrupted
sweep leaves nothing); each variant's bag is written into it as soon as the variant is
scored. ``verify`` checks the outer bag's checksums, every variant bag as a run bag, and
the sweep table against each variant's own method2.json and robustness.json;
``reproduce`` runs every variant again.
"""

from __future__ import annotations

import contextlib
import html
import json
import math
import re
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from railval import __version__
from railval.errors import InputError
from railval.evidence.bag import relative_command, utc_stamp, write_bag
from railval.io import atomic_directory, json_safe

if TYPE_CHECKING:
    from railval.case import Case
    from railval.pipeline import RunResult

SWEEP = "data/sweep.json"
FORMAT = "railval sweep 1"
CHART_CAP = 20.0  # largest normalised value drawn; larger ones are drawn at the cap
COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2"]  # the series'


class SweepWriter:
    """The sweep bag being written (see :func:`sweep_bag`)."""

    def __init__(self, case: Case, partial: Path, target: Path, command: list[str]) -> None:
        self.case = case
        self.partial = partial
        self.target = target
        self.command = command
        (partial / "variants").mkdir()

    def save(self, number: int, result: RunResult) -> Path:
        """Archive variant ``number`` (1, 2, ...) as the run bag ``variants/NN``; returns
        where it will be once the sweep bag is complete."""
        name = folder_name(number)
        write_bag(result, command=self.command, parent=self.partial / "variants", name=name)
        return self.target / "data" / "variants" / name

    def finish(self, table: dict[str, Any]) -> None:
        """Write the sweep table and report, and make the whole a bag."""
        import bagit  # type: ignore[import-untyped]

        stamp = utc_stamp()
        payload = {
            "format": FORMAT,
            **table,
            "railval": __version__,
            "command": relative_command(self.command, self.case.root),
            "created_utc": stamp,
            "files": ["report.html", "sweep.csv", "sweep.json"],
        }
        (self.partial / "sweep.json").write_text(
            json.dumps(json_safe(payload), indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
        )
        sweep_frame(payload).to_csv(self.partial / "sweep.csv", index=False)
        (self.partial / "report.html").write_text(render_sweep_report(payload), encoding="utf-8")
        counts = pd.Series([v["verdict"] for v in payload["variants"]]).value_counts()
        bagit.make_bag(
            str(self.partial),
            bag_info={
                "Source-Organization": "railval",
                "External-Description": f"railval {__version__} sweep of case {self.case.name}",
                "External-Identifier": self.target.name,
                "Railval-Case": self.case.name,
                "Railval-Kind": "sweep",
                "Railval-Variants": str(len(payload["variants"])),
                "Railval-Verdicts": ", ".join(f"{n} {v}" for v, n in counts.items()),
                "Railval-Synthetic": "yes" if self.case.synthetic else "no",
            },
            checksums=["sha256"],
            processes=1,
        )


def folder_name(number: int) -> str:
    """The folder of variant ``number`` inside ``data/variants/``."""
    return f"{number:02d}"


@contextlib.contextmanager
def sweep_bag(case: Case, command: list[str] | None = None) -> Iterator[SweepWriter]:
    """A new sweep bag ``CASE/runs/<UTC timestamp>-sweep-<short id>``, complete (and
    renamed into place) only when the block ends after :meth:`SweepWriter.finish`;
    removed on any error or interruption."""
    runs = case.root / "runs"
    if runs.is_symlink():
        raise InputError("a symbolic link; run folders are written only inside the case", path=runs)
    stamp = utc_stamp()
    target = runs / f"{stamp}-sweep-{uuid.uuid4().hex[:8]}"
    made = not runs.exists()
    try:
        with atomic_directory(target) as partial:
            writer = SweepWriter(case, partial, target, command or sys.argv)
            yield writer
            if not (partial / "bagit.txt").is_file():
                raise RuntimeError("sweep_bag: the block ended without SweepWriter.finish")
    except BaseException:
        if made:  # the runs folder made for this sweep goes with it
            with contextlib.suppress(OSError):
                runs.rmdir()
        raise


def sweep_frame(payload: dict[str, Any]) -> pd.DataFrame:
    """The sweep table, one row per variant and quantity."""
    names = list(dict.fromkeys(n for v in payload["variants"] for n in v["values"]))
    rows = []
    for v in payload["variants"]:
        for q in v["quantities"] or [{}]:
            rows.append(
                {
                    "variant": v.get("bag") or "",
                    **{n: v["values"].get(n) for n in names},
                    "verdict": v["verdict"],
                    "quantity": q.get("quantity"),
                    "symbol": q.get("symbol"),
                    "normalised_mean": q.get("normalised_mean"),
                    "normalised_std": q.get("normalised_std"),
                    "passed": q.get("passed"),
                    "robustness_share": v["robustness_share"],
                }
            )
    return pd.DataFrame(rows)


# -- the report ------------------------------------------------------------------------


def _number(x: Any) -> float | None:
    if isinstance(x, bool):
        return float(x)
    if isinstance(x, int | float) and math.isfinite(x):
        return float(x)
    return None


def _shown(x: Any, digits: int = 3) -> str:
    value = _number(x)
    return "not finite" if value is None else f"{value:.{digits}g}"


def chart_series(payload: dict[str, Any]) -> tuple[str, dict[str, dict[str, list[Any]]]]:
    """What the report draws: the x parameter (the bisection's, else the first swept)
    and per quantity symbol, per series (the other parameters' values; ``""`` when
    there are none), the points ``(x, normalised mean, normalised std)`` by x."""
    variants = payload["variants"]
    names = list(dict.fromkeys(n for v in variants for n in v["values"]))
    x_name = payload.get("boundary", {}).get("parameter") or (names[0] if names else "")
    series: dict[str, dict[str, list[Any]]] = {}
    for v in variants:
        x = _number(v["values"].get(x_name))
        if x is None:
            continue
        others = ", ".join(f"{n} = {v['values'][n]:.6g}" for n in names if n != x_name)
        for q in v["quantities"]:
            points = series.setdefault(q["symbol"], {}).setdefault(others, [])
            points.append((x, _number(q["normalised_mean"]), _number(q["normalised_std"])))
    for by_series in series.values():
        for points in by_series.values():
            points.sort(key=lambda p: p[0])
    return x_name, series


def _svg(symbol: str, x_name: str, unit: str, by_series: dict[str, list[Any]]) -> str:
    """One quantity's chart: |normalised mean| (solid, circles) and normalised std
    (dashed, squares) against the parameter, the limit 1 as a red line."""
    w, h, left, right, top, bottom = 360, 220, 48, 12, 24, 40
    xs = [p[0] for pts in by_series.values() for p in pts]
    ys = [abs(y) for pts in by_series.values() for p in pts for y in p[1:] if y is not None]
    x0, x1 = (min(xs), max(xs)) if xs else (0.0, 1.0)
    if x1 == x0:
        x0, x1 = x0 - 0.5, x1 + 0.5
    y1 = min(CHART_CAP, max([1.2, *(1.1 * y for y in ys)]))

    def px(x: float) -> float:
        return left + (x - x0) / (x1 - x0) * (w - left - right)

    def py(y: float) -> float:
        return top + (1 - min(abs(y), y1) / y1) * (h - top - bottom)

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
        f'viewBox="0 0 {w} {h}" role="img" aria-label="{html.escape(symbol)}">',
        f'<text x="{left}" y="14" font-size="12" font-weight="bold">{html.escape(symbol)}</text>',
        f'<line x1="{left}" y1="{h - bottom}" x2="{w - right}" y2="{h - bottom}" stroke="#444"/>',
        f'<line x1="{left}" y1="{top}" x2="{left}" y2="{h - bottom}" stroke="#444"/>',
        f'<line x1="{left}" y1="{py(1):.1f}" x2="{w - right}" y2="{py(1):.1f}" stroke="#d62728" '
        'stroke-width="1"/>',
        f'<text x="{left - 4}" y="{py(1) + 4:.1f}" font-size="10" text-anchor="end">1</text>',
        f'<text x="{left - 4}" y="{top + 4}" font-size="10" text-anchor="end">{y1:.3g}</text>',
        f'<text x="{left - 4}" y="{h - bottom + 4}" font-size="10" text-anchor="end">0</text>',
    ]
    for x in sorted(set(xs)):
        out.append(
            f'<text x="{px(x):.1f}" y="{h - bottom + 14}" font-size="10" '
            f'text-anchor="middle">{x:.4g}</text>'
        )
    label = x_name + (f" [{unit}]" if unit not in ("", "1", "-") else "")
    out.append(
        f'<text x="{(left + w - right) / 2:.0f}" y="{h - 6}" font-size="11" '
        f'text-anchor="middle">{html.escape(label)}</text>'
    )
    for k, (name, points) in enumerate(by_series.items()):
        out.extend(_svg_series(points, name, COLOURS[k % len(COLOURS)], px, py))
    out.append("</svg>")
    return "".join(out)


def _svg_series(points: list[Any], name: str, colour: str, px: Any, py: Any) -> list[str]:
    """One series' lines and markers (``px``, ``py``: value -> pixel)."""
    out = []
    for which, dash in ((1, ""), (2, ' stroke-dasharray="5,3"')):
        finite = [(p[0], p[which]) for p in points if p[which] is not None]
        if len(finite) > 1:
            path = " ".join(f"{px(x):.1f},{py(y):.1f}" for x, y in finite)
            out.append(
                f'<polyline points="{path}" fill="none" stroke="{colour}"'
                f' stroke-width="1.5"{dash}/>'
            )
        for x, y in finite:
            title = f"{'|mean|' if which == 1 else 'std'}/limit {abs(y):.3g} at {x:.6g}"
            if name:
                title += f" ({name})"
            shape = (
                f'<circle cx="{px(x):.1f}" cy="{py(y):.1f}" r="3"'
                if which == 1
                else f'<rect x="{px(x) - 3:.1f}" y="{py(y) - 3:.1f}" width="6" height="6"'
            )
            out.append(
                f'{shape} fill="{colour}"><title>{html.escape(title)}</title>'
                f"{'</circle>' if which == 1 else '</rect>'}"
            )
    return out


def render_sweep_report(payload: dict[str, Any]) -> str:
    """The sweep's self-contained HTML report: what was swept, the table, the boundary
    and each quantity's chart."""
    parts = [*_report_head(payload), *_report_table(payload), *_report_charts(payload)]
    return "\n".join([*parts, "</body></html>"]) + "\n"


def _report_head(payload: dict[str, Any]) -> list[str]:
    e = html.escape
    head = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>railval sweep: {e(payload['case'])}</title>",
        "<style>body{font-family:sans-serif;margin:1.5em;max-width:80em}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px;"
        "text-align:right}th{background:#eee}.bad{color:#b00}.ok{color:#070}"
        ".warn{background:#fff3cd;padding:4px}figure{display:inline-block;margin:4px}"
        "</style></head><body>",
        f"<h1>Sweep of case {e(payload['case'])}</h1>",
        f"<p>railval {e(str(payload.get('railval', '')))}, profile "
        f"{e(str(payload.get('profile', '')))}, {len(payload['variants'])} variant(s), "
        f"written {e(str(payload.get('created_utc', '')))}</p>",
    ]
    if payload.get("synthetic"):
        head.append("<p class='warn'>SYNTHETIC measurements: not evidence about a vehicle.</p>")
    if payload.get("provisional_limits"):
        head.append(
            "<p class='warn'>Provisional validation limits (not verified against the "
            f"standard): {e(', '.join(payload['provisional_limits']))}.</p>"
        )
    return head


def _report_table(payload: dict[str, Any]) -> list[str]:
    e = html.escape
    variants = payload["variants"]
    names = list(dict.fromkeys(n for v in variants for n in v["values"]))
    units = payload.get("units", {})
    rows = ["<table><tr><th>variant</th>"]
    rows += [f"<th>{e(n)} [{e(units.get(n) or '-')}]</th>" for n in names]
    rows.append(
        "<th>verdict</th><th>worst |mean|/lim</th><th>worst std/lim</th><th>robustness</th></tr>"
    )
    for v in variants:
        folder = v.get("bag") or ""
        link = f"<a href='{e(folder)}/data/outputs/report.html'>{e(folder)}</a>" if folder else "-"
        cls = "ok" if v["verdict"] == "validated" else "bad"
        share = v["robustness_share"]
        mean, std = v["worst_normalised_mean"], v["worst_normalised_std"]
        rows.append(
            f"<tr><td>{link}</td>"
            + "".join(f"<td>{_shown(v['values'].get(n), 6)}</td>" for n in names)
            + f"<td class='{cls}'>{e(v['verdict'])}</td>"
            f"<td>{_shown(mean['value'])} {e(mean['quantity'])}</td>"
            f"<td>{_shown(std['value'])} {e(std['quantity'])}</td>"
            f"<td>{'-' if share is None else f'{100 * share:.0f} %'}</td></tr>"
        )
    rows.append("</table>")
    boundary = payload.get("boundary")
    if boundary:
        unit = units.get(boundary["parameter"], "")
        if boundary["found"]:
            rows.append(
                f"<p><b>{e(boundary['parameter'])}</b>: the verdict changes between "
                f"{boundary['low']:.6g} ({e(boundary['verdict_low'])}) and "
                f"{boundary['high']:.6g} ({e(boundary['verdict_high'])}) {e(unit)}</p>"
            )
        else:
            rows.append(
                f"<p class='warn'>{e(boundary['parameter'])}: no boundary found: "
                f"{e(boundary['reason'])}</p>"
            )
    return rows


def _report_charts(payload: dict[str, Any]) -> list[str]:
    e = html.escape
    x_name, series = chart_series(payload)
    charts = [
        "<h2>Normalised values against the parameter</h2>",
        "<p>Per quantity: |mean| / limit (solid, circles) and std / limit (dashed, "
        "squares) of simulation - measurement (EN 14363:2016 Method 2), against "
        f"{e(x_name)}; validated needs every value at most 1 (red line). Values above "
        f"{CHART_CAP:g} are drawn at {CHART_CAP:g}; values that are not finite are left "
        "out (the table names them). Series (colours): the other parameters' values.</p>",
    ]
    unit = payload.get("units", {}).get(x_name, "")
    for symbol, by_series in series.items():
        legend = "; ".join(
            f"<span style='color:{COLOURS[k % len(COLOURS)]}'>&#9632;</span> {e(n)}"
            for k, n in enumerate(by_series)
            if n
        )
        charts.append(
            f"<figure>{_svg(symbol, x_name, unit, by_series)}"
            + (f"<figcaption>{legend}</figcaption>" if legend else "")
            + "</figure>"
        )
    return charts


def is_sweep(files: Any) -> bool:
    """True when the bag (:class:`~railval.evidence.archive.BagFiles`) is a sweep's."""
    return bool(files.exists(SWEEP))


def variant_folders(files: Any) -> tuple[dict[str, Any], list[str]]:
    """The sweep table and its variants' folders (``data/variants/NN``), as listed.

    Raises
    ------
    InputError
        sweep.json unreadable or not a sweep table.
    """
    try:
        payload = json.loads(files.read_text(SWEEP))
    except (ValueError, UnicodeDecodeError, OSError) as exc:
        raise InputError(f"{SWEEP}: cannot be read: {exc}", path=files.path) from exc
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise InputError(f"{SWEEP}: not a railval sweep table ({FORMAT!r})", path=files.path)
    variants = payload.get("variants")
    if not isinstance(variants, list) or not variants:
        raise InputError(f"{SWEEP}: no list of variants", path=files.path)
    folders = []
    for k, v in enumerate(variants):
        bag = v.get("bag") if isinstance(v, dict) else None
        # exactly variants/NN: a folder named otherwise (../, an absolute path) is refused
        if not isinstance(bag, str) or re.fullmatch(r"variants/[0-9]{2,}", bag) is None:
            raise InputError(
                f"{SWEEP}: variant {k + 1} names no folder variants/NN ({bag!r})", path=files.path
            )
        quantities = v.get("quantities")
        if not isinstance(quantities, list) or not all(isinstance(q, dict) for q in quantities):
            raise InputError(f"{SWEEP}: variant {bag} has no list of quantities", path=files.path)
        if not isinstance(v.get("values"), dict):
            raise InputError(f"{SWEEP}: variant {bag} has no parameter values", path=files.path)
        folders.append(f"data/{bag}")
    if len(set(folders)) != len(folders):
        raise InputError(f"{SWEEP}: a variant folder is named twice", path=files.path)
    files_listed = payload.get("files")
    if not isinstance(files_listed, list) or not all(isinstance(n, str) for n in files_listed):
        raise InputError(f"{SWEEP}: no list of its files", path=files.path)
    return payload, folders


def sweep_inconsistencies(files: Any, payload: dict[str, Any], say: Any) -> None:
    """The sweep table against each variant's own run files and against sweep.csv."""
    import io

    from railval.evidence.verify import differs

    for v in payload.get("variants", []):
        where = f"{SWEEP} variant {v.get('bag')}"
        folder = f"data/{v.get('bag')}/data/outputs"
        try:
            method2 = json.loads(files.read_text(f"{folder}/method2.json"))
            robustness = json.loads(files.read_text(f"{folder}/robustness.json"))
        except (KeyError, FileNotFoundError, ValueError, OSError):
            say(f"{where}: its run's method2.json or robustness.json cannot be read")
            continue
        if not isinstance(method2, dict) or not isinstance(robustness, list):
            say(f"{where}: its run's method2.json or robustness.json is not a run's")
            continue
        if v.get("verdict") != method2.get("verdict"):
            say(f"{where}: verdict {v.get('verdict')!r}, its run says {method2.get('verdict')!r}")
        by_id = {q.get("quantity"): q for q in method2.get("quantities", []) if isinstance(q, dict)}
        for q in v.get("quantities", []):
            run_q = by_id.get(q.get("quantity"), {})
            for key in ("normalised_mean", "normalised_std", "passed"):
                if differs(q.get(key), run_q.get(key)):
                    say(
                        f"{where}: {q.get('quantity')}.{key} is {q.get(key)!r}, its run's "
                        f"method2.json has {run_q.get(key)!r}"
                    )
        first = robustness[0] if robustness and isinstance(robustness[0], dict) else {}
        share = first.get("share_validated")
        if differs(v.get("robustness_share"), share):
            say(f"{where}: robustness share {v.get('robustness_share')!r}, its run has {share!r}")
    name = "data/sweep.csv"
    if not files.exists(name):
        say(f"{name} is missing")
    else:
        try:
            table = pd.read_csv(io.BytesIO(files.read_bytes(name)))
        except (ValueError, UnicodeDecodeError) as exc:
            say(f"{name}: cannot be read: {exc}")
            return
        want = sweep_frame(payload)
        if list(table.columns) != list(want.columns) or len(table) != len(want):
            say(f"{name}: {len(table)} rows, columns {list(table.columns)}: not {SWEEP}'s table")
        else:
            for column in ("normalised_mean", "normalised_std", "robustness_share"):
                for i, (a, b) in enumerate(zip(table[column], want[column], strict=True)):
                    a_, b_ = _number(a), _number(b)
                    if differs(a_, b_):
                        say(f"{name} row {i + 2}: {column} is {a_!r}, {SWEEP} has {b_!r}")
    listed = {f"data/{n}" for n in payload.get("files", [])}
    folders = {f"data/{v.get('bag')}/" for v in payload.get("variants", []) if v.get("bag")}
    for n in sorted(files.names()):
        if n.startswith("data/") and not any(n.startswith(f) for f in folders):
            if n not in listed:
                say(f"{n}: neither a variant's file nor one {SWEEP} lists (added to the bag)")
    for n in sorted(listed - files.names()):
        say(f"{n}: listed in {SWEEP} but not in the bag")
