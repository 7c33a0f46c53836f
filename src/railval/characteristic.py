"""Characteristic values: one number per section, quantity and signal.

EN 14363:2016 processing as railval applies it (``docs/processing.md``): a quantity's
chain (filter on the time axis, distance at constant speed, optional sliding mean,
statistic) from :mod:`railval.signals`, with the profile's rules evaluated by
:mod:`railval.compliance`. Measured and simulated signals go through the same function.

Pure: a section's simulated signals and measured frame in, its rows out
(:func:`section_values`), and the tidy table assembled from the sections' rows
(:func:`assemble`); no file is read here.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from railval import compliance
from railval.case import Case, Section
from railval.errors import InputError, StandardComplianceWarning
from railval.profile import Profile, Quantity, Zone
from railval.signals import (
    Butterworth,
    butterworth,
    percentile,
    rms,
    signed_max,
    sliding_mean,
)
from railval.simulation import SectionRun
from railval.units import factor

COLUMNS = ("section", "zone", "quantity", "signal", "unit", "simulated", "measured")


def characteristic_value(
    values: np.ndarray,
    sample_rate: float,
    speed_m_s: float,
    quantity: Quantity,
    *,
    percentile_method: str = "linear",
    profile: Profile | None = None,
    zone: Zone | None = None,
    context: str = "",
) -> float:
    """Process one signal of one section through a quantity's chain.

    Filter (on the time axis), convert to distance at constant speed, optional sliding
    mean, then the statistic; finally converted from ``quantity.signal_unit`` to
    ``quantity.unit`` (e.g. N to kN).

    Parameters
    ----------
    values
        Uniformly sampled signal over the section proper (lead-in removed), in
        ``quantity.signal_unit``.
    sample_rate
        Sampling rate. [Hz]
    speed_m_s
        Constant speed in the section. [m s⁻¹]
    quantity
        The profile's quantity.
    percentile_method
        numpy percentile method (profile ``design.percentile_method``).
    profile, zone
        With a profile, its rules ``sampling_rate`` and (with the section's zone)
        ``section_length`` are applied to this signal.
    context
        Names the section and signal in warnings and errors.

    Returns
    -------
    float
        The characteristic value, in ``quantity.unit``.

    Warns
    -----
    StandardComplianceWarning
        A profile rule of severity ``warning`` does not hold.
    """
    y = np.asarray(values, dtype=float)
    where = context or quantity.id
    _check(y, sample_rate, speed_m_s, quantity, profile, zone, where)
    y = _filter(quantity, sample_rate).apply(y)
    return _reduce(y, sample_rate, speed_m_s, quantity, percentile_method, where)


def characteristic_values(
    signals: Sequence[tuple[Quantity, np.ndarray]],
    sample_rate: float,
    speed_m_s: float,
    *,
    percentile_method: str = "linear",
    profile: Profile | None = None,
    context: str = "",
    window: slice | None = None,
    traces: list[tuple[np.ndarray, np.ndarray]] | None = None,
) -> list[float]:
    """:func:`characteristic_value` of several signals of one section, sampled alike.

    The same chain for each signal; each filter design runs once over all the signals
    of equal length that share it (a section's 24 signals share a few filters, and a
    call's fixed cost was most of the processing time). The values are those of
    :func:`characteristic_value`, signal by signal.

    Parameters
    ----------
    signals
        ``(quantity, values)`` pairs, as for :func:`characteristic_value`.
    sample_rate, speed_m_s, percentile_method, profile, context
        As for :func:`characteristic_value` (``context`` names the section).
    window
        The samples of the section proper: each signal is filtered whole (margins
        before and after the section included, so that the filters' edge transients
        fall there) and reduced over ``window`` only. Default: all samples.
    traces
        When given, receives per pair the processed signal as it was evaluated
        ``(distance from the window's start [m], values in the quantity's unit)``: after
        the filter and, where the quantity has one, the sliding mean (for the report).

    Returns
    -------
    list[float]
        One characteristic value per pair, in its quantity's unit, in order.
    """
    arrays = [np.asarray(values, dtype=float) for _, values in signals]
    window = window if window is not None else slice(None)
    groups: dict[tuple[object, ...], list[int]] = {}
    for i, ((quantity, _), y) in enumerate(zip(signals, arrays, strict=True)):
        where = context or quantity.id
        _check(y[window], sample_rate, speed_m_s, quantity, profile, None, where)
        f = quantity.filter
        key = (f.type.value, tuple(f.cutoff_hz.value), f.order.value, f.zero_phase.value, y.size)
        groups.setdefault(key, []).append(i)
    filtered: list[np.ndarray] = [np.empty(0)] * len(arrays)
    for members in groups.values():
        quantity = signals[members[0]][0]
        rows = _filter(quantity, sample_rate).apply(np.stack([arrays[i] for i in members]))
        for i, row in zip(members, rows, strict=True):
            filtered[i] = row
    return [
        _reduce(
            y[window],
            sample_rate,
            speed_m_s,
            quantity,
            percentile_method,
            context or quantity.id,
            traces,
        )
        for (quantity, _), y in zip(signals, filtered, strict=True)
    ]


def _check(
    y: np.ndarray,
    sample_rate: float,
    speed_m_s: float,
    quantity: Quantity,
    profile: Profile | None,
    zone: Zone | None,
    where: str,
) -> None:
    if profile is not None:
        compliance.enforce(compliance.sampling_rate(profile, quantity, sample_rate, where))
        length = speed_m_s * y.size / sample_rate  # each sample stands for 1/fs of running
        compliance.enforce(compliance.section_length(profile, zone, round(length, 6), where))


def _filter(quantity: Quantity, sample_rate: float) -> Butterworth:
    f = quantity.filter
    return butterworth(
        f.type.value, f.cutoff_hz.value, f.order.value, sample_rate, f.zero_phase.value
    )


def _reduce(
    y: np.ndarray,
    sample_rate: float,
    speed_m_s: float,
    quantity: Quantity,
    percentile_method: str,
    where: str,
    traces: list[tuple[np.ndarray, np.ndarray]] | None = None,
) -> float:
    """A filtered signal's sliding mean (where the quantity has one), statistic and unit;
    the processed signal appended to ``traces`` (distance [m], quantity's unit)."""
    scale = factor(quantity.signal_unit, quantity.unit)
    distance = speed_m_s * (np.arange(y.size) / sample_rate)  # to_distance, from 0
    if quantity.sliding_mean is not None:
        distance, y = sliding_mean(
            distance,
            y,
            quantity.sliding_mean.window_m.value,
            quantity.sliding_mean.step_m.value,
        )
        if y.size == 0:
            raise InputError(f"{where}: section shorter than the sliding-mean window")
    if traces is not None:
        traces.append((distance, scale * y))
    return scale * _statistic(y, quantity, percentile_method)


def _statistic(y: np.ndarray, quantity: Quantity, percentile_method: str) -> float:
    stat = quantity.statistic
    if stat.kind.value == "rms":
        return rms(y)
    assert stat.percentiles is not None  # guaranteed by the profile loader
    if stat.kind.value == "percentile":
        return percentile(y, stat.percentiles.value[0], percentile_method)
    assert stat.signed_max_rule is not None
    low, high = (percentile(y, p, percentile_method) for p in stat.percentiles.value)
    return signed_max(low, high, stat.signed_max_rule.value)


SectionValues = tuple[list[dict[str, object]], list[str]]


@dataclass(frozen=True)
class Trace:
    """A signal over the section proper as processing saw it, for display.

    Attributes
    ----------
    x
        Time from the section start [s] (a signal as recorded) or distance from it [m]
        (a processed signal).
    y
        Values, in the quantity's unit.
    """

    x: np.ndarray
    y: np.ndarray


@dataclass
class SectionTraces:
    """What :func:`section_values` saw of one section, for the report.

    Attributes
    ----------
    signals
        Signal id -> (unit, simulated, measured) over the section proper against time,
        in the unit of the first quantity that uses the signal.
    processed
        (quantity id, signal id) -> (simulated, measured) after filter and sliding mean,
        against distance: what the statistic was taken of.
    """

    signals: dict[str, tuple[str, Trace, Trace]] = field(default_factory=dict)
    processed: dict[tuple[str, str], tuple[Trace, Trace]] = field(default_factory=dict)


def section_values(
    case: Case,
    section: Section,
    run: SectionRun,
    frame: pd.DataFrame,
    traces: SectionTraces | None = None,
) -> SectionValues:
    """One section's rows of the table (simulated and measured through the same chains)
    and the warnings its processing raised (the standard compliance warnings), for
    :func:`assemble`: each section on its own, so that a run can process its sections as
    they arrive from the executor (:mod:`railval.pipeline`). ``traces``, when given,
    receives the signals as processed (:class:`SectionTraces`)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", StandardComplianceWarning)
        rows = _section_rows(case, section, run, frame, traces)
    for w in caught:  # anything else is no standard-compliance finding: raised again
        if not issubclass(w.category, StandardComplianceWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return rows, [
        str(w.message) for w in caught if issubclass(w.category, StandardComplianceWarning)
    ]


def assemble(case: Case, values: Mapping[str, SectionValues]) -> tuple[pd.DataFrame, list[str]]:
    """The table and the warnings (each once) of the processed sections, in the case's
    order of sections whatever the order they were processed in."""
    rows: list[dict[str, object]] = []
    messages: list[str] = []
    for section in case.sections:
        if section.id in values:
            rows += values[section.id][0]
            messages += values[section.id][1]
    return pd.DataFrame(rows, columns=list(COLUMNS)), list(dict.fromkeys(messages))


def _section_rows(
    case: Case,
    section: Section,
    run: SectionRun,
    frame: pd.DataFrame,
    traces: SectionTraces | None = None,
) -> list[dict[str, object]]:
    """The value rows (section, quantity, signal, simulated, measured) of one section.

    Long by reason: the simulated and the measured side go through the same steps side
    by side (signals converted, filter extent, window, characteristic values, the
    report's traces), kept together so that no step is applied to one side only."""
    rows: list[dict[str, object]] = []
    profile = case.profile
    duration = section.duration_s
    t_m = frame.index.to_numpy(dtype=float)
    rate_m = 1.0 / float(np.median(np.diff(t_m)))
    # the section proper, 0 .. duration, of signals filtered whole: the simulated lead-in
    # and lead-out, and whatever margins the measured file has, take the filters' edge
    # transients (docs/processing.md)
    margin = float(profile.design.filter_margin_s.value)
    # every signal converted once: for the margins' extent and for the quantities
    simulated_all = case.simulated_signals(run.outputs)
    measured_all = case.measured_signals(frame)
    quantity_of = profile.quantities.__getitem__
    extent_s = filter_extent(
        run.time, duration, margin, [(quantity_of(q), v) for q, _, v in simulated_all]
    )
    extent_m = filter_extent(
        t_m, duration, margin, [(quantity_of(q), v) for q, _, v in measured_all]
    )
    window_m = _window(t_m[extent_m], duration)
    window_s = _window(run.time[extent_s], duration)
    zone = profile.zones.get(section.zone)
    # once per section, on the section as run (the sampled window)
    compliance.enforce(
        compliance.section_length(
            profile, zone, round(section.speed * duration, 6), f"section {section.id}"
        )
    )
    sim_signals, meas_signals, keys = [], [], []
    measured_by_key = {(qid, sid): values for qid, sid, values in measured_all}
    for qid, sid, sim in simulated_all:
        q = profile.quantities[qid]
        if section.zone not in q.zones.value:
            continue
        sim_signals.append((q, sim[extent_s]))
        meas_signals.append((q, measured_by_key[(qid, sid)][extent_m]))
        keys.append((qid, sid, q.unit))
    common = dict(percentile_method=profile.design.percentile_method.value, profile=profile)
    sim_traces: list[tuple[np.ndarray, np.ndarray]] | None = [] if traces is not None else None
    meas_traces: list[tuple[np.ndarray, np.ndarray]] | None = [] if traces is not None else None
    simulated = characteristic_values(
        sim_signals,
        run.rate_hz,
        section.speed,
        context=f"section {section.id}, simulated signals",
        window=window_s,
        traces=sim_traces,
        **common,
    )
    measured_values = characteristic_values(
        meas_signals,
        rate_m,
        section.speed,
        context=f"section {section.id}, measured signals",
        window=window_m,
        traces=meas_traces,
        **common,
    )
    if traces is not None and sim_traces is not None and meas_traces is not None:
        t_sim, t_meas = run.time[extent_s][window_s], t_m[extent_m][window_m]
        for i, (qid, sid, unit) in enumerate(keys):
            scale = factor(profile.quantities[qid].signal_unit, unit)
            if sid not in traces.signals:
                traces.signals[sid] = (
                    unit,
                    Trace(t_sim, scale * sim_signals[i][1][window_s]),
                    Trace(t_meas, scale * meas_signals[i][1][window_m]),
                )
            traces.processed[(qid, sid)] = (Trace(*sim_traces[i]), Trace(*meas_traces[i]))
    for (qid, sid, unit), s_value, m_value in zip(keys, simulated, measured_values, strict=True):
        rows.append(
            {
                "section": section.id,
                "zone": section.zone,
                "quantity": qid,
                "signal": sid,
                "unit": unit,
                "simulated": s_value,
                "measured": m_value,
            }
        )
    return rows


def _window(t: np.ndarray, duration: float) -> slice:
    """The samples of ``t`` (ascending, from the section start) within 0 .. duration."""
    lo = int(np.searchsorted(t, -1e-9, side="left"))
    hi = int(np.searchsorted(t, duration + 1e-9, side="right"))
    return slice(lo, hi)


def filter_extent(
    t: np.ndarray,
    duration: float,
    margin_s: float,
    signals: Sequence[tuple[Quantity, np.ndarray]],
) -> slice:
    """The samples a section's signals are filtered over: the section (0 .. duration)
    and up to ``margin_s`` before and after it, without the samples before the last and
    after the first one outside the section that is not finite or outside its
    quantity's plausible signal range in any of ``signals`` (e.g. a Y/Q at the first
    instants of a simulation, before the wheels carry load)."""
    from railval.method2.plausibility import implausible_samples

    lo = int(np.searchsorted(t, -margin_s - 1e-9, side="left"))
    hi = int(np.searchsorted(t, duration + margin_s + 1e-9, side="right"))
    proper = _window(t, duration)
    start, end = proper.start, proper.stop
    if signals:
        bad = np.zeros(t.size, dtype=bool)
        for q, values in signals:
            bad |= implausible_samples(q, values)
        before = np.flatnonzero(bad[lo:start])
        after = np.flatnonzero(bad[end:hi])
        if before.size:
            lo += int(before[-1]) + 1
        if after.size:
            hi = end + int(after[0])
    return slice(lo, hi)
