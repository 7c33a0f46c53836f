"""Box plots of the section-selection study, like the seed paper's Figures 3 and 4:
per quantity the normalised mean and standard deviation over the combinations, with the
validation limit at 1."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from railval.io import atomic_path
from railval.robustness import Study

CAP = 20.0  # largest normalised value shown: a far outlier would flatten every box


def box_plots(studies: Sequence[Study], path: str | Path) -> Path:
    """Draw one row per case (its first setting), normalised mean and std side by side;
    the format follows the file name (``.png``, ``.svg``, ``.pdf``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, axes = plt.subplots(len(studies), 2, figsize=(12, 3.6 * len(studies)), squeeze=False)
    for row, s in zip(axes, studies, strict=True):
        setting = s.settings[0]
        for ax, stat in zip(row, ("mean", "std"), strict=True):
            stats = []
            for q in s.quantities:
                b = setting.box[q][stat]
                stats.append(
                    {
                        "label": s.symbols[q],
                        "med": b.median,
                        "q1": b.q1,
                        "q3": b.q3,
                        "whislo": b.whisker_low,
                        "whishi": b.whisker_high,
                        "fliers": [],
                    }
                )
            ax.bxp(stats, showfliers=False)
            ax.axhline(1.0, color="red", linewidth=1.2, label="validation limit")
            top = max(setting.box[q][stat].whisker_high for q in s.quantities)
            capped = top > CAP
            ax.set_ylim(0.0, CAP if capped else max(1.2, 1.05 * top))
            ax.set_title(
                f"{s.name}: normalised {stat}, {setting.label} per zone "
                f"({100 * setting.share:.2f} % validated)"
                + (f"; axis cut at {CAP:g}" if capped else ""),
                fontsize=9,
            )
            ax.tick_params(axis="x", labelrotation=60, labelsize=8)
            ax.set_ylabel("|mean| / limit" if stat == "mean" else "std / limit")
            ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    with atomic_path(path) as partial:
        fig.savefig(partial, format=path.suffix.lstrip(".") or "png", dpi=110)
    plt.close(fig)
    return path
