"""Building source-code FMUs with the system C compiler.

The FMI 2.0 and 3.0 headers come from the installed FMPy package (``fmpy/c-code``);
railval ships no copy. The result is a ``.fmu`` archive with the sources and a binary
for this platform. A hash of everything that goes into the build is stored in the
archive's zip comment, so an unchanged FMU is not rebuilt.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import fmpy

from railval import __version__
from railval.errors import FmuError
from railval.fmu.package import (
    binary_path,
    declared_sources,
    read_description,
    schema_problems,
    windows_binary_path,
)

log = logging.getLogger(__name__)

CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-Wall")
# the one other target: win64 DLLs with Debian's MinGW-w64 cross compiler (for testing
# the Wine bridge with an FMU of railval's own that has Windows binaries only)
WIN64_COMPILER = "x86_64-w64-mingw32-gcc"
WIN64_CFLAGS = ("-std=c99", "-O2", "-shared", "-Wall", "-static-libgcc")
TARGETS = ("host", "win64")


@dataclass(frozen=True)
class BuildResult:
    """Outcome of :func:`build_fmu`.

    Attributes
    ----------
    fmu
        The ``.fmu`` archive.
    rebuilt
        False when the archive was up to date and left as it was.
    libraries
        Shared libraries compiled, as paths inside the archive.
    digest
        Hash of the build inputs.
    """

    fmu: Path
    rebuilt: bool
    libraries: tuple[str, ...]
    digest: str


def fmi_headers_dir() -> Path:
    """Folder of the FMI headers shipped with FMPy."""
    return Path(fmpy.__file__).parent / "c-code"


def compiler() -> str:
    """The C compiler: ``$CC`` or ``cc``."""
    return os.environ.get("CC", "cc")


def _payload(folder: Path) -> list[Path]:
    """Files of the unpacked FMU that go into the archive (symlinks followed)."""
    files = []
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder)
        if rel.parts[0] == "binaries" or not path.is_file():
            continue
        files.append(path)
    return files


def _toolchain(target: str) -> tuple[str, tuple[str, ...]]:
    """Compiler and flags for ``target``."""
    return (compiler(), CFLAGS) if target == "host" else (WIN64_COMPILER, WIN64_CFLAGS)


def _library(root: Path, fmi_version: str, identifier: str, target: str) -> Path:
    path = binary_path if target == "host" else windows_binary_path
    return path(root, fmi_version, identifier)


def _digest(folder: Path, files: list[Path], target: str = "host") -> str:
    h = hashlib.sha256()
    cc, flags = _toolchain(target)
    h.update(f"railval {__version__} {cc} {' '.join(flags)}\n".encode())
    for path in files:
        h.update(path.relative_to(folder).as_posix().encode() + b"\0")
        h.update(path.read_bytes())
    return h.hexdigest()


def stored_digest(fmu: Path) -> str | None:
    """The build hash stored in an archive by :func:`build_fmu`, if any."""
    try:
        with zipfile.ZipFile(fmu) as archive:
            return json.loads(archive.comment.decode() or "{}").get("railval_build")
    except (OSError, zipfile.BadZipFile, ValueError):
        return None


def build_fmu(
    folder: str | Path,
    out: str | Path | None = None,
    *,
    force: bool = False,
    target: str = "host",
) -> BuildResult:
    """Compile an unpacked source-code FMU for this platform and zip it.

    Parameters
    ----------
    folder
        Unpacked FMU: ``modelDescription.xml`` and ``sources/``.
    out
        Archive to write; default ``<folder>.fmu`` beside the folder.
    force
        Rebuild even when the archive is up to date.
    target
        ``"host"`` (this platform, the system C compiler) or ``"win64"`` (a Windows
        DLL only, with the MinGW-w64 cross compiler ``x86_64-w64-mingw32-gcc``).

    Raises
    ------
    FmuError
        Missing files, an invalid model description, no compiler, or compiler errors.
    """
    folder = Path(folder).resolve()
    archive_path = Path(out) if out is not None else folder.with_suffix(".fmu")
    if not folder.is_dir():
        raise FmuError("not a folder (give an unpacked source-code FMU)", path=folder)
    sources = folder / "sources"
    if not sources.is_dir():
        raise FmuError("no sources/ folder: nothing to build", path=folder)
    # a schema error does not stop the build (the runner refuses such an FMU unless told
    # not to validate, and `railval fmu check` lists the errors); it is logged here
    md = read_description(folder, validate=False)
    for problem in schema_problems(folder):
        log.warning("%s: modelDescription.xml: %s", folder, problem)
    if target not in TARGETS:
        raise FmuError(f"unknown build target '{target}' (use {' or '.join(TARGETS)})")
    files = _payload(folder)
    digest = _digest(folder, files, target)
    if not force and archive_path.is_file() and stored_digest(archive_path) == digest:
        log.info("%s is up to date", archive_path)
        return BuildResult(archive_path, False, (), digest)

    cc = _toolchain(target)[0]
    if shutil.which(cc) is None:
        raise FmuError(
            f"C compiler '{cc}' not found "
            + ("(set CC or install gcc)" if target == "host" else "(install gcc-mingw-w64-x86-64)")
        )
    if sys.platform == "win32":
        raise FmuError("building FMUs is supported on Linux and macOS only")

    identifiers = sorted(
        {part.modelIdentifier for part in (md.modelExchange, md.coSimulation) if part is not None}
    )
    tmp = Path(tempfile.mkdtemp(prefix="railval-build-"))
    libraries = []
    try:
        for identifier in identifiers:
            library = _library(tmp, md.fmiVersion, identifier, target)
            library.parent.mkdir(parents=True, exist_ok=True)
            _compile(folder, md, identifier, library, target)
            libraries.append(library.relative_to(tmp).as_posix())
        archive_path.parent.mkdir(parents=True, exist_ok=True)
        partial = archive_path.with_name(archive_path.name + ".partial")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in files:
                archive.write(path, path.relative_to(folder).as_posix())
            for rel in libraries:
                archive.write(tmp / rel, rel)
            archive.comment = json.dumps({"railval_build": digest}).encode()
        os.replace(partial, archive_path)  # never a half-written archive under the name
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        partial = archive_path.with_name(archive_path.name + ".partial")
        if partial.exists():
            partial.unlink()
    log.info("built %s", archive_path)
    return BuildResult(archive_path, True, tuple(libraries), digest)


INCLUDED_C = re.compile(r'^\s*#\s*include\s*"([^"]+\.c)"', re.M)


def compiled_alone(files: list[Path]) -> list[Path]:
    """The C files to hand to the compiler: those not ``#include``d by another of them.
    FMUSDK's models include ``fmuTemplate.c`` (and some exporters build one unity file
    that includes the rest): compiled on its own as well, it would define every FMI
    function twice."""
    included: set[Path] = set()
    for file in files:
        text = file.read_text(encoding="utf-8", errors="replace")
        included.update((file.parent / name).resolve() for name in INCLUDED_C.findall(text))
    kept = [f for f in files if f.resolve() not in included]
    if len(kept) < len(files):
        log.info(
            "not compiled on their own (included by another source): %s",
            ", ".join(f.name for f in files if f not in kept),
        )
    return kept or files


def _compile(
    folder: Path, md: object, identifier: str, library: Path, target: str = "host"
) -> None:
    files, defines = declared_sources(folder, md, identifier)
    missing = [f.relative_to(folder).as_posix() for f in files if not f.is_file()]
    if missing:
        raise FmuError("declared source files are missing", path=folder, problems=missing)
    if not files:
        raise FmuError("sources/ contains no C files", path=folder)
    files = compiled_alone(files)
    cc, flags = _toolchain(target)
    command = [
        cc,
        *flags,
        *defines,
        f"-I{folder / 'sources'}",
        f"-I{fmi_headers_dir()}",
        *map(str, files),
        "-o",
        str(library),
        "-lm",
    ]
    run_compiler(command, identifier, folder)


def run_compiler(command: list[str], what: str, path: Path | None = None) -> None:
    """Run a compiler command; its messages are logged, a failure raised with the last 30
    lines of them.

    Raises
    ------
    FmuError
        ``compiling WHAT failed (exit N)``, naming ``path``.
    """
    log.debug("compiling: %s", " ".join(command))
    proc = subprocess.run(command, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise FmuError(
            f"compiling {what} failed (exit {proc.returncode})",
            path=path,
            problems=proc.stderr.strip().splitlines()[-30:],
        )
    if proc.stderr.strip():
        log.info("compiler messages for %s:\n%s", what, proc.stderr.strip())
