"""What an FMU declares: railval's own typed view of ``modelDescription.xml``.

Everything outside :mod:`railval.fmu` sees these dataclasses, never FMPy's objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

Interface = Literal["ModelExchange", "CoSimulation"]
SUPPORTED_FMI_VERSIONS = ("2.0", "3.0")
INTERFACES: tuple[Interface, ...] = ("ModelExchange", "CoSimulation")


@dataclass(frozen=True)
class Variable:
    """One model variable.

    Attributes
    ----------
    name
        Variable name as in ``modelDescription.xml``.
    value_reference
        FMI value reference.
    type
        FMI type: ``Real``/``Float64``, ``Integer``, ``Boolean``, ``String``, ...
    causality, variability, initial
        FMI attributes (``initial`` may be ``None``).
    unit
        Unit name, or ``None`` when the FMU declares none.
    start
        Start value as declared, or ``None``.
    description
        Free text from the FMU.
    dimensions
        Sizes of an FMI 3 array variable (``()`` for a scalar; a size given by a
        structural parameter is read from that parameter's start value).
    """

    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    initial: str | None
    unit: str | None
    start: Any
    description: str
    dimensions: tuple[int, ...] = ()
    minimum: float | None = None  # declared min (own or of its declared type)
    maximum: float | None = None  # declared max

    @property
    def is_numeric(self) -> bool:
        """True for every type railval records as a number (all but String and Binary)."""
        return self.type not in ("String", "Binary", "Clock")

    @property
    def is_real(self) -> bool:
        """True for FMI 2 ``Real`` and FMI 3 ``Float64``/``Float32`` variables."""
        return self.type in ("Real", "Float64", "Float32")

    @property
    def settable_before_run(self) -> bool:
        """True when a start value may be given before initialisation."""
        if self.variability == "constant":
            return False
        return self.causality in ("parameter", "input") or self.initial == "exact"


@dataclass(frozen=True)
class FmuDescription:
    """The declarations of an FMU that railval uses.

    Attributes
    ----------
    fmi_version
        ``"2.0"`` or ``"3.0"``.
    model_name, guid, generation_tool, description
        As declared (``guid`` is the FMI 3 instantiation token for FMI 3).
    interfaces
        Interfaces offered, in railval's order of preference.
    model_identifiers
        Model identifier per interface.
    needs_execution_tool
        Interfaces whose ``needsExecutionTool`` is true.
    variables
        All variables in declaration order.
    default_experiment
        ``startTime``, ``stopTime``, ``tolerance`` and ``stepSize`` where declared. [s]
    has_sources
        The FMU carries C sources.
    unit_definitions
        Units the FMU defines: name -> (SI base unit exponents by name, factor).
    """

    fmi_version: str
    model_name: str
    guid: str
    generation_tool: str | None
    description: str | None
    interfaces: tuple[Interface, ...]
    model_identifiers: dict[str, str]
    needs_execution_tool: tuple[Interface, ...]
    variables: tuple[Variable, ...]
    default_experiment: dict[str, float]
    has_sources: bool
    unit_definitions: dict[str, tuple[dict[str, int], float]] = field(default_factory=dict)

    def variable_map(self) -> dict[str, Variable]:
        """Variables by name."""
        return {v.name: v for v in self.variables}

    def names(self, causality: str | None = None) -> list[str]:
        """Variable names, optionally only those of one causality."""
        return [v.name for v in self.variables if causality is None or v.causality == causality]


def _bound(variable: Any, which: str) -> float | None:
    """A variable's declared ``min`` or ``max`` (its own, else its declared type's)."""
    for source in (variable, getattr(variable, "declaredType", None)):
        raw = getattr(source, which, None) if source is not None else None
        if raw not in (None, ""):
            try:
                return float(raw)
            except (TypeError, ValueError):
                return None
    return None


def _dimensions(variable: Any, md: Any) -> tuple[int, ...]:
    sizes = []
    for dimension in getattr(variable, "dimensions", None) or ():
        if dimension.start is not None:
            sizes.append(int(dimension.start))
        else:  # the size is a structural parameter's value
            reference = next(
                (v for v in md.modelVariables if v.valueReference == dimension.valueReference),
                None,
            )
            sizes.append(int(reference.start) if reference is not None and reference.start else 0)
    return tuple(sizes)


def describe(model_description: Any, *, has_sources: bool) -> FmuDescription:
    """Convert FMPy's ``ModelDescription`` into an :class:`FmuDescription`."""
    md = model_description
    interfaces: list[Interface] = []
    identifiers: dict[str, str] = {}
    needs_tool: list[Interface] = []
    for name, part in (("ModelExchange", md.modelExchange), ("CoSimulation", md.coSimulation)):
        if part is None:
            continue
        interfaces.append(name)  # type: ignore[arg-type]
        identifiers[name] = part.modelIdentifier
        if getattr(part, "needsExecutionTool", False):
            needs_tool.append(name)  # type: ignore[arg-type]
    variables = tuple(
        Variable(
            name=v.name,
            value_reference=int(v.valueReference),
            type=v.type,
            causality=v.causality or "local",
            variability=v.variability or "continuous",
            initial=v.initial,
            unit=v.unit if v.unit else (v.declaredType.unit if v.declaredType else None),
            start=v.start,
            description=v.description or "",
            dimensions=_dimensions(v, md),
            minimum=_bound(v, "min"),
            maximum=_bound(v, "max"),
        )
        for v in md.modelVariables
    )
    experiment: dict[str, float] = {}
    if md.defaultExperiment is not None:
        for key in ("startTime", "stopTime", "tolerance", "stepSize"):
            value = getattr(md.defaultExperiment, key, None)
            if value is not None:
                experiment[key] = float(value)
    units: dict[str, tuple[dict[str, int], float]] = {}
    for unit in getattr(md, "unitDefinitions", None) or ():
        base = unit.baseUnit
        if unit.name and base is not None:
            names = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
            units[unit.name] = ({n: int(getattr(base, n, 0)) for n in names}, float(base.factor))
    return FmuDescription(
        fmi_version=md.fmiVersion,
        model_name=md.modelName,
        guid=md.guid,
        generation_tool=md.generationTool,
        description=md.description,
        interfaces=tuple(interfaces),
        model_identifiers=identifiers,
        needs_execution_tool=tuple(needs_tool),
        variables=variables,
        default_experiment=experiment,
        has_sources=has_sources,
        unit_definitions=units,
    )
