"""What an FMU writes to its process's stdout and stderr, captured section by section.

A worker process (:mod:`railval.execution.worker`) points its file descriptors 1 and 2
at a pipe that a thread of its own drains (:class:`OutputCapture`): whatever the FMU's
native code, a library it loads or railval's worker code writes there never reaches
railval's terminal, and a flood costs neither memory nor disk. Per section, the first
:data:`LIMIT_BYTES` go into ``<folder>/<section>.<worker pid>.out`` as they arrive (so
that they survive a crash of the worker, all but what the C library still buffered);
the rest is only counted, and a closing ``[railval] ...`` line says how much was not
kept. Output between sections (at instantiation, say) goes into the next section's
file. The parent reads the file (:func:`read_output`) whatever became of the section.

The worker's pid in the file name also tells the parent which worker runs a section
(:func:`section_worker`), so that a worker that ends without a word (``exit(0)`` in the
FMU) fails its section at once instead of after the section timeout.
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import os
import secrets
import sys
import threading
from pathlib import Path

LIMIT_BYTES = 64 * 1024  # kept per section; the rest is counted
_CHUNK = 1 << 16


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (the FMU's printf)."""
    with contextlib.suppress(OSError, AttributeError, TypeError):
        ctypes.CDLL(None).fflush(None)


class OutputCapture:
    """Captures this process's stdout and stderr (file descriptors 1 and 2) into
    per-section files under ``folder`` (see the module's text)."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self._marker = b"\x00railval-sync-" + secrets.token_hex(8).encode() + b"\x00"
        self._lock = threading.Lock()
        self._synced = threading.Event()
        self._file: object | None = None
        self._kept = 0
        self._total = 0
        self._early = bytearray()  # written outside a section: goes to the next one
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        _flush_c_stdio()
        read, write = os.pipe()
        if hasattr(os, "set_inheritable"):
            os.set_inheritable(read, False)
        with contextlib.suppress(OSError, AttributeError):  # Linux: a 1 MiB pipe
            import fcntl

            fcntl.fcntl(write, fcntl.F_SETPIPE_SZ, 1 << 20)
        os.dup2(write, 1)
        os.dup2(write, 2)
        os.close(write)
        self._read = read
        self._thread = threading.Thread(target=self._pump, name="railval-output", daemon=True)
        self._thread.start()

    # -- the draining thread -----------------------------------------------------------
    def _pump(self) -> None:
        carry = b""
        keep = len(self._marker) - 1
        while True:
            try:
                chunk = os.read(self._read, _CHUNK)
            except OSError:
                return
            if not chunk:
                return
            data = carry + chunk
            while True:
                at = data.find(self._marker)
                if at < 0:
                    break
                self._take(data[:at])
                data = data[at + len(self._marker) :]
                self._synced.set()
            # a marker may be split across reads: hold back what could be its start
            carry = data[-keep:] if len(data) > keep else data
            self._take(data[: len(data) - len(carry)])

    def _take(self, data: bytes) -> None:
        if not data:
            return
        with self._lock:
            self._total += len(data)
            room = LIMIT_BYTES - self._kept
            if room <= 0:
                return
            part = data[:room]
            self._kept += len(part)
            if self._file is None:
                self._early += part
                return
            try:
                self._file.write(part)  # type: ignore[attr-defined]
                self._file.flush()  # type: ignore[attr-defined]
            except OSError:  # a full disk: the output is counted, no longer kept
                self._kept = LIMIT_BYTES

    def _sync(self, timeout_s: float = 10.0) -> None:
        """Wait until everything written so far has passed the thread."""
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        _flush_c_stdio()
        if not self._thread.is_alive():
            return
        self._synced.clear()
        try:
            os.write(1, self._marker)
        except OSError:  # the FMU closed or replaced stdout: nothing to wait for
            return
        self._synced.wait(timeout_s)

    # -- sections ----------------------------------------------------------------------
    def begin(self, section: str) -> None:
        """Start capturing into ``section``'s file."""
        self._sync()
        path = self.folder / f"{section}.{os.getpid()}.out"
        handle = path.open("wb")
        with self._lock:
            early = bytes(self._early)
            self._early.clear()
            handle.write(early)
            handle.flush()
            self._file = handle
            self._kept = len(early)
            self._total = len(early)

    def end(self) -> int:
        """Close the section's file; returns the bytes written in the section."""
        self._sync()
        with self._lock:
            handle, total, kept = self._file, self._total, self._kept
            self._file = None
            self._kept = self._total = 0
        if handle is not None:
            if total > kept:
                handle.write(  # type: ignore[attr-defined]
                    f"\n[railval] {total:,} bytes of output in this section; the first "
                    f"{kept:,} are kept above\n".encode()
                )
            handle.close()  # type: ignore[attr-defined]
        return total


def section_file(folder: Path, section: str) -> Path | None:
    """The capture file of ``section`` (``None`` while it has not started)."""
    # exactly <section>.<pid>.out: ids may hold dots ("A" and "A.1" are two sections)
    found = [
        p
        for p in folder.glob(f"{glob.escape(section)}.*.out")
        if p.name[len(section) + 1 : -len(".out")].isdigit()
    ]
    return max(found, key=lambda p: p.stat().st_mtime) if found else None


def section_worker(folder: Path, section: str) -> int | None:
    """The pid of the worker process that runs (or ran) ``section``, else ``None``."""
    path = section_file(folder, section)
    if path is None:
        return None
    try:
        return int(path.name[len(section) + 1 : -len(".out")])
    except ValueError:
        return None


def read_output(folder: Path | None, section: str) -> str:
    """What the FMU's process wrote while ``section`` ran (at most about
    :data:`LIMIT_BYTES`, with a closing note where more was written), ``""`` if nothing."""
    if folder is None:
        return ""
    path = section_file(folder, section)
    if path is None:
        return ""
    try:
        with path.open("rb") as handle:
            data = handle.read(LIMIT_BYTES + 4096)
    except OSError:
        return ""
    return data.decode("utf-8", errors="replace")


__all__ = ["LIMIT_BYTES", "OutputCapture", "read_output", "section_file", "section_worker"]
