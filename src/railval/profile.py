"""Validation profiles: the normative numbers of EN 14363:2016 Method 2, as data.

A profile lists the validation quantities (processing chain, zones, validation limits),
the test zones and the design rules of Method 2. Every number carries a ``status``
(``seed``, ``provisional`` or ``user``) and a ``source``; railval reports every
provisional value in use. The default profile ``en14363-2016-method2`` ships in
``railval/profiles/``; a user profile file overrides any part of it.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from railval.errors import InputError, unknown_name_message

DEFAULT_PROFILE = "en14363-2016-method2"
STATUSES = ("seed", "provisional", "user")
FILTER_TYPES = ("lowpass", "bandpass")
STATISTIC_KINDS = ("max", "percentile", "rms")
MAX_RULES = ("larger_magnitude_abs", "larger_magnitude")
# numpy.percentile's methods (numpy >= 1.22)
PERCENTILE_METHODS = (
    "inverted_cdf",
    "averaged_inverted_cdf",
    "closest_observation",
    "interpolated_inverted_cdf",
    "hazen",
    "weibull",
    "linear",
    "median_unbiased",
    "normal_unbiased",
    "lower",
    "higher",
    "midpoint",
    "nearest",
)

Status = Literal["seed", "provisional", "user"]


@dataclass(frozen=True)
class Sourced:
    """A value with its status and source."""

    value: Any
    status: Status
    source: str

    @property
    def provisional(self) -> bool:
        """True when the value was not verified against the standard."""
        return self.status == "provisional"


@dataclass(frozen=True)
class FilterSpec:
    """Butterworth filter of a quantity's chain.

    Attributes
    ----------
    type
        ``lowpass`` or ``bandpass``.
    cutoff_hz
        Cut-off frequency, or the two band edges. [Hz]
    order
        Order of the overall magnitude response (see :mod:`railval.signals`).
    zero_phase
        Forward-backward (zero-phase) application instead of causal.
    """

    type: Sourced
    cutoff_hz: Sourced
    order: Sourced
    zero_phase: Sourced


@dataclass(frozen=True)
class SlidingMeanSpec:
    """Sliding mean over distance. ``window_m`` and ``step_m`` in [m]."""

    window_m: Sourced
    step_m: Sourced


@dataclass(frozen=True)
class StatisticSpec:
    """Reduction of a processed signal to one characteristic value per section.

    ``kind`` is ``max`` (the two percentiles, reduced by ``signed_max_rule``),
    ``percentile`` (one percentile) or ``rms``. Percentiles in [%].
    """

    kind: Sourced
    percentiles: Sourced | None
    signed_max_rule: Sourced | None


@dataclass(frozen=True)
class Quantity:
    """One validation quantity of Method 2."""

    id: str
    symbol: str
    unit: str
    signal_unit: str
    signal: str
    zones: Sourced
    filter: FilterSpec
    sliding_mean: SlidingMeanSpec | None
    statistic: StatisticSpec
    limit_mean: Sourced
    limit_std: Sourced
    plausible: Sourced | None = None
    signal_plausible: Sourced | None = None

    def plausible_range(self) -> tuple[float, float]:
        """``[low, high]`` of a plausible characteristic value, in ``unit``
        (unbounded when the profile gives none)."""
        if self.plausible is None:
            return (-math.inf, math.inf)
        low, high = self.plausible.value
        return (float(low), float(high))

    def signal_plausible_range(self) -> tuple[float, float]:
        """``[low, high]`` of a plausible raw signal sample, in ``signal_unit``."""
        if self.signal_plausible is None:
            return (-math.inf, math.inf)
        low, high = self.signal_plausible.value
        return (float(low), float(high))

    def sourced_values(self) -> dict[str, Sourced]:
        """Every sourced value of the quantity by dotted name."""
        out = {
            "zones": self.zones,
            "filter.type": self.filter.type,
            "filter.cutoff_hz": self.filter.cutoff_hz,
            "filter.order": self.filter.order,
            "filter.zero_phase": self.filter.zero_phase,
            "statistic.kind": self.statistic.kind,
            "limits.mean": self.limit_mean,
            "limits.std": self.limit_std,
        }
        if self.statistic.percentiles is not None:
            out["statistic.percentiles"] = self.statistic.percentiles
        if self.statistic.signed_max_rule is not None:
            out["statistic.signed_max_rule"] = self.statistic.signed_max_rule
        if self.plausible is not None:
            out["plausible.characteristic"] = self.plausible
        if self.signal_plausible is not None:
            out["plausible.signal"] = self.signal_plausible
        if self.sliding_mean is not None:
            out["sliding_mean.window_m"] = self.sliding_mean.window_m
            out["sliding_mean.step_m"] = self.sliding_mean.step_m
        return out


@dataclass(frozen=True)
class Zone:
    """A test zone: curve radius range ``min_radius_m <= R < max_radius_m`` [m]."""

    number: int
    name: str
    min_radius_m: Sourced
    max_radius_m: Sourced
    min_section_length_m: Sourced

    def contains(self, radius_m: float) -> bool:
        """True when a curve of radius ``radius_m`` [m] (``inf`` = straight) is in the zone."""
        r = abs(radius_m)
        return self.min_radius_m.value <= r < self.max_radius_m.value or (
            math.isinf(r) and math.isinf(self.max_radius_m.value)
        )


@dataclass(frozen=True)
class Design:
    """Design rules of the comparison."""

    number_of_quantities: Sourced
    number_of_zones: Sourced
    min_sections_per_zone: Sourced
    min_signals_per_quantity: Sourced
    std_ddof: Sourced
    percentile_method: Sourced
    min_values_per_quantity: Sourced
    equal_sections_per_zone: Sourced
    filter_margin_s: Sourced


RULE_IDS = ("sampling_rate", "section_length", "cant_deficiency")
SEVERITIES = ("error", "warning")


@dataclass(frozen=True)
class Rule:
    """A rule on the inputs, checked by ``railval case check`` and again where the data
    are processed (the one definition both use: :mod:`railval.compliance`).

    Attributes
    ----------
    id
        ``sampling_rate``: signals sampled at >= ``value`` x the highest filter cut-off;
        ``section_length``: sections >= ``value`` x their zone's minimum length;
        ``cant_deficiency``: a cant deficiency stated in sections.csv within ``value``
        mm of 11.8 V²/R - D.
    value
        The rule's number, with status and source.
    severity
        ``error``: the case is refused (exit 2); ``warning``: a
        :class:`~railval.errors.StandardComplianceWarning` kept in the run's evidence.
    """

    id: str
    value: Sourced
    severity: str


@dataclass(frozen=True)
class Profile:
    """A complete validation profile."""

    id: str
    title: str
    origin: tuple[str, ...]
    design: Design
    zones: Mapping[int, Zone]
    quantities: Mapping[str, Quantity]
    rules: Mapping[str, Rule]
    tree: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)
    relaxed: tuple[str, ...] = ()  # design rules below the seeds' minima, as "key = value"

    def relaxed_text(self) -> str:
        """``seed design rules relaxed: min_sections_per_zone = 2``; ``""`` when none is."""
        return f"seed design rules relaxed: {', '.join(self.relaxed)}" if self.relaxed else ""

    def to_toml(self) -> str:
        """The effective profile (shipped values merged with the user's) as one TOML file
        that loads to the same values, statuses and sources."""
        import tomli_w

        return tomli_w.dumps(dict(self.tree))

    def all_values(self) -> dict[str, Sourced]:
        """Every sourced value by dotted name (``quantities.q_max.limits.mean``, ...)."""
        out: dict[str, Sourced] = {f"design.{k}": v for k, v in vars(self.design).items()}
        for number, zone in self.zones.items():
            for key in ("min_radius_m", "max_radius_m", "min_section_length_m"):
                out[f"zones.{number}.{key}"] = getattr(zone, key)
        for qid, q in self.quantities.items():
            for key, value in q.sourced_values().items():
                out[f"quantities.{qid}.{key}"] = value
        for rid, rule in self.rules.items():
            out[f"rules.{rid}"] = rule.value
        return out

    def provisional_values(self) -> list[str]:
        """Dotted names of every provisional value."""
        return [k for k, v in self.all_values().items() if v.provisional]

    def provisional_limits(self) -> list[str]:
        """Quantity ids whose mean or std limit is provisional."""
        return [
            qid
            for qid, q in self.quantities.items()
            if q.limit_mean.provisional or q.limit_std.provisional
        ]


# -- loading -------------------------------------------------------------------------


def _merge(base: dict[str, Any], override: Mapping[str, Any], origin: str) -> None:
    """Deep-merge ``override`` into ``base``; sourced leaves without status become 'user'."""
    for key, value in override.items():
        if isinstance(value, Mapping) and "value" in value:
            leaf = dict(value)
            leaf.setdefault("status", "user")
            leaf.setdefault("source", origin)
            base[key] = leaf
        elif isinstance(value, Mapping) and isinstance(base.get(key), dict):
            _merge(base[key], value, origin)
        elif isinstance(value, Mapping):
            base[key] = copy.deepcopy(dict(value))
            _mark_user(base[key], origin)
        else:
            base[key] = value


def _mark_user(tree: dict[str, Any], origin: str) -> None:
    for value in tree.values():
        if isinstance(value, dict) and "value" in value:
            value.setdefault("status", "user")
            value.setdefault("source", origin)
        elif isinstance(value, dict):
            _mark_user(value, origin)


class _Reader:
    """Builds typed objects from the merged tree, collecting every problem."""

    def __init__(self, tree: Mapping[str, Any]) -> None:
        self.tree = tree
        self.problems: list[str] = []

    def sourced(
        self,
        node: Mapping[str, Any] | None,
        key: str,
        where: str,
        kind: type | tuple[type, ...] = (int, float),
        optional: bool = False,
    ) -> Sourced | None:
        name = f"{where}.{key}"
        if node is None or key not in node:
            if not optional:
                self.problems.append(f"{name}: missing")
            return None
        raw = node[key]
        if not isinstance(raw, Mapping) or "value" not in raw:
            self.problems.append(f"{name}: expected {{ value = ..., status = ..., source = ... }}")
            return None
        value, status, source = raw["value"], raw.get("status"), raw.get("source")
        if status not in STATUSES:
            self.problems.append(f"{name}: status '{status}' is not one of {', '.join(STATUSES)}")
        if not isinstance(source, str) or not source.strip():
            self.problems.append(f"{name}: a source is required")
        if isinstance(value, bool) and kind is not bool:
            self.problems.append(f"{name}: expected a number, got {value!r}")
        elif not isinstance(value, kind):
            self.problems.append(f"{name}: unexpected value {value!r}")
        return Sourced(value, status, str(source))  # type: ignore[arg-type]

    def text(self, node: Mapping[str, Any], key: str, where: str) -> str:
        value = node.get(key)
        if not isinstance(value, str):
            self.problems.append(f"{where}.{key}: missing text")
            return ""
        return value


def _req(value: Sourced | None) -> Sourced:
    # only reached when the reader reported no problem, so the value exists
    assert value is not None
    return value


_SOURCED = {"value", "status", "source"}
_QUANTITY = {
    "symbol": None,
    "unit": None,
    "signal_unit": None,
    "signal": None,
    "zones": _SOURCED,
    "filter": {k: _SOURCED for k in ("type", "cutoff_hz", "order", "zero_phase")},
    "sliding_mean": {k: _SOURCED for k in ("window_m", "step_m")},
    "statistic": {k: _SOURCED for k in ("kind", "percentiles", "signed_max_rule")},
    "limits": {k: _SOURCED for k in ("mean", "std")},
    "plausible": {k: _SOURCED for k in ("characteristic", "signal")},
}
_LAYOUT: dict[str, Any] = {
    "profile": {"id": None, "title": None, "version": None, "description": None},
    "design": {k: _SOURCED for k in Design.__dataclass_fields__}
    | {"relax_seed_design_rules": None},
    "zones": {
        "*": {
            "name": None,
            "min_radius_m": _SOURCED,
            "max_radius_m": _SOURCED,
            "min_section_length_m": _SOURCED,
        }
    },
    "quantities": {"*": _QUANTITY},
    "rules": {k: _SOURCED | {"severity"} for k in RULE_IDS},
}


def _unknown_keys(tree: Any, layout: Any, where: str, problems: list[str]) -> None:
    """Every key of ``tree`` that ``layout`` does not know, with close matches (so that a
    misspelt key never silently leaves the default in place)."""
    from railval.schema import unknown_key

    if not isinstance(tree, Mapping) or layout is None:
        return
    known = list(layout)
    for key, value in tree.items():
        if "*" in known:
            _unknown_keys(value, layout["*"], f"{where}{key}.", problems)
        elif key not in known:
            problems.append(unknown_key(str(key), where, known))
        elif isinstance(layout, dict):
            _unknown_keys(value, layout[key], f"{where}{key}.", problems)


def _build(tree: Mapping[str, Any], origin: tuple[str, ...]) -> Profile:
    r = _Reader(tree)
    _unknown_keys(tree, _LAYOUT, "", r.problems)
    head = tree.get("profile", {})
    design_node = tree.get("design", {})
    design_values = _design_values(r, design_node)
    relaxed = _seed_floor(design_values, design_node, r.problems)
    zones = _zones(r, tree.get("zones", {}))
    quantities: dict[str, Quantity] = {}
    for qid, node in tree.get("quantities", {}).items():
        quantity = _quantity(r, qid, node, zones)
        if quantity is not None:
            quantities[qid] = quantity
    rules = _rules(r, tree.get("rules", {}))
    if not quantities and not r.problems:
        r.problems.append("quantities: none defined")
    if r.problems:
        raise InputError(
            "invalid profile", path=origin[-1] if origin else None, problems=r.problems
        )
    return Profile(
        id=str(head.get("id", "unnamed")),
        title=str(head.get("title", "")),
        origin=origin,
        design=Design(**{k: _req(v) for k, v in design_values.items()}),
        zones=dict(sorted(zones.items())),
        quantities=quantities,
        rules=rules,
        tree=copy.deepcopy(dict(tree)),
        relaxed=relaxed,
    )


def _design_values(r: _Reader, design_node: Any) -> dict[str, Any]:
    """``[design]``'s values with their status and source, each checked."""
    design_values = {
        key: r.sourced(design_node, key, "design", kind)
        for key, kind in (
            ("number_of_quantities", int),
            ("number_of_zones", int),
            ("min_sections_per_zone", int),
            ("min_signals_per_quantity", int),
            ("std_ddof", int),
            ("percentile_method", str),
            ("filter_margin_s", (int, float)),
            ("min_values_per_quantity", int),
            ("equal_sections_per_zone", str),
        )
    }
    for key in (
        "number_of_quantities",
        "number_of_zones",
        "min_sections_per_zone",
        "min_signals_per_quantity",
        "min_values_per_quantity",
    ):
        count = design_values.get(key)
        if count is not None and isinstance(count.value, int) and count.value < 1:
            r.problems.append(f"design.{key}: must be a count of at least 1, got {count.value}")
    ddof = design_values.get("std_ddof")
    if ddof is not None and isinstance(ddof.value, int) and ddof.value not in (0, 1):
        r.problems.append(
            f"design.std_ddof: must be 0 (population) or 1 (sample standard deviation), "
            f"got {ddof.value}"
        )
    method = design_values.get("percentile_method")
    if method is not None and isinstance(method.value, str):
        if method.value not in PERCENTILE_METHODS:
            r.problems.append(
                "design.percentile_method: "
                + unknown_name_message("percentile method", method.value, PERCENTILE_METHODS)
                + f" (numpy's methods: {', '.join(PERCENTILE_METHODS)})"
            )
    margin = design_values.get("filter_margin_s")
    if margin is not None and isinstance(margin.value, int | float):
        if not 0 <= margin.value < math.inf:
            r.problems.append(
                f"design.filter_margin_s: must be a finite number >= 0, got {margin.value}"
            )
    rule = design_values.get("equal_sections_per_zone")
    if rule is not None and rule.value not in ("error", "warning"):
        r.problems.append(
            f"design.equal_sections_per_zone: '{rule.value}' is neither 'error' nor 'warning'"
        )
    return design_values


def _zones(r: _Reader, nodes: Mapping[str, Any]) -> dict[int, Zone]:
    """``[zones.N]``, by number."""
    zones: dict[int, Zone] = {}
    for key, node in nodes.items():
        where = f"zones.{key}"
        try:
            number = int(key)
        except ValueError:
            r.problems.append(f"{where}: zone keys must be numbers")
            continue
        values = {
            k: r.sourced(node, k, where)
            for k in ("min_radius_m", "max_radius_m", "min_section_length_m")
        }
        if not r.problems:
            zones[number] = Zone(
                number, r.text(node, "name", where), **{k: _req(v) for k, v in values.items()}
            )
    return zones


def _quantity(r: _Reader, qid: str, node: Any, zones: dict[int, Zone]) -> Quantity | None:
    """``[quantities.ID]``, or ``None`` when a problem was found (so far)."""
    where = f"quantities.{qid}"
    filt = node.get("filter")
    stat = node.get("statistic")
    lim = node.get("limits")
    sm = node.get("sliding_mean")
    plaus = node.get("plausible")
    parts = {
        "zones": r.sourced(node, "zones", where, list),
        "ftype": r.sourced(filt, "type", f"{where}.filter", str),
        "cutoff": r.sourced(filt, "cutoff_hz", f"{where}.filter", list),
        "order": r.sourced(filt, "order", f"{where}.filter", int),
        "zero_phase": r.sourced(filt, "zero_phase", f"{where}.filter", bool),
        "kind": r.sourced(stat, "kind", f"{where}.statistic", str),
        "percentiles": r.sourced(stat, "percentiles", f"{where}.statistic", list, True),
        "rule": r.sourced(stat, "signed_max_rule", f"{where}.statistic", str, True),
        "mean": r.sourced(lim, "mean", f"{where}.limits"),
        "std": r.sourced(lim, "std", f"{where}.limits"),
        "plausible": r.sourced(plaus, "characteristic", f"{where}.plausible", list, True),
        "signal_plausible": r.sourced(plaus, "signal", f"{where}.plausible", list, True),
    }
    window = r.sourced(sm, "window_m", f"{where}.sliding_mean") if sm is not None else None
    step = r.sourced(sm, "step_m", f"{where}.sliding_mean") if sm is not None else None
    texts = {k: r.text(node, k, where) for k in ("symbol", "unit", "signal_unit", "signal")}
    _check_quantity(r, where, parts, zones)
    if r.problems:
        return None
    kind = _req(parts["kind"]).value
    return Quantity(
        id=qid,
        **texts,
        zones=_req(parts["zones"]),
        filter=FilterSpec(
            _req(parts["ftype"]),
            _req(parts["cutoff"]),
            _req(parts["order"]),
            _req(parts["zero_phase"]),
        ),
        sliding_mean=SlidingMeanSpec(_req(window), _req(step)) if sm is not None else None,
        statistic=StatisticSpec(
            _req(parts["kind"]), parts["percentiles"], parts["rule"] if kind == "max" else None
        ),
        limit_mean=_req(parts["mean"]),
        limit_std=_req(parts["std"]),
        plausible=parts["plausible"],
        signal_plausible=parts["signal_plausible"],
    )


def _rules(r: _Reader, rule_nodes: Any) -> dict[str, Rule]:
    """``[rules.ID]``: the Method 2 design rules' values and severities."""
    rules: dict[str, Rule] = {}
    for rid in RULE_IDS:
        value = r.sourced(rule_nodes, rid, "rules")
        node = rule_nodes.get(rid, {}) if isinstance(rule_nodes, Mapping) else {}
        severity = node.get("severity") if isinstance(node, Mapping) else None
        if severity not in SEVERITIES:
            r.problems.append(
                f"rules.{rid}.severity: must be one of {SEVERITIES}, got {severity!r}"
            )
        if value is not None and isinstance(value.value, int | float) and not value.value >= 0:
            r.problems.append(f"rules.{rid}: must not be negative, got {value.value}")
        if value is not None and severity in SEVERITIES:
            rules[rid] = Rule(rid, value, str(severity))
    return rules


# the seeds' minima of the Method 2 design ([seed-slides] in docs/sources.md): a profile
# goes below them only with design.relax_seed_design_rules = true, and every verdict says so
SEED_MINIMA: dict[str, int | str] = {
    "min_sections_per_zone": 3,
    "min_signals_per_quantity": 2,
    "min_values_per_quantity": 24,
    "equal_sections_per_zone": "error",
}


def _seed_floor(
    values: Mapping[str, Sourced | None], node: Mapping[str, Any], problems: list[str]
) -> tuple[str, ...]:
    """The design rules below the seeds' minima (:data:`SEED_MINIMA`), as ``key = value``;
    a problem for each unless ``design.relax_seed_design_rules = true``."""
    flag = node.get("relax_seed_design_rules", False) if isinstance(node, Mapping) else False
    if not isinstance(flag, bool):
        problems.append(f"design.relax_seed_design_rules: expected true or false, got {flag!r}")
        flag = False
    relaxed = []
    for key, floor in SEED_MINIMA.items():
        v = values.get(key)
        if v is None:
            continue
        below = (
            v.value != floor
            if isinstance(floor, str)
            else (isinstance(v.value, int) and v.value < floor)
        )
        if below:
            shown = f"'{v.value}'" if isinstance(v.value, str) else str(v.value)
            relaxed.append(f"{key} = {shown}")
            if not flag:
                problems.append(
                    f"design.{key} = {shown} is below the seeds' Method 2 design "
                    f"({key} = {floor!r}): set design.relax_seed_design_rules = true to "
                    "accept it (every verdict then says the rules were relaxed)"
                )
    return tuple(relaxed) if flag else ()


def order_problem(kind: str, order: int, zero_phase: bool) -> str | None:
    """Why a Butterworth ``kind`` of overall ``order`` cannot be realised exactly, or
    ``None``: a band-pass has an even order (twice its low-pass prototype's), and a
    zero-phase filter runs half the order each way."""
    step = (2 if kind == "bandpass" else 1) * (2 if zero_phase else 1)
    if order >= step and order % step == 0:
        return None
    return (
        f"order {order} cannot be realised for a {'zero-phase ' if zero_phase else ''}"
        f"{kind}: it must be a positive multiple of {step} (band-pass orders are even; "
        "zero-phase halves the order each way)"
    )


def _check_quantity(
    r: _Reader, where: str, parts: Mapping[str, Sourced | None], zones: Mapping[int, Zone]
) -> None:
    """Problems of one quantity's values in a profile (filter, statistic, limits,
    plausible ranges, zones).

    Long by reason: each key is checked in turn and every problem collected."""
    ftype, cutoff, kind = parts["ftype"], parts["cutoff"], parts["kind"]
    if ftype is not None and ftype.value not in FILTER_TYPES:
        r.problems.append(f"{where}.filter.type: '{ftype.value}' is not one of {FILTER_TYPES}")
    if ftype is not None and cutoff is not None and isinstance(cutoff.value, list):
        expected = 1 if ftype.value == "lowpass" else 2
        values = cutoff.value
        if (
            len(values) != expected
            or not all(isinstance(f, int | float) and f > 0 for f in values)
            or values != sorted(values)
        ):
            r.problems.append(
                f"{where}.filter.cutoff_hz: a {ftype.value} needs {expected} increasing "
                f"positive frequencies, got {values}"
            )
    order = parts["order"]
    if order is not None and isinstance(order.value, int) and ftype is not None:
        zero_phase = parts["zero_phase"] is not None and parts["zero_phase"].value is True
        problem = order_problem(str(ftype.value), order.value, zero_phase)
        if problem is not None:
            r.problems.append(f"{where}.filter.order: {problem}")
    if kind is not None:
        if kind.value not in STATISTIC_KINDS:
            r.problems.append(
                f"{where}.statistic.kind: '{kind.value}' is not one of {STATISTIC_KINDS}"
            )
        need = {"max": 2, "percentile": 1}.get(kind.value)
        pct = parts["percentiles"]
        if need is not None and (
            pct is None
            or len(pct.value) != need
            or not all(isinstance(p, int | float) and 0 <= p <= 100 for p in pct.value)
        ):
            r.problems.append(
                f"{where}.statistic.percentiles: '{kind.value}' needs {need} "
                "percentile(s) in [0, 100]"
            )
        rule = parts["rule"]
        if kind.value == "max" and (rule is None or rule.value not in MAX_RULES):
            r.problems.append(f"{where}.statistic.signed_max_rule: one of {MAX_RULES} required")
    for key in ("mean", "std"):
        limit = parts[key]
        if (
            limit is not None
            and isinstance(limit.value, int | float)
            and not 0 < limit.value < math.inf
        ):
            r.problems.append(
                f"{where}.limits.{key}: must be a positive finite number, got {limit.value}"
            )
    for key, name in (("plausible", "characteristic"), ("signal_plausible", "signal")):
        bounds = parts[key]
        if bounds is None:
            continue
        values = bounds.value
        if not (
            len(values) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
            and values[0] < values[1]
            and not any(math.isnan(v) for v in values)
        ):
            r.problems.append(
                f"{where}.plausible.{name}: expected [low, high] with low < high, got {values}"
            )
    zs = parts["zones"]
    if zs is not None and isinstance(zs.value, list) and zones:
        unknown = [z for z in zs.value if z not in zones]
        if unknown:
            r.problems.append(f"{where}.zones: unknown zone(s) {unknown}")


def _read_toml(path: Path) -> dict[str, Any]:
    from railval.io import read_toml

    return read_toml(path, "profile")


def shipped_profiles() -> list[str]:
    """Names of the profiles shipped with railval."""
    folder = resources.files("railval.profiles")
    return sorted(
        p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml")
    )


def default_profile_tree(name: str = DEFAULT_PROFILE) -> dict[str, Any]:
    """The raw tree of a profile shipped with railval."""
    resource = resources.files("railval.profiles").joinpath(f"{name}.toml")
    if not resource.is_file():
        from railval.errors import unknown_name_message

        raise InputError(unknown_name_message("shipped profile", name, shipped_profiles()))
    return tomllib.loads(resource.read_text(encoding="utf-8"))


def load_profile(path: str | Path | None = None, *, base: str = DEFAULT_PROFILE) -> Profile:
    """Load the shipped profile ``base``, overridden by the user file ``path`` if given.

    In the user file, any value given as ``{ value = ... }`` without a status gets
    status ``user`` and the file as its source.

    Raises
    ------
    InputError
        The file is missing, is not TOML, or the merged profile is invalid (all
        problems listed, each with its dotted key).
    """
    tree = default_profile_tree(base)
    origin: tuple[str, ...] = (f"railval:{base}",)
    if path is not None:
        path = Path(path)
        override = _read_toml(path)
        _merge(tree, override, str(path))
        origin = (*origin, str(path))
    return _build(tree, origin)
