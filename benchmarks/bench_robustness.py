"""Cost of checksummed Parquet (docs/robustness.md): write and read a ~50 MB table with pipeline.core.io (page
CRCs + whole-file SHA-256, verified on every read) against the same atomic write without checksums and a plain pyarrow read. Prints MB/s and the overhead."""

import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.core.io import atomic_path, read_parquet, write_parquet


def best(fn, repeats=3):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def _plain_write(table: pa.Table, path: Path) -> None:
    """The writer before checksums: the same atomic temp file + fsync, no page CRCs, no digest."""
    with atomic_path(path, suffix=".parquet") as tmp:
        pq.write_table(table, tmp, compression="zstd")


def main() -> None:
    rng = np.random.default_rng(0)
    n = 3_000_000
    df = pd.DataFrame({"x": rng.normal(size=n), "y": rng.normal(size=n), "i": np.arange(n)})
    table = pa.Table.from_pandas(df, preserve_index=False)
    with tempfile.TemporaryDirectory() as tmp:
        ours, plain = Path(tmp) / "ours.parquet", Path(tmp) / "plain.parquet"
        w_ours = best(lambda: write_parquet(table, ours))
        w_plain = best(lambda: _plain_write(table, plain))
        r_ours = best(lambda: read_parquet(ours))
        r_plain = best(lambda: pq.read_table(plain).to_pandas())
        mb = ours.stat().st_size / 1e6
    print(f"table: {mb:.1f} MB on disk, {n} rows")
    print(f"write: checksummed {w_ours:.3f} s, plain {w_plain:.3f} s (+{(w_ours / w_plain - 1):.0%})")
    print(f"read:  verified {r_ours:.3f} s ({mb / r_ours:.0f} MB/s), plain {r_plain:.3f} s (+{(r_ours / r_plain - 1):.0%})")


if __name__ == "__main__":
    main()
