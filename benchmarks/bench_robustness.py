"""Cost of checksummed Parquet (docs/robustness.md): write and read a ~50 MB table with pipeline.core.formats (page
CRCs + whole-file SHA-256, verified on every read) against the same atomic write without checksums and a plain pyarrow read. Prints MB/s and the overhead."""

import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.core.atomic import atomic_path
from pipeline.core.formats import read_parquet, write_parquet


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
    print(
        f"read:  verified {r_ours:.3f} s ({mb / r_ours:.0f} MB/s), plain {r_plain:.3f} s (+{(r_ours / r_plain - 1):.0%})"
    )


def meshes(profile: str | None = "profiles/thesis.yaml") -> None:
    """Every object of a profile generated: how many needed a retry because their written mesh would not load as
    one watertight body (0 expected: the lips and caps are fixed at the source). About 40 s for the thesis's 294."""
    import yaml
    from snakemake.utils import update_config

    from pipeline.config import validate_config
    from pipeline.objects import recipes
    from pipeline.objects.meshes import MeshError
    from pipeline.objects.objectset import plan

    cfg = yaml.safe_load(Path("config.yaml").read_text())
    if profile:
        update_config(cfg, yaml.safe_load(Path(profile).read_text()))
    validate_config(cfg)
    o = cfg["objects"]
    failed, check = [], recipes.check_as_loaded

    def spy(mesh):
        try:
            check(mesh)
        except MeshError as err:
            failed.append(str(err))
            raise

    recipes.check_as_loaded = spy
    specs = plan(o["counts"], o["test_fraction"], int(cfg["seed"]))
    t = time.perf_counter()
    for s in specs:
        recipes.generate(s.class_name, s.index, s.seed, o["max_extent"])
    recipes.check_as_loaded = check
    print(f"meshes ({profile}): {len(specs)} objects in {time.perf_counter() - t:.0f} s, {len(failed)} retried")


if __name__ == "__main__":
    import sys

    main()
    if "--meshes" in sys.argv:
        meshes()
