"""railval's FMU layer: the only part of railval that imports FMPy or speaks FMI.

* :class:`Fmu` opens an FMU once and runs it section after section;
* :func:`build_fmu` compiles an unpacked source-code FMU with the system C compiler;
* :func:`check_fmu` collects every problem of an FMU;
* :func:`precompile` compiles an engine's code before workers are forked.
"""

from railval.fmu.build import BuildResult, build_fmu
from railval.fmu.check import CheckReport, check_fmu
from railval.fmu.description import INTERFACES, FmuDescription, Interface, Variable
from railval.fmu.engine import Engine, RunSpec, engine_names
from railval.fmu.package import FmuPackage
from railval.fmu.runner import Fmu, SimulationResult, precompile

__all__ = [
    "INTERFACES",
    "BuildResult",
    "CheckReport",
    "Engine",
    "Fmu",
    "FmuDescription",
    "FmuPackage",
    "Interface",
    "RunSpec",
    "SimulationResult",
    "Variable",
    "build_fmu",
    "check_fmu",
    "engine_names",
    "precompile",
]
