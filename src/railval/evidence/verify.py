"""``railval verify``: is an archived run what was written, and does it agree with itself?

Three layers, each naming what it finds (``docs/evidence.md``):

1. **checksums**: every file of the tag manifest and of the payload manifest against its
   SHA-256; missing files; files in no manifest (at the top level of the bag, or in
   ``data/``); a manifest that was itself edited is named as such, not the files it
   lists; zip members refused by the limits (bombs, paths leading outside);
2. **signature** (``railval-signature.json``): unsigned, or valid (and by a trusted key
   with ``--key``), or every file changed after signing, re-hashed or not;
3. **consistency**: the verdict and every Method 2 number of method2.json, method2.csv,
   bag-info.txt and provenance.json equal what :func:`railval.method2.score` gives on
   the archived characteristic values with the archived profile; the CSV and Parquet
   values agree; the FMU's SHA-256 is provenance.json's; every payload file is listed
   in provenance.json. A sweep's bag (:mod:`railval.evidence.sweep_bag`): every
   variant's run bag checked so, and the sweep table against the variants' runs.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from railval.errors import InputError
from railval.evidence.archive import (
    MANIFEST,
    PROVENANCE,
    TAG_MANIFEST,
    TOP_LEVEL,
    ArchivedRun,
    BagFiles,
    manifest,
)
from railval.evidence.sign import SignatureCheck, check_signature, trusted_keys
from railval.evidence.sweep_bag import is_sweep, sweep_inconsistencies, variant_folders


@dataclass
class Verification:
    """What :func:`verify` found: ``problems`` (checksums, files, zip members),
    ``inconsistencies`` (the bag disagreeing with itself) and the signature."""

    bag: str
    files: int = 0
    problems: list[str] = field(default_factory=list)
    inconsistencies: list[str] = field(default_factory=list)
    signature: SignatureCheck = field(default_factory=lambda: SignatureCheck("unsigned"))
    bagit_error: str | None = None
    bagit_checked: bool = False  # the bagit library's validation ran (folders)

    @property
    def checksums_ok(self) -> bool:
        """Every file as the manifests say, nothing missing or added."""
        return not self.problems and self.bagit_error is None

    @property
    def intact(self) -> bool:
        """Checksums, signature (where there is one) and consistency all hold."""
        return (
            self.checksums_ok
            and not self.inconsistencies
            and self.signature.status != "invalid"
            and not self.signature.problems
        )


def verify(path: str | Path, key: Path | None = None) -> Verification:
    """Verify a bag (folder or zip) as the module describes; ``key``: a PEM file of
    trusted public keys (the signature must be by one of them).

    Raises
    ------
    InputError
        No such path, not a bag (or a zip of one), an unusable key file.
    """
    keys = trusted_keys(Path(key)) if key is not None else None
    with BagFiles(path) as files:
        result = Verification(bag=str(path), problems=list(files.problems))
        if not files.exists("bagit.txt") or not files.exists(MANIFEST):
            if files.problems:
                return result  # what the zip's limits refused is the finding
            raise InputError(
                f"not a railval run bag: bagit.txt or {MANIFEST} is missing", path=path
            )
        digests = _checksums(files, result)
        result.signature = check_signature(files, digests, keys)
        if is_sweep(files):
            _sweep(files, result)
        else:
            _consistency(files, result, digests)
        if not files.is_zip and not result.problems:
            _bagit(Path(path), result)
    return result


def _checksums(files: BagFiles, result: Verification) -> dict[str, str]:
    """Compare every file with the manifests; returns the digest of every file now."""
    present = files.names()
    digests = {name: files.sha256(name) for name in sorted(present)}
    tags = manifest(files.read_text(TAG_MANIFEST)) if files.exists(TAG_MANIFEST) else {}
    if not tags:
        result.problems.append(f"missing: {TAG_MANIFEST} (the bag's tag files are unprotected)")
    edited_tags = set()
    for name, digest in sorted(tags.items()):
        if name not in present:
            result.problems.append(f"missing: {name} (listed in {TAG_MANIFEST})")
        elif digests[name] != digest:
            edited_tags.add(name)
            result.problems.append(
                f"modified: {name} (tag file: its SHA-256 differs from {TAG_MANIFEST}; "
                f"{name} or {TAG_MANIFEST} was edited)"
            )
    listed = manifest(files.read_text(MANIFEST))
    for name, digest in sorted(listed.items()):
        if name not in present:
            result.problems.append(f"missing: {name}")
        elif digests[name] != digest:
            if MANIFEST in edited_tags:
                result.problems.append(
                    f"{name} does not match {MANIFEST}, which was itself edited after the bag "
                    "was written (the file may be intact)"
                )
            else:
                result.problems.append(f"modified: {name} (SHA-256 differs from the manifest)")
    for name in sorted(present - set(listed) - set(tags)):
        if "/" not in name:
            if name not in TOP_LEVEL:
                result.problems.append(f"added at the bag's top level: {name} (in no manifest)")
        else:
            result.problems.append(f"added: {name} (not in the manifest)")
    result.files = len(listed)
    return digests


def _sweep(files: BagFiles, result: Verification) -> None:
    """A sweep's bag (:mod:`railval.evidence.sweep_bag`): every variant's run bag checked
    as a run bag (checksums against its own manifests, consistency; findings prefixed
    with its folder), and the sweep table against the variants' runs."""
    try:
        payload, folders = variant_folders(files)
    except InputError as exc:
        result.inconsistencies.append(exc.message)
        return
    for folder in folders:
        inner = Verification(bag=folder)
        if not files.exists(f"{folder}/bagit.txt") or not files.exists(f"{folder}/{MANIFEST}"):
            result.problems.append(f"{folder}: the variant's run bag is missing or incomplete")
            continue
        sub = files.within(folder)
        digests = _checksums(sub, inner)
        _consistency(sub, inner, digests)
        result.problems.extend(f"{folder}: {p}" for p in inner.problems)
        result.inconsistencies.extend(f"{folder}: {p}" for p in inner.inconsistencies)
    sweep_inconsistencies(files, payload, result.inconsistencies.append)


def _bagit(path: Path, result: Verification) -> None:
    import bagit  # type: ignore[import-untyped]

    result.bagit_checked = True
    try:
        bagit.Bag(str(path)).validate(processes=1)
    except bagit.BagError as exc:
        result.bagit_error = str(exc).splitlines()[0]


def _consistency(files: BagFiles, result: Verification, digests: dict[str, str]) -> None:
    """The bag against itself: re-derive the verdict and Method 2 from its own values
    (``digests``: every file's SHA-256 from the checksum pass, not hashed again).

    Long by reason: each re-derivation (values, Method 2 per quantity, verdict,
    robustness lines) is compared in turn, every inconsistency collected."""
    from railval.method2 import score

    say = result.inconsistencies.append
    try:
        run = ArchivedRun.read(files)
        profile = run.profile()
    except InputError as exc:
        say(exc.message)
        return
    record = run.record
    try:
        again = score(run.values, profile, dict(record.get("failed_sections", {})))
    except (InputError, KeyError, ValueError, TypeError) as exc:
        say(f"the archived characteristic values cannot be scored again: {exc}")
        return
    archived = run.method2
    derived = again.to_dict()
    for key in ("verdict", "relaxed_design_rules", "provisional_limits"):
        if differs(archived.get(key), derived.get(key)):
            say(
                f"data/outputs/method2.json: {key} is {archived.get(key)!r}, but the archived "
                f"values and profile give {derived.get(key)!r}"
            )
    by_id = {q["quantity"]: q for q in archived.get("quantities", [])}
    for q in derived["quantities"]:
        old = by_id.get(q["quantity"], {})
        for k, v in q.items():
            if differs(old.get(k), v):
                say(
                    f"data/outputs/method2.json: {q['quantity']}.{k} is {old.get(k)!r}, but the "
                    f"archived values and profile give {v!r}"
                )
    if len(archived.get("findings", [])) != len(derived["findings"]):
        say(
            f"data/outputs/method2.json: {len(archived.get('findings', []))} finding(s), the "
            f"archived values give {len(derived['findings'])}"
        )
    _method2_csv(files, again, say)
    for where, value in (
        ("bag-info.txt Railval-Verdict", run.bag_info.get("Railval-Verdict")),
        (f"{PROVENANCE} record.verdict", record.get("verdict")),
    ):
        want = again.verdict_text if where.startswith("bag-info") else again.verdict
        if value != want:
            say(f"{where} is {value!r}, but the archived values give {want!r}")
    _values_csv(files, run.values, say)
    fmu = run.provenance.get("fmu", {})
    fmu_file = f"data/{fmu.get('file', '')}"
    if not files.exists(fmu_file):
        say(f"{PROVENANCE}: the FMU {fmu_file} it names is not in the bag")
    else:
        digest = digests[fmu_file]
        for where, want in (
            (f"{PROVENANCE} fmu.sha256", fmu.get("sha256")),
            (f"{PROVENANCE} record.fmu.sha256", record.get("fmu", {}).get("sha256")),
        ):
            if want != digest:
                say(
                    f"{fmu_file}: SHA-256 {digest[:16]}... differs from {where} "
                    f"({str(want)[:16]}...)"
                )
    listed = run.provenance.get("files")
    payload = {n for n in files.names() if n.startswith("data/") and n != PROVENANCE}
    if listed is None:
        say(f"{PROVENANCE} lists no payload files (written by a railval before 0.1)")
    else:
        for name in sorted(payload - {f"data/{n}" for n in listed}):
            say(f"{name}: not one of the files provenance.json lists (added to the bag)")
        for name in sorted({f"data/{n}" for n in listed} - payload):
            say(f"{name}: listed in provenance.json but not in the bag")


def differs(a: Any, b: Any) -> bool:
    """``a`` and ``b`` differ beyond float rounding (1e-12 relative; None = not finite)."""
    if isinstance(a, float | int) and isinstance(b, float | int) and not isinstance(a, bool):
        if isinstance(b, bool):
            return a != b
        return not math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=1e-300)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) != len(b) or any(differs(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return set(map(str, a)) != set(map(str, b)) or any(
            differs(a.get(k, a.get(str(k))), v) for k, v in b.items()
        )
    return a != b


def _method2_csv(files: BagFiles, again: Any, say: Any) -> None:
    name = "data/outputs/method2.csv"
    if not files.exists(name):
        say(f"{name} is missing")
        return
    table = pd.read_csv(io.BytesIO(files.read_bytes(name)))
    want = again.summary_frame()
    if list(table["quantity"]) != list(want["quantity"]):
        say(f"{name}: quantities {list(table['quantity'])} differ from method2's")
        return
    for column in want.columns.drop("quantity"):
        if column not in table.columns:
            say(f"{name}: column {column} is missing")
            continue
        for q, a, b in zip(want["quantity"], table[column], want[column], strict=True):
            if differs(_plain(a), _plain(b)):
                say(
                    f"{name}: {q}.{column} is {_plain(a)!r}, the archived values give {_plain(b)!r}"
                )


def _plain(x: Any) -> Any:
    if hasattr(x, "item"):
        x = x.item()
    if isinstance(x, float) and math.isnan(x):
        return None
    return x


def _values_csv(files: BagFiles, values: pd.DataFrame, say: Any) -> None:
    name = "data/outputs/characteristic_values.csv"
    if not files.exists(name):
        say(f"{name} is missing")
        return
    csv = pd.read_csv(io.BytesIO(files.read_bytes(name)), dtype={"section": str, "signal": str})
    if len(csv) != len(values) or list(csv.columns) != list(values.columns):
        say(f"{name}: {len(csv)} rows and columns {list(csv.columns)} against the Parquet's")
        return
    for i, (a, b) in enumerate(
        zip(csv.itertuples(index=False), values.itertuples(index=False), strict=True)
    ):
        for column, x, y in zip(values.columns, a, b, strict=True):
            if differs(_plain(x) if not isinstance(y, str) else str(x), _plain(y)):
                say(
                    f"{name} row {i + 2} ({b[0]}, {b[2]}, {b[3]}): {column} is {_plain(x)!r}, "
                    f"characteristic_values.parquet has {_plain(y)!r}"
                )
                return
