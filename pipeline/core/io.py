"""Artifacts, seeds and logs: the few conventions every stage shares.

- Parquet is written atomically (temp file in the same folder, then `os.replace`) with an explicit
  pyarrow schema and key-value metadata: pipeline version, config hash, seed (docs/architecture.md
  section 7). Every file carries Parquet page CRCs and a SHA-256 of its own bytes in the footer;
  `read_parquet` checks both before it returns anything, and moves a corrupted file aside so that
  the next `snakemake` run rebuilds it (docs/robustness.md). npz, PyTorch and MCAP files carry the same
  SHA-256 (`seal_file`; `save_npz`/`load_npz`, `save_torch`/`load_torch`, `McapLog`/`read_mcap`).
- A job killed by SIGKILL leaves its hidden temp file `.<name>.partial-<random><suffix>`; the next write
  of the same path, or the next `Stage` whose outputs include it, removes it.
- Seeds derive from (global seed, stage, shard...) through `numpy.random.SeedSequence`, never from
  worker order, so results do not depend on `--cores` or the executor (docs/architecture.md section 3).
- MCAP logs use JSON-schema channels, which Foxglove and the `mcap` CLI read as they are.
- Each rule logs to its own `log:` file; `progress` reports long loops there at a bounded rate.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import hashlib
import json
import logging
import os
import re
import signal
import sys
import tempfile
import time
import zipfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline import __version__

META_PREFIX = "pipeline."
_UMASK = os.umask(0)
os.umask(_UMASK)


# ----------------------------------------------------------------------------------------------
# Hashes and seeds
# ----------------------------------------------------------------------------------------------
def config_hash(config: Mapping[str, Any] | None) -> str:
    """Stable 16-hex-digit hash of a (JSON-serialisable) config: key order does not matter."""
    if config is None:
        return ""
    blob = json.dumps(config, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _key_words(key: Any) -> list[int]:
    """A key (str, int, ...) as 32-bit words for SeedSequence; strings are hashed, not Python-hash()ed."""
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool) and key >= 0:
        return [int(key) & 0xFFFFFFFF, int(key) >> 32 & 0xFFFFFFFF]
    digest = hashlib.sha256(str(key).encode()).digest()
    return [int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4)]


def derive_seed(global_seed: int, stage: str, *shard: Any) -> int:
    """Seed for (global seed, stage, shard...): same inputs, same seed, on any machine or worker.

    >>> derive_seed(0, "prepare_shapes", "mnist") == derive_seed(0, "prepare_shapes", "mnist")
    True
    """
    words = [int(global_seed) & 0xFFFFFFFF]
    for key in (stage, *shard):
        words += _key_words(key)
    return int(np.random.SeedSequence(words).generate_state(2, np.uint32).view(np.uint64)[0] >> 1)


def rng_for(global_seed: int, stage: str, *shard: Any) -> np.random.Generator:
    """A numpy Generator seeded by `derive_seed`."""
    return np.random.default_rng(derive_seed(global_seed, stage, *shard))


# ----------------------------------------------------------------------------------------------
# Atomic files
# ----------------------------------------------------------------------------------------------
PARTIAL_MARK = ".partial-"


def partial_files(path: str | os.PathLike) -> list[Path]:
    """The temp files `atomic_path` made for `path` that are still there (a writer was killed, or is writing)."""
    path = Path(path)
    if not path.parent.is_dir():
        return []
    return sorted(path.parent.glob(f".{glob.escape(path.name)}{PARTIAL_MARK}*"))


def remove_partials(path: str | os.PathLike) -> list[Path]:
    """Remove what killed writes of `path` left (`partial_files`); returns the removed paths.

    Safe because a path has one writer at a time: Snakemake runs one job per output and locks its outputs,
    and within a job the writes of one path follow each other. Temp files of other paths are never touched.
    """
    removed = []
    for stale in partial_files(path):
        with contextlib.suppress(FileNotFoundError):
            stale.unlink()
            removed.append(stale)
    return removed


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside `path`; on success it replaces `path`, on error it is removed.

    A job killed midway therefore leaves either the old file or none, never a partial one. SIGKILL gives no
    chance to remove the temp file (`.<name>.partial-<random><suffix>`, hidden, never a declared output):
    the next write of the same path removes it first, so a rerun leaves only final names.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_partials(path)
        fd, tmp = tempfile.mkstemp(
            prefix=f".{path.name}{PARTIAL_MARK}", suffix=suffix or path.suffix or ".tmp", dir=path.parent
        )
    except OSError as err:
        raise _write_error(path, err) from err
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp_path, 0o666 & ~_UMASK)  # mkstemp makes 0600; artifacts are for everyone to read
        os.replace(tmp_path, path)
    except OSError as err:
        if _is_write_failure(err):
            raise _write_error(path, err) from err
        raise
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


#: errno values that mean "this folder cannot take the file" (full disk, quota, permissions, read-only mount).
_WRITE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM, errno.EROFS, errno.EFBIG}


def _is_write_failure(err: OSError) -> bool:
    # pyarrow's own file writer raises a bare OSError whose text carries the strerror, not the errno
    return err.errno in _WRITE_ERRNOS or any(os.strerror(e) in str(err) for e in _WRITE_ERRNOS)


def _write_error(path: Path, err: OSError) -> OSError:
    """The same OSError kind (errno kept), its message naming the final path and what to check."""
    hint = {errno.ENOSPC: "the disk is full", errno.EDQUOT: "the disk quota is exceeded"}.get(
        err.errno or 0, "is the results folder writable and is there free space?"
    )
    out = OSError(err.errno, f"cannot write {path}: {err.strerror or err} ({hint}); no partial file is left", str(path))
    return out if err.errno is not None else OSError(f"cannot write {path}: {err} ({hint}); no partial file is left")


def _to_table(data: pd.DataFrame | pa.Table | Mapping[str, Any], schema: pa.Schema | None) -> pa.Table:
    if isinstance(data, pa.Table):
        return data.cast(schema) if schema is not None else data
    if isinstance(data, pd.DataFrame):
        return pa.Table.from_pandas(data, schema=schema, preserve_index=False)
    return pa.Table.from_pydict(dict(data), schema=schema)


def write_parquet(
    data: pd.DataFrame | pa.Table | Mapping[str, Any],
    path: str | os.PathLike,
    schema: pa.Schema | None = None,
    *,
    config: Mapping[str, Any] | None = None,
    seed: int | None = None,
    metadata: Mapping[str, Any] | None = None,
) -> Path:
    """Write a table atomically with an explicit schema and provenance metadata.

    `schema` fixes column types (pass it: inferred types drift with the data, e.g. an all-null column).
    Metadata keys are `pipeline.version`, `pipeline.config_hash`, `pipeline.seed` and, for each entry of
    `metadata`, `pipeline.<key>` holding its JSON encoding.
    """
    table = _to_table(data, schema)
    meta = dict(table.schema.metadata or {})
    meta.pop(b"pandas", None)  # pandas' own index metadata; the schema is the contract
    extra = {
        "version": __version__,
        "config_hash": config_hash(config),
        "seed": "" if seed is None else str(int(seed)),
        "created_unix": "",  # deliberately empty: byte-identical reruns matter more than a timestamp
    }
    for key, value in (metadata or {}).items():
        extra[key] = json.dumps(value, sort_keys=True, default=str)
    for key, value in extra.items():
        meta[(META_PREFIX + key).encode()] = str(value).encode()
    table = table.replace_schema_metadata(meta)
    with atomic_path(path, suffix=".parquet") as tmp:
        # Page CRCs (Parquet's own, verified by `read_parquet`), then the whole-file digest in the footer only
        # (add_key_value_metadata keeps it out of the Arrow schema, so `read_metadata` and pandas never see it).
        with pq.ParquetWriter(tmp, table.schema, compression="zstd", write_page_checksum=True) as writer:
            writer.write_table(table)
            writer.add_key_value_metadata({DIGEST_KEY: _DIGEST_PLACEHOLDER.decode()})
        seal_file(tmp, ".parquet")
    return Path(path)


# ----------------------------------------------------------------------------------------------
# Corruption: detected before anything is read
# ----------------------------------------------------------------------------------------------
#: The one mechanism for every artifact kind: a slot of 64 hex digits inside the file holds the SHA-256 of the
#: file's bytes computed with that slot as 64 zeros. Where the slot sits is the only thing a format decides
#: (`_SLOT_FINDERS`): Parquet, a footer key-value entry; npz and PyTorch files (zip archives), the archive comment;
#: MCAP, an entry of the file's `pipeline` Metadata record. Each is a place every reader of the format ignores.
DIGEST_KEY = META_PREFIX + "sha256"
_DIGEST_PLACEHOLDER = b"0" * 64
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


def _kind(path: Path) -> str:
    suffix = path.suffix if path.suffix in KINDS else Path(path.name.split(PARTIAL_MARK)[-1]).suffix
    if suffix not in KINDS:
        raise ValueError(f"{path}: no checksum slot for {suffix or 'files without a suffix'} (kinds: {sorted(KINDS)})")
    return suffix


def _file_digest(data: bytes, slot: int) -> str:
    h = hashlib.sha256()
    view = memoryview(data)
    h.update(view[:slot])
    h.update(_DIGEST_PLACEHOLDER)
    h.update(view[slot + 64 :])
    return h.hexdigest()


def seal_file(path: str | os.PathLike, kind: str | None = None) -> None:
    """Write the whole-file digest into the file's slot (`kind` a suffix of `KINDS`; by default the path's).

    Parquet and MCAP writers leave a placeholder of 64 zeros (`write_parquet`, `McapLog`); a zip archive (npz,
    PyTorch) gets its comment here. Called on the temp file inside `atomic_path`, so only sealed files get their
    final name."""
    path = Path(path)
    kind = kind or _kind(path)
    data = path.read_bytes()
    if _SLOT_FINDERS[kind] is _zip_slot and _zip_slot(data) is None:
        eocd = _zip_eocd(data)
        if eocd + 22 != len(data):
            raise RuntimeError(f"{path}: the zip archive has a comment already")
        # the comment's length (the EOCD's last field) and the comment itself, in place: no rewrite of the file
        tail = (len(_ZIP_COMMENT) + 64).to_bytes(2, "little") + _ZIP_COMMENT
        h = hashlib.sha256(memoryview(data)[: eocd + 20])
        h.update(tail + _DIGEST_PLACEHOLDER)
        with open(path, "r+b") as fh:
            fh.seek(eocd + 20)
            fh.write(tail + h.hexdigest().encode())
        return
    slot = _SLOT_FINDERS[kind](data)
    if slot is None or data[slot : slot + 64] != _DIGEST_PLACEHOLDER:
        raise RuntimeError(f"{path}: no checksum placeholder in the file")  # a library change: fail loudly
    with open(path, "r+b") as fh:
        fh.seek(slot)
        fh.write(_file_digest(data, slot).encode())


def _verified_bytes(path: Path, kind: str | None = None) -> tuple[bytes, bool]:
    """(bytes, sealed) once the whole-file digest matches; raise CorruptFileError (reason only) otherwise.

    Files written before the digest existed (no slot) pass here: Parquet then relies on its page CRCs and
    structure checks, the other kinds on their own format's checks."""
    data = path.read_bytes()
    slot = _SLOT_FINDERS[kind or _kind(path)](data)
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


def _corrupt(path: Path, reason: str, quarantine: bool, kind: str | None = None) -> CorruptFileError:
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
        return _verified_bytes(path, kind)[0]
    except CorruptFileError as err:
        raise _corrupt(path, str(err), quarantine, kind) from None


def verify_file(path: str | os.PathLike, *, quarantine: bool = False) -> None:
    """Check any sealed artifact without keeping it: Parquet fully (`verify_parquet`), the others by digest."""
    if _kind(Path(path)) == ".parquet":
        verify_parquet(path, quarantine=quarantine)
    else:
        read_verified(path, quarantine=quarantine)


def save_npz(path: str | os.PathLike, arrays: Mapping[str, np.ndarray], compressed: bool = True) -> Path:
    """Write plain arrays as an .npz atomically, sealed (its SHA-256 in the archive comment)."""
    path = Path(path)
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            (np.savez_compressed if compressed else np.savez)(fh, **arrays)
        seal_file(tmp, ".npz")
    return path


def load_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The arrays of an .npz, checked first (`read_verified`); no pickle."""
    import io

    path = Path(path)
    data = read_verified(path, ".npz")
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as err:  # an unsealed damaged file
        raise _corrupt(path, f"{type(err).__name__}: {err}", True, ".npz") from err


def save_torch(path: str | os.PathLike, obj: Any) -> Path:
    """`torch.save` atomically, sealed (its SHA-256 in the zip archive's comment); tensors and plain data only."""
    import torch

    path = Path(path)
    with atomic_path(path, suffix=".pt") as tmp:
        torch.save(obj, tmp)
        seal_file(tmp, ".pt")
    return path


def load_torch(path: str | os.PathLike, map_location: Any = "cpu") -> Any:
    """`torch.load(..., weights_only=True)` of a file checked first (`read_verified`); a user's unsealed file
    is loaded as it is."""
    import io

    import torch

    return torch.load(io.BytesIO(read_verified(path, ".pt")), map_location=map_location, weights_only=True)


def read_table(path: str | os.PathLike, columns: list[str] | None = None, *, quarantine: bool = True) -> pa.Table:
    """Read a Parquet file as a pyarrow Table after checking it: the whole-file SHA-256 in its footer, then
    Parquet's page CRCs while decoding. A truncated, bit-flipped or zeroed file raises `CorruptFileError`
    naming it (and, with `quarantine`, moved aside to `quarantine_path`) before any of its rows is returned."""
    path = Path(path)
    try:
        data, sealed = _verified_bytes(path, ".parquet")
    except CorruptFileError as err:
        raise _corrupt(path, str(err), quarantine) from None
    try:
        return pq.read_table(pa.BufferReader(data), columns=columns, page_checksum_verification=True)
    except (pa.ArrowException, OSError, EOFError) as err:
        if sealed and "checksum" not in str(err).lower():
            raise  # the bytes are those written (digest matched): a wrong column name, not a corrupted file
        if not sealed and columns and "No match for FieldRef" in str(err):
            raise  # an older file without a digest, asked for a column it lacks
        raise _corrupt(path, f"{type(err).__name__}: {err}", quarantine) from err


def verify_parquet(path: str | os.PathLike, *, quarantine: bool = False) -> None:
    """Check a Parquet file's checksums without keeping its rows (raises `CorruptFileError`)."""
    read_table(path, quarantine=quarantine)


def read_parquet(path: str | os.PathLike, columns: list[str] | None = None) -> pd.DataFrame:
    """Read a table into pandas, checked first (`read_table`: a corrupted file is never read)."""
    return read_table(path, columns=columns).to_pandas()


def read_metadata(path: str | os.PathLike) -> dict[str, str]:
    """The `pipeline.*` metadata of a Parquet file, prefix stripped."""
    meta = pq.read_schema(path).metadata or {}
    return {k.decode()[len(META_PREFIX) :]: v.decode() for k, v in meta.items() if k.decode().startswith(META_PREFIX)}


#: The key of a JSON artifact's seal: the SHA-256 of the object's canonical text without it (`write_json`).
JSON_DIGEST_KEY = "_sha256"


def _json_text(obj: Any) -> str:
    return json.dumps(obj, indent=2, sort_keys=True, allow_nan=True)


def write_json(obj: Mapping[str, Any], path: str | os.PathLike, default: Callable[[Any], Any] = str) -> Path:
    """Write a JSON object atomically, sealed like the binary artifacts: `_sha256` holds the SHA-256 of its
    canonical text (sorted keys, 2-space indent) without that key; `read_json` checks it. `default` converts
    what JSON cannot hold (numpy integers, paths)."""
    body = json.loads(json.dumps({k: v for k, v in obj.items() if k != JSON_DIGEST_KEY}, default=default))
    digest = hashlib.sha256(_json_text(body).encode()).hexdigest()
    with atomic_path(path, suffix=".json") as tmp:
        tmp.write_text(_json_text({**body, JSON_DIGEST_KEY: digest}) + "\n")
    return Path(path)


def read_json(path: str | os.PathLike) -> dict[str, Any]:
    """A JSON artifact of `write_json`, its seal checked and removed; a damaged one is `CorruptFileError` naming
    the file (left in place: the JSON artifacts are checkpoint outputs, which Snakemake must see). Unsealed JSON
    (a user's, an older run's) is returned as it is."""
    path = Path(path)
    try:
        obj = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise _corrupt(path, f"not JSON ({err})", False, ".json") from None
    if not isinstance(obj, dict) or JSON_DIGEST_KEY not in obj:
        return obj
    stored = obj.pop(JSON_DIGEST_KEY)
    actual = hashlib.sha256(_json_text(obj).encode()).hexdigest()
    if stored != actual:
        raise _corrupt(path, f"SHA-256 mismatch (file says {str(stored)[:12]}..., content gives {actual[:12]}...)",
                       False, ".json")  # fmt: skip
    return obj


def save_figure(fig: Any, path: str | os.PathLike, **kwargs: Any) -> Path:
    """Save a matplotlib figure atomically and close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".") or "png", **{"dpi": 120, "bbox_inches": "tight", **kwargs})
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------------------------
# MCAP
# ----------------------------------------------------------------------------------------------
class McapLog:
    """Write JSON messages to an MCAP file, atomically. Use as a context manager.

    >>> with McapLog("out.mcap") as log:                                       # doctest: +SKIP
    ...     log.channel("/wrist", "foxglove.PoseInFrame", POSE_IN_FRAME_SCHEMA)
    ...     log.write("/wrist", t_ns, {...})
    """

    def __init__(self, path: str | os.PathLike, metadata: Mapping[str, str] | None = None):
        self.path = Path(path)
        self.metadata = {k: str(v) for k, v in (metadata or {}).items()}
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self.count = 0

    def __enter__(self) -> McapLog:
        from mcap.writer import Writer

        self._stack = contextlib.ExitStack()
        try:
            self._tmp = self._stack.enter_context(atomic_path(self.path, suffix=".mcap"))
            self._fh = self._stack.enter_context(open(self._tmp, "wb"))
            self._writer = Writer(self._fh)
            self._writer.start(profile="", library=f"pipeline {__version__}")
            # the digest's slot (`seal_file` fills it in once the file is complete)
            meta = {"version": __version__, **self.metadata, DIGEST_KEY: _DIGEST_PLACEHOLDER.decode()}
            self._writer.add_metadata("pipeline", meta)
        except BaseException:
            self._stack.__exit__(*sys.exc_info())  # the temp file goes with it
            raise
        return self

    def channel(self, topic: str, schema_name: str, json_schema: Mapping[str, Any]) -> int:
        if topic in self._channels:
            return self._channels[topic]
        if schema_name not in self._schemas:
            self._schemas[schema_name] = self._writer.register_schema(
                name=schema_name, encoding="jsonschema", data=json.dumps(json_schema).encode()
            )
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding="json", schema_id=self._schemas[schema_name]
        )
        return self._channels[topic]

    def write(self, topic: str, log_time_ns: int, message: Mapping[str, Any]) -> None:
        self._writer.add_message(
            channel_id=self._channels[topic],
            log_time=int(log_time_ns),
            publish_time=int(log_time_ns),
            data=json.dumps(message, default=_json_default).encode(),
        )
        self.count += 1

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:  # close the file and remove the temp file; the exception propagates
            self._stack.__exit__(exc_type, exc, tb)
            return
        with self._stack:  # summary and footer, seal, then move into place (or remove, if finish raises)
            self._writer.finish()
            self._fh.close()
            seal_file(self._tmp, ".mcap")


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj)}")


def read_mcap(path: str | os.PathLike, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, dict]]:
    """Yield (topic, log_time_ns, message) from an MCAP file written by `McapLog`, checked first (`read_verified`)."""
    import io

    from mcap.reader import make_reader

    with io.BytesIO(read_verified(path, ".mcap")) as fh:  # checked before any message is yielded
        reader = make_reader(fh)
        for _schema, channel, message in reader.iter_messages(topics=list(topics) if topics else None):
            yield channel.topic, message.log_time, json.loads(message.data)


def mcap_summary(path: str | os.PathLike) -> dict[str, int]:
    """Messages per topic, from the file's summary section (the file checked first)."""
    import io

    from mcap.reader import make_reader

    with io.BytesIO(read_verified(path, ".mcap")) as fh:
        summary = make_reader(fh).get_summary()
    if summary is None or summary.statistics is None:
        return {}
    return {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}


TIME_SCHEMA = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
VECTOR3_SCHEMA = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
QUATERNION_SCHEMA = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
#: Foxglove's `foxglove.FrameTransform`: a viewer draws these in its 3D panel.
FRAME_TRANSFORM_SCHEMA = {
    "title": "foxglove.FrameTransform",
    "type": "object",
    "properties": {
        "timestamp": TIME_SCHEMA,
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": VECTOR3_SCHEMA,
        "rotation": QUATERNION_SCHEMA,
    },
}
#: Foxglove's `foxglove.RawImage` (data base64-encoded, as JSON requires).
RAW_IMAGE_SCHEMA = {
    "title": "foxglove.RawImage",
    "type": "object",
    "properties": {
        "timestamp": TIME_SCHEMA,
        "frame_id": {"type": "string"},
        "width": {"type": "integer"},
        "height": {"type": "integer"},
        "encoding": {"type": "string"},
        "step": {"type": "integer"},
        "data": {"type": "string", "contentEncoding": "base64"},
    },
}


def foxglove_time(t_ns: int) -> dict[str, int]:
    return {"sec": int(t_ns // 1_000_000_000), "nsec": int(t_ns % 1_000_000_000)}


def frame_transform(t_ns: int, parent: str, child: str, pos: Any, quat_wxyz: Any) -> dict[str, Any]:
    """A FrameTransform message; MuJoCo quaternions are (w, x, y, z), Foxglove's are (x, y, z, w)."""
    p = np.asarray(pos, dtype=float)
    q = np.asarray(quat_wxyz, dtype=float)
    return {
        "timestamp": foxglove_time(t_ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": {"x": p[0], "y": p[1], "z": p[2]},
        "rotation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]},
    }


# ----------------------------------------------------------------------------------------------
# Logging
# ----------------------------------------------------------------------------------------------
def stage_logger(log_path: str | os.PathLike | None, name: str = "pipeline") -> logging.Logger:
    """A logger writing to the rule's `log:` file (and stderr), one timestamped line per record."""
    logger = logging.getLogger(name)
    logger.setLevel(logging.INFO)
    logger.handlers.clear()
    logger.propagate = False
    fmt = logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s", "%H:%M:%S")
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if log_path:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_path, mode="w"))
    for handler in handlers:
        handler.setFormatter(fmt)
        logger.addHandler(handler)
    return logger


def progress(
    items: Iterable[Any], logger: logging.Logger, desc: str, total: int | None = None, every_s: float = 5.0
) -> Iterator[Any]:
    """Yield from `items`, logging `desc: i/total (rate/s, eta)` at most every `every_s` seconds."""
    if total is None and hasattr(items, "__len__"):
        total = len(items)  # type: ignore[arg-type]
    start = last = time.monotonic()
    i = 0
    for i, item in enumerate(items, 1):
        yield item
        now = time.monotonic()
        if now - last >= every_s:
            last = now
            rate = i / max(now - start, 1e-9)
            eta = f", eta {(total - i) / rate:.0f}s" if total else ""
            logger.info("%s: %d/%s (%.1f/s%s)", desc, i, total if total else "?", rate, eta)
    logger.info("%s: done, %d in %.1fs", desc, i, time.monotonic() - start)


# ----------------------------------------------------------------------------------------------
# The bridge from a Snakemake script to the pipeline
# ----------------------------------------------------------------------------------------------
class Stage:
    """What a `workflow/scripts/*.py` adapter needs from its `snakemake` object, in one place.

    stage = Stage(snakemake, "prepare_shapes", snakemake.wildcards.dataset)
    stage.log.info(...); rng = stage.rng(); stage.write_parquet(df, path, schema)
    """

    def __init__(self, smk: Any, name: str, *shard: Any):
        self.smk = smk
        self.name = name
        self.shard = shard
        self.config: dict[str, Any] = dict(smk.config)
        self.seed = derive_seed(int(self.config.get("seed", 0)), name, *shard)
        for out in list(getattr(smk, "output", []) or []):
            remove_partials(out)  # what a killed earlier run of this job left beside its outputs
        log_files = list(getattr(smk, "log", []) or [])
        self.log = stage_logger(log_files[0] if log_files else None, name)
        threads = int(getattr(smk, "threads", 1) or 1)
        self.threads = threads
        os.environ.setdefault("OMP_NUM_THREADS", str(threads))
        self.log.info("stage %s %s: seed %d, %d thread(s)", name, "/".join(map(str, shard)), self.seed, threads)
        sys.excepthook = self._log_uncaught  # a failing script leaves its traceback in the rule's log
        # Snakemake stops jobs with SIGTERM: exit through Python so `atomic_path` removes its temp files.
        signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))

    def _log_uncaught(self, exc_type, exc, tb) -> None:
        self.log.error("%s failed", self.name, exc_info=(exc_type, exc, tb))

    def rng(self, *sub: Any) -> np.random.Generator:
        return rng_for(int(self.config.get("seed", 0)), self.name, *self.shard, *sub)

    def write_parquet(self, data: Any, path: str | os.PathLike, schema: pa.Schema | None = None, **meta: Any) -> Path:
        out = write_parquet(data, path, schema, config=self.config, seed=self.seed, metadata=meta or None)
        self.log.info("wrote %s", path)
        return out
