"""Windows-only FMUs on Linux: railval's bridge under Wine.

An FMI 2.0 FMU that has a ``binaries/win64`` DLL and no Linux binary runs through a
bridge of railval's own (sources in ``wine_bridge/``, compiled on first use into the
user's cache folder with the system C compiler and the MinGW-w64 cross compiler):

- a Linux FMI 2.0 library (the *client*) that railval's engines load in place of the
  missing Linux binary, exactly as they load any FMU's binary;
- a Windows program (the *server*) that the client starts under Wine for each instance,
  which loads the FMU's DLL and makes the calls; the two talk over the server's standard
  input and output (two pipes). Nothing listens on a network port, and each instance
  has its own Windows process, so parallel sections do not collide and a DLL that
  crashes takes only its own process (the call fails fmi2Fatal with a message).

FMPy's own remoting was not used: its server listens on all network interfaces at the
fixed TCP port 8080 (FMPy 0.3.32).

Limits: FMI 2.0 only (Model Exchange and Co-Simulation), win64 DLLs only (no win32),
every FMI call is a round trip between two processes (Model Exchange pays it for each
derivative evaluation), and Wine must run the DLL (most plain C/C++ model DLLs do; DLLs
that need a vendor runtime or a licence server may not).
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from railval.errors import FmuError

log = logging.getLogger(__name__)

SOURCES = Path(__file__).resolve().parent / "wine_bridge"
WINE_VARIABLE = "RAILVAL_WINE"
CROSS_COMPILER = "x86_64-w64-mingw32-gcc"
INSTALL = (
    "install Wine and the MinGW-w64 cross compiler "
    "(Debian/Ubuntu: apt install wine64 gcc-mingw-w64-x86-64)"
)
# Wine's environment for the server: its own prefix, no debug chatter, and no offer to
# install Mono or Gecko (which would wait for a user)
WINE_ENVIRONMENT = {"WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml="}
ROUTE = "win64 binary under Wine through railval's bridge"
# every function of FMI 2.0 (the bridge's client library exports them all)
FMI2_FUNCTIONS = tuple(
    "fmi2" + name
    for name in (
        "GetTypesPlatform GetVersion SetDebugLogging Instantiate FreeInstance "
        "SetupExperiment EnterInitializationMode ExitInitializationMode Terminate Reset "
        "GetReal GetInteger GetBoolean GetString SetReal SetInteger SetBoolean SetString "
        "GetFMUstate SetFMUstate FreeFMUstate SerializedFMUstateSize SerializeFMUstate "
        "DeSerializeFMUstate GetDirectionalDerivative EnterEventMode NewDiscreteStates "
        "EnterContinuousTimeMode CompletedIntegratorStep SetTime SetContinuousStates "
        "GetDerivatives GetEventIndicators GetContinuousStates "
        "GetNominalsOfContinuousStates SetRealInputDerivatives GetRealOutputDerivatives "
        "DoStep CancelStep GetStatus GetRealStatus GetIntegerStatus GetBooleanStatus "
        "GetStringStatus"
    ).split()
)


def find_wine() -> str | None:
    """Wine's 64-bit loader: ``RAILVAL_WINE``, else ``wine64`` or ``wine`` on PATH, else
    Debian's ``/usr/lib/wine/wine64`` (Debian does not put it on PATH)."""
    if os.environ.get(WINE_VARIABLE):
        return os.environ[WINE_VARIABLE]
    for name in ("wine64", "wine"):
        found = shutil.which(name)
        if found:
            return found
    debian = Path("/usr/lib/wine/wine64")
    return str(debian) if debian.is_file() else None


def missing_tools() -> list[str]:
    """What the bridge needs and this machine lacks (empty when it can run)."""
    from railval.fmu.build import compiler

    missing = []
    wine = find_wine()
    if wine is None or not Path(wine).is_file():
        missing.append(
            f"Wine ({WINE_VARIABLE}={wine} does not exist)"
            if wine
            else "Wine (no wine64 or wine on PATH, no /usr/lib/wine/wine64)"
        )
    if shutil.which(CROSS_COMPILER) is None:
        missing.append(f"the MinGW-w64 cross compiler ({CROSS_COMPILER})")
    if shutil.which(compiler()) is None:
        missing.append(f"the C compiler ({compiler()})")
    return missing


@functools.cache
def wine_version(wine: str) -> str:
    """``wine --version`` (e.g. ``wine-8.0 (Debian 8.0~repack-4)``)."""
    try:
        out = subprocess.run(
            [wine, "--version"], capture_output=True, text=True, timeout=60, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise FmuError(f"Wine ({wine}) does not run: {exc}") from exc
    return out.stdout.strip() or "unknown version"


@dataclass(frozen=True)
class BridgeBuild:
    """The compiled bridge and the Wine set-up it runs with."""

    client: Path
    server: Path
    wine: str
    prefix: Path
    version: str

    def environment(self) -> dict[str, str]:
        """The server's environment variables beyond the caller's."""
        return {"WINEPREFIX": str(self.prefix), **WINE_ENVIRONMENT}


def _digest(wine: str) -> str:
    from railval.fmu.build import compiler, fmi_headers_dir

    h = hashlib.sha256(f"{compiler()} {CROSS_COMPILER} {wine}\n".encode())
    for path in sorted(SOURCES.glob("*.[ch]")):
        h.update(path.name.encode() + b"\0" + path.read_bytes())
    for name in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
        h.update((fmi_headers_dir() / name).read_bytes())
    return h.hexdigest()[:16]


def bridge_build() -> BridgeBuild:
    """The bridge, compiled once per source and tool version into the user's cache
    folder, and Wine's prefix there, set up once (under a lock: parallel workers wait
    for the first).

    Raises
    ------
    FmuError
        A tool is missing (named, with the install command), a compilation failed, or
        Wine does not start.
    """
    from railval.demo import cache_root
    from railval.fmu.build import compiler, fmi_headers_dir

    missing = missing_tools()
    if missing:
        raise FmuError(
            "railval's Wine bridge cannot run here: " + ", ".join(missing) + " missing; " + INSTALL
        )
    wine = find_wine()
    assert wine is not None
    root = cache_root() / "wine-bridge"
    folder = root / _digest(wine)
    prefix = root / "prefix"
    try:
        root.mkdir(parents=True, exist_ok=True)
        with open(root / "lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not (folder / "railval-bridge-server.exe").is_file():
                _build(folder, compiler(), fmi_headers_dir())
            build = BridgeBuild(
                folder / "railval-bridge-client.so",
                folder / "railval-bridge-server.exe",
                wine,
                prefix,
                wine_version(wine),
            )
            if not (prefix / "system.reg").is_file():
                _set_up_prefix(build)
    except OSError as exc:
        raise FmuError(f"railval's Wine bridge cannot be set up in {root}: {exc}") from exc
    return build


def _build(folder: Path, cc: str, headers: Path) -> None:
    from railval.fmu.build import run_compiler

    staging = Path(tempfile.mkdtemp(prefix=".build-", dir=folder.parent))
    try:
        includes = [f"-I{SOURCES}", f"-I{headers}"]
        run_compiler(
            [cc, "-std=gnu99", "-O2", "-fPIC", "-shared", *includes,
             str(SOURCES / "client.c"), "-o", str(staging / "railval-bridge-client.so"), "-ldl"],
            "railval's Wine bridge (client)",
        )  # fmt: skip
        run_compiler(
            [CROSS_COMPILER, "-O2", "-static", *includes, str(SOURCES / "server.c"),
             "-o", str(staging / "railval-bridge-server.exe")],
            "railval's Wine bridge (server)",
        )  # fmt: skip
        if folder.exists():
            shutil.rmtree(folder)
        os.replace(staging, folder)
        log.info("built railval's Wine bridge in %s", folder)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _set_up_prefix(build: BridgeBuild) -> None:
    """Create Wine's prefix (a few seconds, once): run the server without arguments."""
    log.info("setting up Wine's prefix in %s", build.prefix)
    try:
        proc = subprocess.run(
            [build.wine, str(build.server)],
            env={**os.environ, **build.environment()},
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise FmuError(f"Wine ({build.wine}) does not start: {exc}") from exc
    if "usage: railval-bridge-server.exe" not in proc.stderr:
        raise FmuError(
            f"Wine ({build.wine}, {build.version}) does not run railval's bridge",
            problems=proc.stderr.strip().splitlines()[-20:],
        )


def read_dll(dll: Path) -> tuple[set[str], list[str]]:
    """The names a Windows DLL exports and the DLLs it imports (from its PE export and
    import tables).

    Raises
    ------
    FmuError
        The file is not a 64-bit x86 Windows DLL.
    """
    import pefile

    directories = [
        pefile.DIRECTORY_ENTRY[f"IMAGE_DIRECTORY_ENTRY_{name}"] for name in ("EXPORT", "IMPORT")
    ]
    try:
        pe = pefile.PE(str(dll), fast_load=True)
        pe.parse_data_directories(directories=directories)
    except (OSError, pefile.PEFormatError) as exc:
        raise FmuError(f"not a Windows DLL: {exc}", path=dll) from exc
    try:
        if pe.FILE_HEADER.Machine != pefile.MACHINE_TYPE["IMAGE_FILE_MACHINE_AMD64"]:
            raise FmuError("not a 64-bit x86 (win64) DLL", path=dll)
        table = getattr(pe, "DIRECTORY_ENTRY_EXPORT", None)
        symbols = table.symbols if table else []
        exports = {s.name.decode(errors="replace") for s in symbols if s.name}
        entries = getattr(pe, "DIRECTORY_ENTRY_IMPORT", [])
        imports = [e.dll.decode(errors="replace") for e in entries]
    finally:
        pe.close()
    return exports, imports


def unresolved_imports(dll: Path, imports: list[str], prefix: Path) -> list[str]:
    """The DLLs ``dll`` imports that are neither beside it nor among Wine's system DLLs
    in ``prefix`` (names compared without case, as Windows does)."""
    beside = {p.name.lower() for p in dll.parent.iterdir()}
    system = prefix / "drive_c" / "windows" / "system32"
    known = {p.name.lower() for p in system.iterdir()} if system.is_dir() else set()
    return [name for name in imports if name.lower() not in beside | known]


class Bridge:
    """One FMU's win64 DLL behind the bridge: the compiled bridge, Wine, and what the
    DLL exports."""

    def __init__(self, dll: Path, identifier: str) -> None:
        self.build = bridge_build()
        self.dll = dll
        self.identifier = identifier
        self.exports, imports = read_dll(dll)
        missing = unresolved_imports(dll, imports, self.build.prefix)
        self.warnings = (
            [
                f"its win64 DLL imports {', '.join(missing)}, found neither beside it nor "
                "among Wine's system DLLs: it will not load unless Wine finds them elsewhere "
                "(ask the supplier for the runtime DLLs the FMU needs)"
            ]
            if missing
            else []
        )

    @contextlib.contextmanager
    def library(self) -> Iterator[Path]:
        """A copy of the client library named for the FMU, its settings file beside it,
        for loading: the library reads its settings when loaded, and both files are
        removed when the block ends (a worker that is killed later leaves nothing)."""
        folder = Path(tempfile.mkdtemp(prefix="railval-bridge-"))
        try:
            library = folder / f"{self.identifier}.so"
            shutil.copyfile(self.build.client, library)
            lines = [
                f"wine={self.build.wine}",
                f"server={self.build.server}",
                f"dll={self.dll.resolve()}",
                *(f"env={k}={v}" for k, v in self.build.environment().items()),
            ]
            (folder / f"{self.identifier}.so.bridge").write_text("\n".join(lines) + "\n")
            yield library
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    @property
    def route(self) -> str:
        """The route in words, with Wine's version."""
        return f"{ROUTE} ({self.build.version})"
