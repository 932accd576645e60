"""The artifact formats, sealed and written atomically: Parquet with an explicit pyarrow schema and key-value
metadata (pipeline version, config hash, seed; docs/architecture.md section 7), npz, PyTorch, JSON, figures."""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline import __version__
from pipeline.core.atomic import atomic_path
from pipeline.core.sealing import (
    DIGEST_KEY,
    DIGEST_PLACEHOLDER,
    META_PREFIX,
    CorruptFileError,
    corrupt_error,
    file_kind,
    read_verified,
    seal_file,
    verified_bytes,
)
from pipeline.core.seeds import config_hash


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
            writer.add_key_value_metadata({DIGEST_KEY: DIGEST_PLACEHOLDER.decode()})
        seal_file(tmp, ".parquet")
    return Path(path)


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
        raise corrupt_error(path, f"{type(err).__name__}: {err}", True, ".npz") from err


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
        data, sealed = verified_bytes(path, ".parquet")
    except CorruptFileError as err:
        raise corrupt_error(path, str(err), quarantine) from None
    try:
        return pq.read_table(pa.BufferReader(data), columns=columns, page_checksum_verification=True)
    except (pa.ArrowException, OSError, EOFError) as err:
        if sealed and "checksum" not in str(err).lower():
            raise  # the bytes are those written (digest matched): a wrong column name, not a corrupted file
        if not sealed and columns and "No match for FieldRef" in str(err):
            raise  # an older file without a digest, asked for a column it lacks
        raise corrupt_error(path, f"{type(err).__name__}: {err}", quarantine) from err


def verify_parquet(path: str | os.PathLike, *, quarantine: bool = False) -> None:
    """Check a Parquet file's checksums without keeping its rows (raises `CorruptFileError`)."""
    read_table(path, quarantine=quarantine)


def verify_file(path: str | os.PathLike, *, quarantine: bool = False) -> None:
    """Check any sealed artifact without keeping it: Parquet fully (`verify_parquet`), the others by digest."""
    if file_kind(Path(path)) == ".parquet":
        verify_parquet(path, quarantine=quarantine)
    else:
        read_verified(path, quarantine=quarantine)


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
        raise corrupt_error(path, f"not JSON ({err})", False, ".json") from None
    if not isinstance(obj, dict) or JSON_DIGEST_KEY not in obj:
        return obj
    stored = obj.pop(JSON_DIGEST_KEY)
    actual = hashlib.sha256(_json_text(obj).encode()).hexdigest()
    if stored != actual:
        raise corrupt_error(path, f"SHA-256 mismatch (file says {str(stored)[:12]}..., content gives {actual[:12]}...)",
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
