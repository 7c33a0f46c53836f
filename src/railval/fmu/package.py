"""Opening an FMU once: extraction, model description, platform binary.

An :class:`FmuPackage` extracts a ``.fmu`` archive once into a temporary folder (or uses
an unpacked FMU folder as it is), parses ``modelDescription.xml`` once, and removes the
temporary folder on :meth:`close`.
"""

from __future__ import annotations

import contextlib
import io
import logging
import re
import shutil
import sys
import tempfile
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import fmpy
from fmpy.model_description import read_model_description

from railval.errors import FmuError, InputError
from railval.fmu.description import INTERFACES, FmuDescription, Interface, describe

if TYPE_CHECKING:
    from railval.fmu.wine import Bridge

log = logging.getLogger(__name__)

SHARED_LIBRARY_SUFFIX = {"linux": ".so", "darwin": ".dylib", "win32": ".dll"}.get(
    sys.platform, ".so"
)


def platform_folder(fmi_version: str) -> str:
    """Name of the ``binaries/`` sub-folder for this platform (FMI 2 and FMI 3 differ)."""
    return fmpy.platform_tuple if fmi_version.startswith("3") else fmpy.platform


def binary_platforms(root: Path) -> list[str]:
    """The ``binaries/`` sub-folders of an unpacked FMU that hold a file (win64,
    darwin64, x86_64-windows, ...)."""
    folder = root / "binaries"
    if not folder.is_dir():
        return []
    return sorted(p.name for p in folder.iterdir() if p.is_dir() and any(p.rglob("*.*")))


def binary_path(root: Path, fmi_version: str, model_identifier: str) -> Path:
    """Where the shared library for this platform lives inside an unpacked FMU."""
    return (
        root
        / "binaries"
        / platform_folder(fmi_version)
        / (model_identifier + SHARED_LIBRARY_SUFFIX)
    )


def windows_binary_path(root: Path, fmi_version: str, model_identifier: str) -> Path:
    """Where the 64-bit Windows DLL lives inside an unpacked FMU (``binaries/win64`` for
    FMI 2, ``binaries/x86_64-windows`` for FMI 3)."""
    folder = "x86_64-windows" if fmi_version.startswith("3") else "win64"
    return root / "binaries" / folder / f"{model_identifier}.dll"


def declared_sources(folder: Path, md: object, identifier: str) -> tuple[list[Path], list[str]]:
    """C files and compiler flags (definitions, include folders) declared for ``identifier``."""
    files: list[Path] = []
    defines: list[str] = []
    for config in getattr(md, "buildConfigurations", []):
        if config.modelIdentifier != identifier:
            continue
        for file_set in config.sourceFileSets:
            files.extend(folder / "sources" / name for name in file_set.sourceFiles)
            for definition in file_set.preprocessorDefinitions:
                value = f"={definition.value}" if definition.value is not None else ""
                defines.append(f"-D{definition.name}{value}")
            defines.extend(f"-I{folder / 'sources' / inc}" for inc in file_set.includeDirectories)
    if not files:  # nothing declared: every C file in sources/
        files = sorted((folder / "sources").glob("*.c"))
    return files, defines


def read_description(source: Path, *, origin: Path | None = None, validate: bool = True) -> Any:
    """Parse ``modelDescription.xml`` of an FMU archive or folder, as FMPy's object.

    Raises
    ------
    FmuError
        When the XML is missing, malformed, of an unknown FMI version, or (with
        ``validate``) invalid against the FMI schema.
    """
    origin = origin or source
    version = _declared_version(source)
    if version is not None and not version.startswith(("1.", "2.", "3.")):
        raise FmuError(
            f"FMI {version} is not supported: railval runs FMI 1.0 (through FMPy), 2.0 and 3.0",
            path=origin,
        )
    try:
        return read_model_description(str(source), validate=validate)
    except FileNotFoundError as exc:
        raise FmuError("not a valid FMU: modelDescription.xml is missing", path=origin) from exc
    except KeyError as exc:  # zip without modelDescription.xml
        raise FmuError("not a valid FMU: modelDescription.xml is missing", path=origin) from exc
    except Exception as exc:  # lxml and FMPy raise many types; all mean "invalid XML"
        problems = [str(p) for p in getattr(exc, "problems", [])] or [str(exc)]
        raise FmuError(
            "not a valid FMU: modelDescription.xml is invalid", path=origin, problems=problems
        ) from exc


def _declared_version(source: Path) -> str | None:
    """``fmiVersion`` of the root element, read without parsing the whole description."""
    try:
        if source.is_dir():
            head = (source / "modelDescription.xml").read_bytes()[:4096]
        else:
            with zipfile.ZipFile(source) as archive:
                with archive.open("modelDescription.xml") as f:
                    head = f.read(4096)
    except (OSError, KeyError, zipfile.BadZipFile):
        return None
    match = re.search(rb'fmiVersion\s*=\s*["\']([^"\']*)["\']', head)
    return match.group(1).decode(errors="replace") if match else None


def schema_problems(source: Path) -> list[str]:
    """FMI schema problems of ``modelDescription.xml`` (empty when it validates)."""
    try:
        read_model_description(str(source), validate=True)
    except Exception as exc:  # as in read_description
        return [str(p) for p in getattr(exc, "problems", [])] or [str(exc)]
    return []


class FmuPackage:
    """An FMU opened for use: extracted once, described once.

    Parameters
    ----------
    path
        A ``.fmu`` file or an unpacked FMU folder.
    validate
        Refuse a ``modelDescription.xml`` that fails FMI schema validation; with
        ``False`` the problems are kept in :attr:`warnings` and FMPy's parser decides.
    """

    def __init__(self, path: str | Path, *, validate: bool = True) -> None:
        self.path = Path(path)
        self._tempdir: Path | None = None
        self._bridges: dict[str, Bridge] = {}
        self.warnings: list[str] = []
        try:
            self.root = self._unpack()
            self.model_description = read_description(
                self.root, origin=self.path, validate=validate
            )
            if not validate:
                self.warnings += [
                    f"modelDescription.xml (not validated, as asked): {p}"
                    for p in schema_problems(self.root)
                ]
            self.description: FmuDescription = describe(
                self.model_description, has_sources=(self.root / "sources").is_dir()
            )
        except BaseException:
            self.close()
            raise

    def _unpack(self) -> Path:
        if self.path.is_dir():
            if not (self.path / "modelDescription.xml").is_file():
                raise FmuError("not a valid FMU: modelDescription.xml is missing", path=self.path)
            return self.path
        if not self.path.exists():
            raise FmuError("no such file or folder", path=self.path)
        if not zipfile.is_zipfile(self.path):
            raise FmuError("not a valid FMU: the file is not a zip archive", path=self.path)
        try:
            with zipfile.ZipFile(self.path) as archive:
                names = archive.namelist()
                if "modelDescription.xml" not in names:
                    raise FmuError(
                        "not a valid FMU: modelDescription.xml is missing", path=self.path
                    )
                _check_limits(archive, self.path)
                bad = archive.testzip()
                if bad is not None:
                    raise FmuError(f"corrupt archive: member '{bad}' fails its CRC", path=self.path)
                self._tempdir = Path(tempfile.mkdtemp(prefix="railval-fmu-"))
                archive.extractall(self._tempdir)
        except (zipfile.BadZipFile, OSError, EOFError) as exc:
            raise FmuError(f"corrupt archive: {exc}", path=self.path) from exc
        log.debug("extracted %s to %s", self.path, self._tempdir)
        return self._tempdir

    def choose_interface(self, interface: Interface | None) -> Interface:
        """The interface to run: as asked, else Model Exchange when offered.

        FMPy itself prefers Co-Simulation; railval prefers Model Exchange because it
        then controls the solver.
        """
        offered = self.description.interfaces
        if not offered:
            scheduled = getattr(self.model_description, "scheduledExecution", None) is not None
            raise FmuError(
                "the FMU offers only FMI 3 Scheduled Execution, which railval does not support"
                if scheduled
                else "the FMU offers neither Model Exchange nor Co-Simulation",
                path=self.path,
            )
        if interface is None:
            return "ModelExchange" if "ModelExchange" in offered else "CoSimulation"
        if interface not in INTERFACES:
            raise FmuError(
                f"unknown interface '{interface}'; use 'ModelExchange' or 'CoSimulation'",
                path=self.path,
            )
        if interface not in offered:
            raise FmuError(
                f"the FMU does not offer {interface} (it offers {', '.join(offered)})",
                path=self.path,
            )
        return interface

    def runnable_problems(
        self, interface: Interface, *, allow_execution_tool: bool = False
    ) -> list[str]:
        """Why this FMU cannot run here with ``interface`` (empty when it can)."""
        problems = []
        desc = self.description
        if interface in desc.needs_execution_tool and not allow_execution_tool:
            problems.append(
                f'{interface} has needsExecutionTool="true": the FMU needs its authoring tool '
                "(and possibly its licence) at run time; ask the supplier for a stand-alone "
                "export, or, where the tool is installed, allow it with "
                "--allow-execution-tool (allow_execution_tool = true in case.toml)"
            )
        identifier = desc.model_identifiers[interface]
        library = binary_path(self.root, desc.fmi_version, identifier)
        if not library.is_file():
            from railval.fmu.wine import missing_tools

            missing = missing_tools() if self.windows_dll(interface) is not None else None
            if missing is None or missing:
                problems.append(self._no_binary(library, identifier, missing))
        return problems

    def windows_dll(self, interface: Interface) -> Path | None:
        """The win64 DLL that railval's Wine bridge runs for ``interface`` when there is
        no binary for this platform: FMI 2.0 on Linux x86-64 only (else ``None``)."""
        desc = self.description
        if not desc.fmi_version.startswith("2.") or fmpy.platform != "linux64":
            return None
        identifier = desc.model_identifiers[interface]
        if binary_path(self.root, desc.fmi_version, identifier).is_file():
            return None
        dll = windows_binary_path(self.root, desc.fmi_version, identifier)
        return dll if dll.is_file() else None

    @contextlib.contextmanager
    def library(self, interface: Interface) -> Iterator[Path]:
        """The shared library to load for ``interface`` while the block runs: the FMU's
        binary for this platform, or railval's Wine bridge to its win64 DLL (set up on
        first use; its files are removed when the block ends, the loaded library keeps
        what it read)."""
        desc = self.description
        if self.windows_dll(interface) is None:
            yield binary_path(self.root, desc.fmi_version, desc.model_identifiers[interface])
            return
        with self._bridge(interface).library() as library:
            yield library

    def _bridge(self, interface: Interface) -> Bridge:
        identifier = self.description.model_identifiers[interface]
        if identifier not in self._bridges:
            from railval.fmu.wine import Bridge

            dll = self.windows_dll(interface)
            assert dll is not None
            self._bridges[identifier] = Bridge(dll, identifier)
        return self._bridges[identifier]

    def route(self, interface: Interface) -> str:
        """How the binary runs, in words: its platform folder, or the Wine bridge."""
        desc = self.description
        if self.windows_dll(interface) is None:
            return f"{platform_folder(desc.fmi_version)} binary"
        return self._bridge(interface).route

    def bridge_warnings(self, interface: Interface) -> list[str]:
        """What may keep the win64 DLL behind the bridge from loading (DLLs it imports
        that are not there); empty for a binary loaded as it is."""
        return [] if self.windows_dll(interface) is None else self._bridge(interface).warnings

    def missing_exports(self, interface: Interface) -> list[str]:
        """FMI functions the Windows DLL behind the bridge does not export (the bridge's
        library exports them all); empty for a binary loaded as it is."""
        dll = self.windows_dll(interface)
        if dll is None:
            return []
        from railval.fmu.wine import FMI2_FUNCTIONS

        exports = self._bridge(interface).exports
        return [name for name in FMI2_FUNCTIONS if name not in exports]

    def _no_binary(self, library: Path, identifier: str, bridge_lacks: list[str] | None) -> str:
        """Why there is no library for this platform, the platforms the FMU has, and the
        routes that exist from here (``bridge_lacks``: what the Wine bridge lacks here, where
        it would run the FMU's win64 DLL; ``None`` where it would not)."""
        desc = self.description
        where = f"binaries/{platform_folder(desc.fmi_version)}/{library.name}"
        present = binary_platforms(self.root)
        has = f"it has binaries for {', '.join(present)} only" if present else "it has no binaries"
        message = f"no binary for this platform ({where} is missing; {has})"
        if desc.has_sources:
            files, _ = declared_sources(self.root, self.model_description, identifier)
            missing = [f.relative_to(self.root).as_posix() for f in files if not f.is_file()]
            if files and not missing:
                return f"{message}; the FMU carries C sources: build it with 'railval fmu build'"
            why = (
                f"the declared source files are missing ({', '.join(missing)})"
                if missing
                else "sources/ holds no C files"
            )
            message += f"; its sources cannot build one: {why}"
        else:
            message += " and no sources to build one"
        windows = [p for p in present if p.startswith("win") or p.endswith("-windows")]
        if bridge_lacks:
            from railval.fmu.wine import INSTALL

            message += (
                f"; railval runs its win64 DLL under Wine, but this machine lacks "
                f"{', '.join(bridge_lacks)}: {INSTALL}"
            )
        elif windows:
            message += (
                "; a Windows FMU runs on Windows; here railval's Wine bridge runs only the "
                f"win64 DLLs of FMI 2.0 FMUs on Linux x86-64 (this one: FMI {desc.fmi_version}, "
                f"{', '.join(windows)}); ask the supplier for a binary for this platform or "
                "a source FMU"
            )
        else:
            message += "; ask the supplier for a binary for this platform or a source FMU"
        return message

    def require_runnable(self, interface: Interface, *, allow_execution_tool: bool = False) -> None:
        """Raise :class:`FmuError` listing every reason the FMU cannot run."""
        problems = self.runnable_problems(interface, allow_execution_tool=allow_execution_tool)
        if problems:
            raise FmuError("cannot run this FMU", path=self.path, problems=problems)

    def close(self) -> None:
        """Remove the temporary extraction folder, if any."""
        if self._tempdir is not None:
            shutil.rmtree(self._tempdir, ignore_errors=True)
            self._tempdir = None

    def __enter__(self) -> FmuPackage:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


MAX_EXTRACTED_MB = 1024.0  # default limit on an FMU's unpacked size [MiB]
MAX_EXTRACTED_FILES = 20_000  # default limit on an FMU's number of files


def _check_limits(archive: zipfile.ZipFile, path: Path) -> None:
    """Refuse, before writing anything, an FMU that would unpack to more than 1024 MiB or
    20 000 files (``RAILVAL_FMU_MAX_MB`` / ``RAILVAL_FMU_MAX_FILES`` raise the limits):
    a zip bomb, or an FMU with far more than a model in it."""
    from railval.io import check_zip_limits

    try:
        check_zip_limits(archive, path, "FMU", MAX_EXTRACTED_MB, MAX_EXTRACTED_FILES)
    except InputError as exc:
        raise FmuError(exc.message, path=path) from exc


def fmu_bytes(path: Path) -> bytes:
    """The FMU as ``.fmu`` bytes (an unpacked folder zipped in memory)."""
    if path.is_file():
        return path.read_bytes()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for file in sorted(p for p in path.rglob("*") if p.is_file()):
            archive.write(file, file.relative_to(path).as_posix())
    return buffer.getvalue()
