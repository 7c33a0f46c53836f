"""Small file helpers: reading time tables, writing files atomically."""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, Any

import pandas as pd

from railval.errors import InputError


def require_file(path: str | Path, what: str = "file") -> Path:
    """``path`` when it is a regular file; otherwise InputError saying what it is instead
    (missing, a directory, a FIFO or device: such a path is never opened, so a FIFO
    cannot block railval)."""
    path = Path(path)
    if path.is_file():
        return path
    if not path.exists():
        raise InputError(f"{what} not found", path=path)
    kind = "a directory" if path.is_dir() else _special_kind(path)
    raise InputError(f"{what} expected, but this is {kind}", path=path)


def _special_kind(path: Path) -> str:
    import stat

    mode = path.stat().st_mode
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe), not a regular file"
    if stat.S_ISSOCK(mode):
        return "a socket, not a regular file"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device, not a regular file"
    return "not a regular file"


def decode_text(raw: bytes, path: Path, what: str, *, bom_ok: bool = False) -> str:
    """``raw`` as UTF-8 text; an InputError naming what is wrong otherwise: a UTF-16 or
    UTF-32 file (by its byte-order mark or its zero bytes), a UTF-8 byte-order mark
    where the format has none (TOML; ``bom_ok`` accepts it, as spreadsheet CSVs have
    it), or the first byte that is not UTF-8."""
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")) or (len(raw) > 1 and b"\x00" in raw[:64]):
        raise InputError(
            f"{what} is UTF-16 or UTF-32 encoded; railval reads UTF-8: save it as UTF-8",
            path=path,
        )
    if raw.startswith(b"\xef\xbb\xbf"):
        if not bom_ok:
            raise InputError(
                f"{what} starts with a UTF-8 byte-order mark (BOM), which TOML does not "
                "allow: save it as UTF-8 without BOM",
                path=path,
            )
        raw = raw[3:]
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise InputError(
            f"{what} is not UTF-8 text: byte 0x{raw[exc.start]:02x} on line {line} "
            "(save it as UTF-8)",
            path=path,
        ) from exc


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """A TOML file (``what`` names it in errors: "case.toml", "profile", "recipe"), with
    clear errors for a missing or special file, an encoding other than UTF-8, a BOM and
    TOML syntax."""
    import tomllib

    path = require_file(path, what)
    text = decode_text(path.read_bytes(), path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{what} is not valid TOML: {exc}", path=path) from exc


def read_input_csv(path: str | Path) -> pd.DataFrame:
    """Read a CSV whose first column is time [s] and the others are signals.

    Raises
    ------
    InputError
        Missing file, unparsable CSV, or non-numeric columns (all named).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file", path=path)
    try:
        frame = pd.read_csv(path, index_col=0)
    except (ValueError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read CSV: {exc}", path=path) from exc
    problems = [
        f"column '{c}' is not numeric"
        for c in frame.columns
        if not pd.api.types.is_numeric_dtype(frame[c])
    ]
    if not pd.api.types.is_numeric_dtype(frame.index):
        problems.append(f"first column '{frame.index.name}' (time [s]) is not numeric")
    if problems:
        raise InputError("unusable input table", path=path, problems=problems)
    frame.index = frame.index.astype(float)
    return frame


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_file(path: str | Path, **open_kw: Any) -> Iterator[IO[str]]:
    """Open a temporary file beside ``path``; rename it to ``path`` only on success.

    Nothing half-written is ever left under ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 would outlive the rename
    try:
        with os.fdopen(fd, "w", **open_kw) as handle:
            yield handle
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` for a writer that wants a file name; renamed to
    ``path`` only on success (see :func:`atomic_file`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_directory(target: str | Path, *, replace: bool = False) -> Iterator[Path]:
    """A temporary folder beside ``target`` (same file system), renamed to ``target``
    only when the block completes; removed on any error or interruption, so that no
    half-written folder is ever left under ``target`` or beside it.

    Parameters
    ----------
    target
        The folder to create.
    replace
        Replace an existing ``target`` (after the new one is complete); otherwise an
        existing ``target`` is an error.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    if target.exists() and not replace:
        raise InputError("already exists", path=target)
    partial = Path(tempfile.mkdtemp(prefix=f".partial-{target.name}-", dir=target.parent))
    os.chmod(partial, 0o777 & ~_umask())  # mkdtemp's 0700 would outlive the rename
    try:
        yield partial
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".old-{target.name}-", dir=target.parent))
            os.replace(target, old / target.name)
            os.replace(partial, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(partial, target)
    except BaseException:
        from railval.interrupts import uninterrupted

        with uninterrupted():  # whole, even if Ctrl-C comes meanwhile
            shutil.rmtree(partial, ignore_errors=True)
        raise


def write_csv_atomic(
    frame: pd.DataFrame, path: str | Path, units: Mapping[str, str] | None = None
) -> None:
    """Write ``frame`` as CSV atomically (see :func:`atomic_file`).

    With ``units``, each column header becomes ``name [unit]``.
    """
    out = frame
    if units is not None:
        out = frame.rename(columns={c: f"{c} [{units.get(c, '')}]" for c in frame.columns})
        out.index = out.index.rename(f"{frame.index.name or 'time'} [s]")
    with atomic_file(path, newline="") as handle:
        out.to_csv(handle)


def write_text_atomic(text: str, path: str | Path) -> None:
    """Write ``text`` atomically (see :func:`atomic_file`)."""
    with atomic_file(path, encoding="utf-8") as handle:
        handle.write(text)


def check_zip_limits(
    archive: Any, path: Path, kind: str, default_mb: float, default_files: int
) -> None:
    """Refuse, before anything is written, a zip archive that would unpack to more than
    ``default_mb`` MiB or ``default_files`` files; the environment variables
    ``RAILVAL_<KIND>_MAX_MB`` and ``RAILVAL_<KIND>_MAX_FILES`` override the limits.

    Raises
    ------
    InputError
        Over a limit (naming the limit, the variable and the largest member).
    """
    name = kind.upper()
    try:
        mb = float(os.environ.get(f"RAILVAL_{name}_MAX_MB", default_mb))
        files = int(os.environ.get(f"RAILVAL_{name}_MAX_FILES", default_files))
    except ValueError as exc:
        raise InputError(f"RAILVAL_{name}_MAX_MB / RAILVAL_{name}_MAX_FILES: {exc}") from exc
    members = archive.infolist()
    total = sum(m.file_size for m in members)
    if len(members) > files:
        raise InputError(
            f"the archive holds {len(members)} files, more than railval unpacks "
            f"({files}; set RAILVAL_{name}_MAX_FILES to allow more)",
            path=path,
        )
    if total > mb * 2**20:
        largest = max(members, key=lambda m: m.file_size)
        raise InputError(
            f"the archive would unpack to {total / 2**20:.1f} MiB, more than railval "
            f"unpacks ({mb:g} MiB; set RAILVAL_{name}_MAX_MB to allow more); largest member "
            f"'{largest.filename}' ({largest.file_size / 2**20:.1f} MiB)",
            path=path,
        )


def json_safe(value: Any) -> Any:
    """``value`` with non-finite floats as ``None`` and keys as strings, for JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value
