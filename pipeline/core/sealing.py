"""Sealed files: corruption is detected before anything is read (docs/robustness.md).

Every Parquet file carries page CRCs and a SHA-256 of its own bytes in its footer; npz and PyTorch files (zip
archives) carry it in the archive comment, MCAP files in a metadata record (`seal_file`). A reader checks the
digest first (`read_verified`) and moves a corrupted file aside so that the next `snakemake` run rebuilds it."""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
from pathlib import Path

from pipeline.core.atomic import PARTIAL_MARK

META_PREFIX = "pipeline."


# ----------------------------------------------------------------------------------------------
# Corruption: detected before anything is read
# ----------------------------------------------------------------------------------------------
#: The one mechanism for every artifact kind: a slot of 64 hex digits inside the file holds the SHA-256 of the
#: file's bytes computed with that slot as 64 zeros. Where the slot sits is the only thing a format decides
#: (`_SLOT_FINDERS`): Parquet, a footer key-value entry; npz and PyTorch files (zip archives), the archive comment;
#: MCAP, an entry of the file's `pipeline` Metadata record. Each is a place every reader of the format ignores.
DIGEST_KEY = META_PREFIX + "sha256"
DIGEST_PLACEHOLDER = b"0" * 64
QUARANTINE_MARK = ".corrupt"
_ZIP_EOCD = b"PK\x05\x06"
_ZIP_COMMENT = DIGEST_KEY.encode() + b"="  # the archive comment of a sealed zip: key, '=', 64 hex digits
_MCAP_MAGIC = b"\x89MCAP0\r\n"
#: Kind of each sealed suffix, as messages name it.
KINDS = {".parquet": "Parquet", ".npz": "npz", ".pt": "PyTorch", ".mcap": "MCAP"}


class CorruptFileError(OSError):
    """A pipeline artifact that fails its checksums (truncated, bit-flipped, zeroed): never read it. An OSError (a
    file-level fault), so code that falls back on ValueError for a table of another shape does not swallow it."""


def _footer(data: bytes) -> tuple[int, bytes]:
    """(offset, bytes) of the Parquet footer (FileMetaData) of a whole file held in memory."""
    if len(data) < 12 or data[:4] != b"PAR1" or data[-4:] != b"PAR1":
        raise CorruptFileError(f"not a complete Parquet file ({len(data)} bytes; truncated?)")
    n = int.from_bytes(data[-8:-4], "little")
    start = len(data) - 8 - n
    if not 4 <= start < len(data) - 8:
        raise CorruptFileError(f"footer length {n} does not fit a {len(data)}-byte file (truncated?)")
    return start, data[start : len(data) - 8]


def _parquet_slot(data: bytes) -> int | None:
    """Offset of the digest's 64 hex digits: the value right after the key in the footer's thrift."""
    start, footer = _footer(data)
    key = DIGEST_KEY.encode()
    i = footer.rfind(key)
    if i < 0:
        return None
    j = i + len(key) + 2  # thrift compact: field header 0x18, varint length 0x40, then the value
    if footer[i + len(key) : j] != b"\x18\x40":
        raise CorruptFileError("checksum entry of the footer is damaged")
    return start + j


def _zip_eocd(data: bytes) -> int:
    """Offset of a zip archive's end-of-central-directory record, which must end the file with its comment."""
    i = data.rfind(_ZIP_EOCD, max(0, len(data) - 22 - 0xFFFF))
    while i >= 0 and i + 22 + int.from_bytes(data[i + 20 : i + 22], "little") != len(data):
        i = data.rfind(_ZIP_EOCD, max(0, len(data) - 22 - 0xFFFF), i)  # a match inside the comment or data
    if i < 0:
        raise CorruptFileError(f"not a complete zip archive ({len(data)} bytes; truncated?)")
    return i


def _zip_slot(data: bytes) -> int | None:
    """npz and PyTorch files are zip archives: the digest is the archive comment (`_ZIP_COMMENT` + 64 hex)."""
    comment = data[_zip_eocd(data) + 22 :]
    if len(comment) != len(_ZIP_COMMENT) + 64:
        return None  # no comment (an older file, a user's file), or another one
    if not comment.startswith(_ZIP_COMMENT):  # a seal's length but not its key: a damaged seal
        raise CorruptFileError("checksum comment of the zip archive is damaged")
    return len(data) - 64


def _mcap_slot(data: bytes) -> int | None:
    """The value of the `pipeline.sha256` entry of the `pipeline` Metadata record (written by `McapLog`); the data
    section CRC is not written (mcap's default), and the summary CRC covers the metadata index, not the values."""
    if len(data) < 2 * len(_MCAP_MAGIC) or not data.startswith(_MCAP_MAGIC) or not data.endswith(_MCAP_MAGIC):
        raise CorruptFileError(f"not a complete MCAP file ({len(data)} bytes; truncated?)")
    key = len(DIGEST_KEY).to_bytes(4, "little") + DIGEST_KEY.encode() + (64).to_bytes(4, "little")
    i = data.find(key)
    if i >= 0:
        return i + len(key)
    # an entry of the seal's shape (key of the same length, 64 hex digits) under another key: a damaged seal
    shape = re.escape(key[:4]) + rb".{%d}" % len(DIGEST_KEY) + re.escape(key[-4:]) + rb"[0-9a-f]{64}"
    if re.search(shape, data[:4096], re.S):  # McapLog writes it right after the header
        raise CorruptFileError("checksum entry of the MCAP metadata is damaged")
    return None


_SLOT_FINDERS = {".parquet": _parquet_slot, ".npz": _zip_slot, ".pt": _zip_slot, ".mcap": _mcap_slot}


def file_kind(path: Path) -> str:
    suffix = path.suffix if path.suffix in KINDS else Path(path.name.split(PARTIAL_MARK)[-1]).suffix
    if suffix not in KINDS:
        raise ValueError(f"{path}: no checksum slot for {suffix or 'files without a suffix'} (kinds: {sorted(KINDS)})")
    return suffix


def _file_digest(data: bytes, slot: int) -> str:
    h = hashlib.sha256()
    view = memoryview(data)
    h.update(view[:slot])
    h.update(DIGEST_PLACEHOLDER)
    h.update(view[slot + 64 :])
    return h.hexdigest()


def seal_file(path: str | os.PathLike, kind: str | None = None) -> None:
    """Write the whole-file digest into the file's slot (`kind` a suffix of `KINDS`; by default the path's).

    Parquet and MCAP writers leave a placeholder of 64 zeros (`write_parquet`, `McapLog`); a zip archive (npz,
    PyTorch) gets its comment here. Called on the temp file inside `atomic_path`, so only sealed files get their
    final name."""
    path = Path(path)
    kind = kind or file_kind(path)
    data = path.read_bytes()
    if _SLOT_FINDERS[kind] is _zip_slot and _zip_slot(data) is None:
        eocd = _zip_eocd(data)
        if eocd + 22 != len(data):
            raise RuntimeError(f"{path}: the zip archive has a comment already")
        # the comment's length (the EOCD's last field) and the comment itself, in place: no rewrite of the file
        tail = (len(_ZIP_COMMENT) + 64).to_bytes(2, "little") + _ZIP_COMMENT
        h = hashlib.sha256(memoryview(data)[: eocd + 20])
        h.update(tail + DIGEST_PLACEHOLDER)
        with open(path, "r+b") as fh:
            fh.seek(eocd + 20)
            fh.write(tail + h.hexdigest().encode())
        return
    slot = _SLOT_FINDERS[kind](data)
    if slot is None or data[slot : slot + 64] != DIGEST_PLACEHOLDER:
        raise RuntimeError(f"{path}: no checksum placeholder in the file")  # a library change: fail loudly
    with open(path, "r+b") as fh:
        fh.seek(slot)
        fh.write(_file_digest(data, slot).encode())


def verified_bytes(path: Path, kind: str | None = None) -> tuple[bytes, bool]:
    """(bytes, sealed) once the whole-file digest matches; raise CorruptFileError (reason only) otherwise.

    Files written before the digest existed (no slot) pass here: Parquet then relies on its page CRCs and
    structure checks, the other kinds on their own format's checks."""
    data = path.read_bytes()
    slot = _SLOT_FINDERS[kind or file_kind(path)](data)
    if slot is not None:
        stored = data[slot : slot + 64].decode("ascii", "replace")
        actual = _file_digest(data, slot)
        if stored != actual:
            raise CorruptFileError(f"SHA-256 mismatch (file says {stored[:12]}..., bytes give {actual[:12]}...)")
    return data, slot is not None


def quarantine_path(path: str | os.PathLike) -> Path:
    """Where `read_parquet` moves a corrupted file: hidden, beside it, never a declared output."""
    path = Path(path)
    return path.parent / f".{path.name}{QUARANTINE_MARK}"


def corrupt_error(path: Path, reason: str, quarantine: bool, kind: str | None = None) -> CorruptFileError:
    """The error for a corrupted artifact; with `quarantine` the file is first moved aside (so Snakemake sees
    it missing and reruns the rule that writes it: it cannot rebuild a file that is there and newer than its
    inputs), the bytes kept for inspection."""
    moved = None
    if quarantine:
        with contextlib.suppress(OSError):  # a read-only folder, or another reader moved it first
            os.replace(path, quarantine_path(path))
            moved = quarantine_path(path)
    if moved is not None:
        todo = f"moved it to {moved}; run snakemake again and the rule that writes it rebuilds it"
    else:
        todo = "delete it and run snakemake again (or `snakemake --forcerun <the rule that writes it>`)"
    name = KINDS.get(kind or path.suffix, path.suffix.lstrip("."))
    return CorruptFileError(f"corrupted {name} file {path}: {reason}; {todo}")


def read_verified(path: str | os.PathLike, kind: str | None = None, *, quarantine: bool = True) -> bytes:
    """The bytes of a sealed artifact (Parquet, npz, PyTorch, MCAP: `KINDS`) once its SHA-256 matches; otherwise
    `CorruptFileError` naming the file (moved aside with `quarantine`, so the next run rebuilds it). Unsealed files
    (older ones, a user's weights) are returned as they are."""
    path = Path(path)
    try:
        return verified_bytes(path, kind)[0]
    except CorruptFileError as err:
        raise corrupt_error(path, str(err), quarantine, kind) from None
