"""Reading an archived run: a bag's files in a folder or a zip (never extracted to be
read), and the run they hold as one frozen object.

:class:`BagFiles` gives every file of a bag by its path inside the bag, whether the bag
is a folder or a zip; a zip is read member by member with stated limits (each member's
size, the total, and the compression ratio: an extraction bomb is refused from its
headers before a byte is inflated, and a member that inflates beyond its header is cut
off). :class:`ArchivedRun` is what the report, ``verify`` and ``reproduce`` read of a run:
its record, Method 2 result, values, profile and robustness, parsed once.
"""

from __future__ import annotations

import copy
import hashlib
import io
import json
import os
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import IO, Any

import pandas as pd

from railval.errors import InputError

MANIFEST = "manifest-sha256.txt"
TAG_MANIFEST = "tagmanifest-sha256.txt"
SIGNATURE = "railval-signature.json"  # a tag file written by `railval sign`, after the bag
PROVENANCE = "data/provenance.json"
TOP_LEVEL = ("bagit.txt", "bag-info.txt", MANIFEST, TAG_MANIFEST, SIGNATURE)
VALUES = "characteristic_values.parquet"

# limits on a zipped bag, overridable by environment variables RAILVAL_BAG_MAX_*
LIMITS = {
    "MB": 16384.0,  # everything unpacked [MiB]
    "MEMBER_MB": 4096.0,  # one member unpacked [MiB]
    "FILES": 1_000_000.0,  # members
    "RATIO": 200.0,  # unpacked / packed of a member over 1 MiB (deflate of real data: < 20)
}


def limit(name: str) -> float:
    """A zip limit (``LIMITS``), or its environment variable ``RAILVAL_BAG_MAX_<NAME>``."""
    raw = os.environ.get(f"RAILVAL_BAG_MAX_{name}")
    if raw is None:
        return LIMITS[name]
    try:
        return float(raw)
    except ValueError as exc:
        raise InputError(f"RAILVAL_BAG_MAX_{name}: not a number: {raw!r}") from exc


class BagFiles:
    """The files of a bag (a folder, or a zip holding one folder), by bag-relative path.

    Raises
    ------
    InputError
        No such path, or a file that is not a zip.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.problems: list[str] = []  # zip members refused (bombs, paths leading outside)
        self._zip: zipfile.ZipFile | None = None
        self._members: dict[str, zipfile.ZipInfo] = {}
        self._owner = True  # closes the zip (a view of a folder inside it does not)
        if not self.path.exists():
            raise InputError("no such file or folder", path=self.path)
        if self.path.is_file():
            if not zipfile.is_zipfile(self.path):
                raise InputError("neither a run folder (a bag) nor the .zip of one", path=self.path)
            self._zip = zipfile.ZipFile(self.path)
            self._read_members()

    def _read_members(self) -> None:
        assert self._zip is not None
        infos = [i for i in self._zip.infolist() if not i.is_dir()]
        if len(infos) > limit("FILES"):
            self.problems.append(
                f"zip: {len(infos)} members, more than the limit {limit('FILES'):.0f} "
                "(RAILVAL_BAG_MAX_FILES)"
            )
            return
        total = 0
        tops: set[str] = set()
        for info in infos:
            name = info.filename
            parts = PurePosixPath(name).parts
            if name.startswith("/") or ".." in parts or ":" in parts[0] or "\\" in name:
                self.problems.append(f"zip member {name!r} leads outside the bag: not read")
                continue
            mb = info.file_size / 2**20
            if mb > limit("MEMBER_MB"):
                self.problems.append(
                    f"zip member {name} would unpack to {mb:.0f} MiB, more than the limit "
                    f"{limit('MEMBER_MB'):g} MiB (RAILVAL_BAG_MAX_MEMBER_MB): not read"
                )
                continue
            ratio = info.file_size / max(info.compress_size, 1)
            if info.file_size > 2**20 and ratio > limit("RATIO"):
                self.problems.append(
                    f"zip member {name}: compression ratio {ratio:.0f}:1 "
                    f"({mb:.0f} MiB from {info.compress_size / 2**20:.2f} MiB), more than "
                    f"{limit('RATIO'):g}:1 (RAILVAL_BAG_MAX_RATIO): an extraction bomb, not read"
                )
                continue
            total += info.file_size
            tops.add(parts[0])
            self._members["/".join(parts[1:])] = info
        if total > limit("MB") * 2**20:
            self.problems.append(
                f"zip: would unpack to {total / 2**20:.0f} MiB, more than the limit "
                f"{limit('MB'):g} MiB (RAILVAL_BAG_MAX_MB)"
            )
            self._members = {}
        if len(tops) > 1:
            self.problems.append(
                f"zip: {len(tops)} top-level folders ({', '.join(sorted(tops))}); a zipped "
                "bag holds one"
            )
            self._members = {}

    def within(self, folder: str) -> BagFiles:
        """The bag held in ``folder`` of this one (a sweep's variant run), its files by
        their paths inside it; a zip's view shares this one's open file (close this one)."""
        prefix = folder.strip("/") + "/"
        if self._zip is None:
            return BagFiles(self.path / prefix)
        view = copy.copy(self)
        view.path = self.path / prefix
        view.problems = []
        view._owner = False
        view._members = {
            n[len(prefix) :]: info for n, info in self._members.items() if n.startswith(prefix)
        }
        return view

    @property
    def is_zip(self) -> bool:
        """True for a zipped bag."""
        return self._zip is not None

    def close(self) -> None:
        """Close the zip, if any (not a view's: :meth:`within`)."""
        if self._zip is not None and self._owner:
            self._zip.close()

    def __enter__(self) -> BagFiles:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def names(self) -> set[str]:
        """Every file of the bag, as a path inside it."""
        if self._zip is not None:
            return set(self._members)
        return {
            p.relative_to(self.path).as_posix()
            for p in self.path.rglob("*")
            if p.is_file() or p.is_symlink()
        }

    def exists(self, name: str) -> bool:
        """True when the bag has the file ``name``."""
        if self._zip is not None:
            return name in self._members
        return (self.path / name).is_file()

    def open(self, name: str) -> IO[bytes]:
        """A binary stream of ``name``; a zip member is cut off at its declared size."""
        if self._zip is not None:
            info = self._members[name]
            return _Bounded(self._zip.open(info), info.file_size, name)  # type: ignore[return-value]
        return (self.path / name).open("rb")

    def chunks(self, name: str) -> Iterator[bytes]:
        """``name``'s bytes in blocks of 1 MiB (streamed: nothing written to disk)."""
        with self.open(name) as handle:
            yield from iter(lambda: handle.read(1 << 20), b"")

    def sha256(self, name: str) -> str:
        """SHA-256 of ``name``, streamed."""
        digest = hashlib.sha256()
        for block in self.chunks(name):
            digest.update(block)
        return digest.hexdigest()

    def read_bytes(self, name: str) -> bytes:
        """``name`` whole (for the small files: JSON, TOML, CSV, Parquet tables)."""
        return b"".join(self.chunks(name))

    def read_text(self, name: str) -> str:
        """``name`` as UTF-8 text."""
        return self.read_bytes(name).decode("utf-8")

    def extract(self, into: Path, folder: str = "") -> Path:
        """Copy every readable file of the bag's ``folder`` (default: all) under ``into``,
        relative to that folder (streamed, within the limits); returns ``into``."""
        prefix = folder.rstrip("/") + "/" if folder else ""
        for name in sorted(n for n in self.names() if n.startswith(prefix)):
            target = into / name[len(prefix) :]
            target.parent.mkdir(parents=True, exist_ok=True)
            with target.open("wb") as out:
                for block in self.chunks(name):
                    out.write(block)
        return into


class _Bounded(io.RawIOBase):
    """A zip member's stream that refuses to inflate beyond the size its header states."""

    def __init__(self, raw: IO[bytes], size: int, name: str) -> None:
        self._raw, self._left, self._name = raw, size, name

    def readable(self) -> bool:
        return True

    def read(self, n: int = -1) -> bytes:
        block = self._raw.read(n if n >= 0 else 1 << 20)
        self._left -= len(block)
        if self._left < 0:
            raise InputError(f"zip member {self._name} inflates beyond its stated size")
        return block

    def close(self) -> None:
        self._raw.close()
        super().close()


def manifest(text: str) -> dict[str, str]:
    """A BagIt manifest's ``path -> digest``."""
    entries: dict[str, str] = {}
    for line in text.splitlines():
        if line.strip():
            digest, name = line.split(None, 1)
            entries[name.strip()] = digest
    return entries


def bag_info(text: str) -> dict[str, str]:
    """``bag-info.txt`` as ``label -> value`` (continuation lines joined)."""
    info: dict[str, str] = {}
    label = None
    for line in text.splitlines():
        if line[:1] in (" ", "\t") and label:
            info[label] += " " + line.strip()
        elif ":" in line:
            label, value = line.split(":", 1)
            label = label.strip()
            info[label] = value.strip()
    return info


@dataclass(frozen=True)
class ArchivedRun:
    """A run as its bag holds it, parsed once (the report, verify and reproduce read it).

    Attributes
    ----------
    provenance, record
        ``data/provenance.json`` and its ``record`` (the run record).
    method2
        ``data/outputs/method2.json``.
    values
        The characteristic values (``characteristic_values.parquet``).
    profile_text
        The effective profile (``data/inputs/profile.toml``).
    robustness
        ``data/outputs/robustness.json``.
    bag_info
        ``bag-info.txt``.
    """

    provenance: dict[str, Any]
    record: dict[str, Any]
    method2: dict[str, Any]
    values: pd.DataFrame
    profile_text: str
    robustness: list[dict[str, Any]] = field(default_factory=list)
    bag_info: dict[str, str] = field(default_factory=dict)

    @classmethod
    def read(cls, files: BagFiles, data: str = "data/") -> ArchivedRun:
        """Parse a bag's run files (``data``: the payload folder's prefix; ``""`` for
        a payload folder itself, as the report reads it while the bag is written).

        Raises
        ------
        InputError
            A file missing or unreadable (named).
        """
        name = ""
        try:
            name = f"{data}provenance.json"
            provenance = json.loads(files.read_text(name))
            name = f"{data}outputs/method2.json"
            method2 = json.loads(files.read_text(name))
            name = f"{data}outputs/{VALUES}"
            values = pd.read_parquet(io.BytesIO(files.read_bytes(name)))
            name = f"{data}inputs/profile.toml"
            profile_text = files.read_text(name)
            name = f"{data}outputs/robustness.json"
            robustness = json.loads(files.read_text(name)) if files.exists(name) else []
            name = "bag-info.txt"
            info = bag_info(files.read_text(name)) if files.exists(name) else {}
        except (KeyError, FileNotFoundError) as exc:
            if files.exists(f"{data}sweep.json"):
                raise InputError(
                    f"a sweep's bag, not a run's: its report is {data}report.html; give one "
                    f"of its variants ({data}variants/NN) for a run",
                    path=files.path,
                ) from exc
            raise InputError(f"not a railval run bag: {name} is missing", path=files.path) from exc
        except (ValueError, UnicodeDecodeError, OSError) as exc:
            raise InputError(f"{name}: cannot be read: {exc}", path=files.path) from exc
        return cls(
            provenance,
            provenance.get("record", {}),
            method2,
            values,
            profile_text,
            robustness,
            info,
        )

    def profile(self) -> Any:
        """The archived effective profile (:class:`railval.profile.Profile`)."""
        import tempfile

        from railval.profile import load_profile

        with tempfile.TemporaryDirectory(prefix="railval-profile-") as tmp:
            path = Path(tmp) / "profile.toml"
            path.write_text(self.profile_text, encoding="utf-8")
            return load_profile(path)
