"""EN 14363:2016 Validation Method 2: scoring simulation against measurement.

Per validation quantity, the differences simulation - measurement of the characteristic
values over all its signals and sections give a mean and a standard deviation; each is
divided by its validation limit (the mean by magnitude). The model is validated when,
for every quantity, both normalised values are <= 1 ([seed-slides] in docs/sources.md).

Before scoring, the design of the comparison is checked and every problem collected
(:func:`design_findings`, also used by ``railval case check`` before anything is
simulated): at least 3 sections per zone, 2 signals and 24 values per quantity, equal
numbers of sections per zone (an error by default: the seeds show that many easy
sections in one zone can hide a weak model), no duplicate (section, signal) values, no
section in two zones; missing or non-finite values. Errors make the verdict
``incomplete``.
"""

from railval.method2.design import design_findings
from railval.method2.result import (
    COLUMNS,
    Finding,
    Method2Result,
    QuantityScore,
    Severity,
    Verdict,
    scores_by_quantity,
)
from railval.method2.score import score

__all__ = [
    "COLUMNS",
    "Finding",
    "Method2Result",
    "QuantityScore",
    "Severity",
    "Verdict",
    "design_findings",
    "score",
    "scores_by_quantity",
]
