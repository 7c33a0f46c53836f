"""EN 14363 signal processing: filters, distance axis, sliding means, statistics.

Reference: EN 14363:2016 (railway applications, running characteristics), as far as
railval could establish it: the chains follow the practice described on the GENSYS
course page on UIC 518 acceptance tests ([gensys-uic518] in docs/sources.md) and every
number comes from the profile (:mod:`railval.profile`), most of them provisional.
Measured and simulated signals go through exactly the same functions; the chain of one
quantity is assembled in :mod:`railval.characteristic`.

Pure functions on numpy arrays; no I/O.

Filter interpretation (railval's, not the standard's text): a profile's filter
``order`` is the order of the overall magnitude response. A zero-phase filter runs a
Butterworth of half that order forward and backward, with its design frequencies moved
so that the overall gain is -3 dB exactly at the profile's cut-off(s); a causal filter
is a Butterworth of the full order, -3 dB at the cut-off(s).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import signal as sps

from railval.errors import InputError
from railval.profile import order_problem


@dataclass(frozen=True)
class Butterworth:
    """A designed filter: second-order sections and how to apply them."""

    sos: np.ndarray
    zero_phase: bool

    def apply(self, x: np.ndarray) -> np.ndarray:
        """Filter ``x`` (zero-phase: forward-backward, the ends padded by even reflection:
        a mirror of the signal continues its level, where scipy's default odd
        reflection about the end sample starts the filter with a step of twice that
        sample's deviation, an edge transient that one sample more or less changes)."""
        if self.zero_phase:
            return sps.sosfiltfilt(self.sos, x, padtype="even")
        return sps.sosfilt(self.sos, x)

    def gain(self, frequency_hz: np.ndarray, sample_rate: float) -> np.ndarray:
        """Overall complex gain at ``frequency_hz`` [Hz] (real for zero-phase)."""
        _, h = sps.sosfreqz(self.sos, worN=np.asarray(frequency_hz, float), fs=sample_rate)
        return np.abs(h) ** 2 if self.zero_phase else h


def _warp(f: float, fs: float) -> float:
    return math.tan(math.pi * f / fs)


def _unwarp(w: float, fs: float) -> float:
    return math.atan(w) * fs / math.pi


def butterworth(
    kind: str,
    cutoff_hz: list[float] | tuple[float, ...],
    order: int,
    sample_rate: float,
    zero_phase: bool,
) -> Butterworth:
    """Design the profile's Butterworth low-pass or band-pass.

    Parameters
    ----------
    kind
        ``"lowpass"`` or ``"bandpass"``.
    cutoff_hz
        Cut-off, or the two band edges, where the overall gain is -3 dB. [Hz]
    order
        Order of the overall magnitude response (even for zero-phase).
    sample_rate
        Sampling rate of the signal. [Hz]
    zero_phase
        Forward-backward application.

    Raises
    ------
    InputError
        A cut-off at or above the Nyquist frequency; an order that cannot be realised.
    """
    problem = order_problem(kind, order, zero_phase)
    if problem is not None:
        raise InputError(problem)
    fs = float(sample_rate)
    edges = [float(f) for f in cutoff_hz]
    if max(edges) >= fs / 2:
        raise InputError(
            f"a {kind} at {max(edges):g} Hz cannot be applied at {fs:g} Hz sampling "
            f"(Nyquist {fs / 2:g} Hz)"
        )
    n = order // 2 if zero_phase else order  # order of one pass
    # prototype low-pass order: scipy's band-pass of prototype order p has order 2p
    prototype = n if kind == "lowpass" else max(n // 2, 1)
    if zero_phase:
        # forward-backward squares the magnitude: design each pass so that
        # |H|^2 = 1/sqrt(2) at the cut-off, i.e. the prototype's 1/(1 + W^2p) = 2^(-1/2)
        omega_c = (math.sqrt(2.0) - 1.0) ** (1.0 / (2 * prototype))
        if kind == "lowpass":
            design = [_unwarp(_warp(edges[0], fs) / omega_c, fs)]
        else:
            w1, w2 = (_warp(f, fs) for f in edges)
            centre2 = w1 * w2  # the band-pass transform keeps the geometric centre
            bandwidth = (w2 - w1) / omega_c
            lo = (-bandwidth + math.sqrt(bandwidth**2 + 4 * centre2)) / 2
            design = [_unwarp(lo, fs), _unwarp(lo + bandwidth, fs)]
    else:
        design = edges
    if max(design) >= fs / 2:
        raise InputError(f"a {kind} at {max(edges):g} Hz is too close to Nyquist at {fs:g} Hz")
    # a copy of the kept design: scipy's filters need writable coefficients
    sos = _sos(prototype, tuple(design), kind, fs).copy()
    return Butterworth(sos=sos, zero_phase=zero_phase)


@functools.lru_cache(maxsize=256)
def _sos(prototype: int, design: tuple[float, ...], kind: str, fs: float) -> np.ndarray:
    """scipy's design, kept: a run designs the same few filters for every section and
    signal (the design took half the processing time); read-only, callers get copies."""
    sos = sps.butter(
        prototype, design[0] if kind == "lowpass" else list(design), btype=kind, fs=fs, output="sos"
    )
    sos.setflags(write=False)
    return sos


def to_distance(time_s: np.ndarray, speed_m_s: float, start_m: float = 0.0) -> np.ndarray:
    """Distance along the track of each time sample at constant speed.

    Parameters
    ----------
    time_s
        Sample times. [s]
    speed_m_s
        Constant running speed within the section. [m s⁻¹]
    start_m
        Distance at ``time_s[0]``. [m]

    Returns
    -------
    numpy.ndarray
        Distance of each sample. [m]
    """
    t = np.asarray(time_s, dtype=float)
    return start_m + speed_m_s * (t - t[0])


def sliding_mean(
    distance_m: np.ndarray, values: np.ndarray, window_m: float, step_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Mean over a sliding distance window, evaluated every ``step_m``.

    A window centred at ``c`` covers the samples with ``c - w/2 <= x <= c + w/2``.
    Centres run from ``x0 + w/2`` in steps of ``step_m`` while the window stays inside
    the signal, so no window is incomplete.

    Parameters
    ----------
    distance_m
        Increasing sample positions. [m]
    values
        Signal samples.
    window_m, step_m
        Window length and evaluation step. [m]

    Returns
    -------
    centres, means
        Window centres [m] and the mean of each window (unit of ``values``).
    """
    x = np.asarray(distance_m, dtype=float)
    y = np.asarray(values, dtype=float)
    half = window_m / 2
    span = x[-1] - x[0]
    if span < window_m:
        return np.empty(0), np.empty(0)
    count = math.floor((span - window_m) / step_m + 1e-9) + 1
    centres = x[0] + half + step_m * np.arange(count)
    tol = 1e-9 * max(1.0, abs(x[-1]))
    lo = np.searchsorted(x, centres - half - tol, side="left")
    hi = np.searchsorted(x, centres + half + tol, side="right")
    csum = np.concatenate(([0.0], np.cumsum(y)))
    return centres, (csum[hi] - csum[lo]) / (hi - lo)


def percentile(values: np.ndarray, q: float, method: str = "linear") -> float:
    """The ``q`` % percentile. [unit of ``values``]"""
    return float(np.percentile(np.asarray(values, dtype=float), q, method=method))  # type: ignore[call-overload]


def rms(values: np.ndarray) -> float:
    """Root mean square. [unit of ``values``]"""
    y = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(y * y)))


def signed_max(low: float, high: float, rule: str) -> float:
    """Reduce the low and high percentiles of a signed signal to one maximum.

    ``larger_magnitude`` keeps the sign of the percentile with the larger magnitude;
    ``larger_magnitude_abs`` returns that magnitude (so that a measured and a simulated
    maximum of opposite sign are not compared across zero).
    """
    value = high if abs(high) >= abs(low) else low
    return abs(value) if rule == "larger_magnitude_abs" else value
