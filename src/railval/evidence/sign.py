"""Signed bags: an Ed25519 signature over every file digest of a bag.

``railval keygen NAME`` writes ``NAME.key`` (the private key, PEM, readable by its owner
only) and ``NAME.pub`` (the public key, PEM). ``railval sign RUN --key NAME.key`` (or
``railval run --sign NAME.key``) writes the tag file ``railval-signature.json``: the
SHA-256 of every file the two manifests list and of the manifests themselves, the time
and the signer's public key and fingerprint, signed together (``cryptography``'s
Ed25519). ``railval verify RUN --key NAME.pub`` then reports any change after signing,
re-hashed manifests or not, by the file's name (``docs/evidence.md``: what a signature
proves and what it does not).
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from railval.errors import InputError
from railval.evidence.archive import MANIFEST, SIGNATURE, TAG_MANIFEST, BagFiles, manifest

FORMAT = "railval signature 1"


def _crypto() -> Any:
    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.asymmetric import ed25519

    return serialization, ed25519


def fingerprint(raw_public: bytes) -> str:
    """``SHA256:<first 16 bytes, hex>`` of a raw 32-byte Ed25519 public key."""
    return "SHA256:" + hashlib.sha256(raw_public).hexdigest()[:32]


def keygen(name: str | Path) -> tuple[Path, Path, str]:
    """Write a new key pair ``NAME.key`` (private, mode 0600) and ``NAME.pub``.

    Raises
    ------
    InputError
        Either file exists already.
    """
    serialization, ed25519 = _crypto()
    base = Path(name)
    private_path, public_path = (
        base.with_name(base.name + ".key"),
        base.with_name(base.name + ".pub"),
    )
    for path in (private_path, public_path):
        if path.exists():
            raise InputError("already exists: railval never overwrites a key", path=path)
    key = ed25519.Ed25519PrivateKey.generate()
    private_pem = key.private_bytes(
        serialization.Encoding.PEM,
        serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption(),
    )
    public = key.public_key()
    public_pem = public.public_bytes(
        serialization.Encoding.PEM, serialization.PublicFormat.SubjectPublicKeyInfo
    )
    base.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(private_path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as handle:
        handle.write(private_pem)
    public_path.write_bytes(public_pem)
    raw = public.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)
    return private_path, public_path, fingerprint(raw)


def _private_key(path: Path) -> Any:
    serialization, ed25519 = _crypto()
    try:
        key = serialization.load_pem_private_key(path.read_bytes(), password=None)
    except FileNotFoundError as exc:
        raise InputError("key file not found", path=path) from exc
    except (ValueError, TypeError) as exc:
        raise InputError(f"not an unencrypted PEM private key: {exc}", path=path) from exc
    if not isinstance(key, ed25519.Ed25519PrivateKey):
        raise InputError("not an Ed25519 private key (railval keygen writes one)", path=path)
    return key


def trusted_keys(path: Path) -> dict[str, Any]:
    """The Ed25519 public keys of a PEM file (one or several keys), by fingerprint."""
    serialization, ed25519 = _crypto()
    try:
        text = path.read_text(encoding="ascii")
    except FileNotFoundError as exc:
        raise InputError("key file not found", path=path) from exc
    except (UnicodeDecodeError, OSError) as exc:
        raise InputError(f"not a PEM public key file: {exc}", path=path) from exc
    end = "-----END PUBLIC KEY-----"
    blocks = [b + end for b in text.split(end) if "-----BEGIN PUBLIC KEY-----" in b]
    if not blocks:
        raise InputError(
            "no PEM public key in the file (railval keygen writes NAME.pub)", path=path
        )
    keys = {}
    for block in blocks:
        try:
            key = serialization.load_pem_public_key(block.strip().encode("ascii"))
        except ValueError as exc:
            raise InputError(f"unreadable public key: {exc}", path=path) from exc
        if not isinstance(key, ed25519.Ed25519PublicKey):
            raise InputError("not an Ed25519 public key", path=path)
        raw = key.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)
        keys[fingerprint(raw)] = key
    return keys


def _message(payload: dict[str, Any]) -> bytes:
    """What is signed: the signature file's content without the signature, canonical."""
    body = {k: v for k, v in payload.items() if k != "signature"}
    return json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True).encode()


def signed_digests(files: BagFiles) -> dict[str, str]:
    """The digests a signature covers: every file both manifests list, and the manifests."""
    listed = manifest(files.read_text(MANIFEST))
    tags = manifest(files.read_text(TAG_MANIFEST)) if files.exists(TAG_MANIFEST) else {}
    out = {**listed, **tags}
    for name in (MANIFEST, TAG_MANIFEST):
        if files.exists(name):
            out[name] = files.sha256(name)
    out.pop(SIGNATURE, None)  # a tag manifest re-made after signing may list it
    return dict(sorted(out.items()))


def sign_bag(bag: Path, key_path: Path) -> str:
    """Sign a bag folder with the private key at ``key_path``; returns the fingerprint.

    Raises
    ------
    InputError
        Not a bag folder (a zip: sign the folder before packing), or an unusable key.
    """
    serialization, _ = _crypto()
    key = _private_key(Path(key_path))
    bag = Path(bag)
    if not bag.is_dir() or not (bag / MANIFEST).is_file():
        raise InputError(
            "not a bag folder (sign the run folder; `railval pack` zips it signed)", path=bag
        )
    with BagFiles(bag) as files:
        digests = signed_digests(files)
    raw = key.public_key().public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)
    payload: dict[str, Any] = {
        "format": FORMAT,
        "algorithm": "Ed25519",
        "public_key": base64.b64encode(raw).decode("ascii"),
        "fingerprint": fingerprint(raw),
        "signed_utc": datetime.now(UTC).isoformat(),
        "files": digests,
    }
    payload["signature"] = base64.b64encode(key.sign(_message(payload))).decode("ascii")
    from railval.io import write_text_atomic

    write_text_atomic(json.dumps(payload, indent=2) + "\n", bag / SIGNATURE)
    return str(payload["fingerprint"])


@dataclass(frozen=True)
class SignatureCheck:
    """What a bag's signature says: ``status`` is ``unsigned``, ``valid`` (and
    ``trusted`` when checked against trusted keys) or ``invalid``; ``problems`` name
    every file changed after signing and every reason the signature fails."""

    status: str
    fingerprint: str = ""
    signed_utc: str = ""
    trusted: bool | None = None  # None: no trusted keys given
    problems: tuple[str, ...] = ()


def check_signature(
    files: BagFiles, digests_now: dict[str, str], keys: dict[str, Any] | None
) -> SignatureCheck:
    """Check a bag's signature: cryptographically (with its own public key, and that key
    among ``keys`` where given), then each signed digest against the files now
    (``digests_now``: the digest of every file, computed by verify)."""
    _, ed25519 = _crypto()
    if not files.exists(SIGNATURE):
        if keys:
            return SignatureCheck(
                "unsigned",
                trusted=False,
                problems=("unsigned: the bag carries no signature, and --key asks for one",),
            )
        return SignatureCheck("unsigned")
    try:
        payload = json.loads(files.read_text(SIGNATURE))
        raw = base64.b64decode(payload["public_key"])
        signature = base64.b64decode(payload["signature"])
        signed = dict(payload["files"])
        fp = str(payload["fingerprint"])
    except (ValueError, KeyError, TypeError) as exc:
        return SignatureCheck("invalid", problems=(f"{SIGNATURE}: unreadable ({exc})",))
    problems = []
    if fingerprint(raw) != fp:
        problems.append(f"{SIGNATURE}: the fingerprint does not belong to its public key")
    try:
        ed25519.Ed25519PublicKey.from_public_bytes(raw).verify(signature, _message(payload))
    except Exception:  # cryptography raises InvalidSignature or ValueError
        problems.append(
            f"{SIGNATURE}: the signature does not verify: the signature file was edited"
        )
    trusted = None
    if keys is not None:
        trusted = fp in keys
        if not trusted:
            problems.append(
                f"signed by {fp}, which is not a trusted key (--key); trusted: "
                + ", ".join(sorted(keys))
            )
    digests_now = {k: v for k, v in digests_now.items() if k != SIGNATURE}
    if not problems:
        for name, digest in signed.items():
            now = digests_now.get(name)
            if now is None:
                problems.append(f"changed after signing: {name} is missing")
            elif now != digest:
                problems.append(f"changed after signing: {name}")
        for name in sorted(set(digests_now) - set(signed)):
            problems.append(f"changed after signing: {name} was added")
    return SignatureCheck(
        "invalid" if problems else "valid",
        fp,
        str(payload.get("signed_utc", "")),
        trusted,
        tuple(problems),
    )
