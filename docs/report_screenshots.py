"""Regenerate the report screenshots in docs/ from a run of cases/coach-demo.

    uv run railval demo
    uv run python docs/report_screenshots.py [RUN]

RUN defaults to the newest run of cases/coach-demo. Needs Chromium (as the report tests).
Writes report-demo.png (top of the page), report-diagnosis.png (what drives a quantity)
and report-signals.png (one section's signals of one quantity, as evaluated).
"""

from __future__ import annotations

import base64
import json
import sys
from pathlib import Path

from railval.evidence.chromium import Browser

DOCS = Path(__file__).parent


def element_shot(page, selector_top: str, selector_bottom: str, out: Path) -> None:  # type: ignore[no-untyped-def]
    """A PNG of the page from the top of one element to the bottom of another."""
    a, b = json.dumps(selector_top), json.dumps(selector_bottom)
    box = page.evaluate(
        f"(() => {{ const a = document.querySelector({a}).getBoundingClientRect();"
        f" const b = document.querySelector({b}).getBoundingClientRect();"
        " return [a.top + scrollY, b.bottom + scrollY]; })()"
    )
    top, bottom = box
    shot = page.browser.send(
        "Page.captureScreenshot",
        {
            "captureBeyondViewport": True,
            "clip": {"x": 0, "y": top - 10, "width": 1200, "height": bottom - top + 20, "scale": 1},
        },
        session=page.session,
    )
    out.write_bytes(base64.b64decode(shot["data"]))
    print(f"wrote {out}")


def main() -> None:
    runs = DOCS.parent / "cases" / "coach-demo" / "runs"
    run = Path(sys.argv[1]) if len(sys.argv) > 1 else sorted(runs.iterdir())[-1]
    html = run / "data" / "outputs" / "report.html"
    with Browser() as browser:
        page = browser.open(
            html.resolve().as_uri() + "#section=Z3S02&quantity=y_q_max", width=1200, height=2400
        )
        assert page.wait_for("document.body && document.body.dataset.ready") == "yes"
        element_shot(page, "h1", "#normalised-plot", DOCS / "report-demo.png")
        element_shot(page, "#influence-summary", "#signal-table", DOCS / "report-diagnosis.png")
        element_shot(page, "#signals", "#section-plots", DOCS / "report-signals.png")
        assert page.errors() == [], page.errors()


if __name__ == "__main__":
    main()
