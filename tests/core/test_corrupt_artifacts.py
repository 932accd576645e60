"""Corrupted, truncated and unwritable artifacts (docs/robustness.md).

Every Parquet file carries Parquet page CRCs and a SHA-256 of its own bytes in the footer; `read_parquet` checks
both before returning a row, names the file and moves it aside so the next `snakemake` run rebuilds it.
"""

import errno
import os

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pipeline.core import atomic
from pipeline.core.formats import read_metadata, read_parquet, verify_parquet, write_parquet
from pipeline.core.sealing import DIGEST_KEY, CorruptFileError, quarantine_path

SCHEMA = pa.schema([("scene", pa.int64()), ("waypoints", pa.list_(pa.float32())), ("name", pa.string())])


def _table(n: int) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    return pd.DataFrame(
        {
            "scene": np.arange(n),
            "waypoints": list(rng.normal(size=(n, 21)).astype(np.float32)),  # like a candidates table
            "name": [f"grasp_{i}" for i in range(n)],
        }
    )


@pytest.fixture
def written(tmp_path):
    path = tmp_path / "candidates.parquet"
    write_parquet(_table(20_000), path, SCHEMA, config={"k": 1}, seed=3)  # ~2 MB: several pages per column
    return path


def _assert_detected(path, what):
    with pytest.raises(CorruptFileError) as err:
        read_parquet(path)
    msg = str(err.value)
    assert str(path) in msg and "snakemake" in msg, msg
    assert not path.exists() and quarantine_path(path).exists(), f"{what}: moved aside, so snakemake rebuilds it"


def test_intact_file_reads_and_keeps_its_metadata(written):
    df = read_parquet(written)
    assert len(df) == 20_000 and df.waypoints[5].dtype == np.float32
    assert read_metadata(written)["seed"] == "3" and "sha256" not in read_metadata(written)
    assert pq.read_metadata(written).metadata[DIGEST_KEY.encode()] != b"0" * 64  # sealed
    verify_parquet(written)
    assert pq.read_table(written).num_rows == 20_000  # still a plain Parquet file for any reader


def test_truncated_file_is_detected(written):
    data = written.read_bytes()
    written.write_bytes(data[: len(data) // 2])
    _assert_detected(written, "truncated")


@pytest.mark.parametrize("where", [0.1, 0.5, 0.9, -0.5])
def test_one_flipped_bit_is_detected_anywhere(written, where):
    """Data pages, page headers and the footer (where=-0.5: the middle of the footer) are all covered."""
    data = bytearray(written.read_bytes())
    if where < 0:
        n = int.from_bytes(data[-8:-4], "little")
        k = len(data) - 8 - n // 2
    else:
        k = int(len(data) * where)
    data[k] ^= 0x10
    written.write_bytes(bytes(data))
    _assert_detected(written, f"bit flip at {k}")


def _zero_middle(path, n: int = 64) -> None:
    """Zero `n` bytes in the middle of a file, in place."""
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid : mid + n] = bytes(n)
    path.write_bytes(bytes(data))


def test_64_zeroed_bytes_in_the_middle_are_detected(written):
    """Before seals, these were read without error and the rollouts ran on altered waypoints."""
    _zero_middle(written)
    _assert_detected(written, "zeroed")


def test_zeroed_bytes_in_a_real_candidates_table(tmp_path):
    """The same on a real candidates table (`candidates.CANDIDATE_SCHEMA`, random-source grasps around a can):
    2,000 grasps of 10 x 27 waypoints."""
    from pipeline.sim import candidates as K

    rng = np.random.default_rng(1)
    theta, z = rng.uniform(0, 2 * np.pi, 500), rng.uniform(0.01, 0.12, 500)
    pts = np.c_[0.033 * np.cos(theta), 0.033 * np.sin(theta), z]
    nrm = np.c_[np.cos(theta), np.sin(theta), np.zeros(500)]
    cand = K.random_candidates(pts, nrm, rng, 100)
    tables = [K.candidates_table(f"s{i:03d}", cand) for i in range(20)]  # the same grasps in 20 scenes
    path = tmp_path / "candidates.parquet"
    write_parquet(pd.concat(tables, ignore_index=True), path, K.CANDIDATE_SCHEMA)
    assert len(read_parquet(path)) == 2000
    _zero_middle(path)
    _assert_detected(path, "zeroed candidates")


def test_page_checksums_alone_catch_a_file_without_the_digest(tmp_path):
    """Files from before the digest (or another writer) with page CRCs are still checked page by page."""
    path = tmp_path / "old.parquet"
    pq.write_table(pa.Table.from_pandas(_table(20_000), SCHEMA, preserve_index=False), path,
                   compression="zstd", write_page_checksum=True)  # fmt: skip
    assert len(read_parquet(path)) == 20_000
    data = bytearray(path.read_bytes())
    data[len(data) // 3 : len(data) // 3 + 64] = bytes(64)
    path.write_bytes(bytes(data))
    _assert_detected(path, "page CRC")


def test_wrong_column_is_not_corruption(written):
    with pytest.raises((KeyError, pa.ArrowInvalid)):
        read_parquet(written, columns=["nope"])
    assert written.exists()


def test_read_only_folder_reports_without_moving(written, monkeypatch):
    data = bytearray(written.read_bytes())
    data[100] ^= 1
    written.write_bytes(bytes(data))

    def refuse(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(atomic.os, "replace", refuse)  # a read-only results folder (root ignores chmod)
    with pytest.raises(CorruptFileError, match="delete it and run snakemake again"):
        read_parquet(written)
    assert written.exists()


# ----------------------------------------------------------------------------------------------
# Full disk, unwritable folder: the path named, no partial file left
# ----------------------------------------------------------------------------------------------
@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_unwritable_results_folder_names_the_path(tmp_path):
    folder = tmp_path / "results"
    folder.mkdir()
    os.chmod(folder, 0o555)
    try:
        with pytest.raises(PermissionError) as err:
            write_parquet(_table(10), folder / "t.parquet", SCHEMA)
        assert str(folder / "t.parquet") in str(err.value) and "writable" in str(err.value)
        with pytest.raises(PermissionError, match="cannot write"):
            write_parquet(_table(10), folder / "sub" / "t.parquet", SCHEMA)  # mkdir of a missing folder
    finally:
        os.chmod(folder, 0o755)
    assert list(folder.iterdir()) == []


def test_unwritable_folder_even_as_root(tmp_path, monkeypatch):
    def refuse(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(kwargs.get("dir")))

    monkeypatch.setattr(atomic.tempfile, "mkstemp", refuse)
    with pytest.raises(PermissionError, match=r"cannot write .*t.parquet: Permission denied \(is the results folder"):
        write_parquet(_table(10), tmp_path / "t.parquet", SCHEMA)
    assert list(tmp_path.iterdir()) == []


def test_full_disk_names_the_path_and_leaves_no_partial(tmp_path, monkeypatch):
    real = pq.ParquetWriter.write_table

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(pq.ParquetWriter, "write_table", full)
    with pytest.raises(OSError) as err:
        write_parquet(_table(10), tmp_path / "t.parquet", SCHEMA)
    assert err.value.errno == errno.ENOSPC and str(tmp_path / "t.parquet") in str(err.value)
    assert "disk is full" in str(err.value)
    assert list(tmp_path.iterdir()) == []
    # pyarrow's own sink raises a bare OSError with the strerror in its text: recognised too
    monkeypatch.setattr(pq.ParquetWriter, "write_table", lambda self, *a, **k: (_ for _ in ()).throw(
        OSError("IOError: [Errno 28] No space left on device")))  # fmt: skip
    with pytest.raises(OSError, match="cannot write .*t.parquet"):
        write_parquet(_table(10), tmp_path / "t.parquet", SCHEMA)
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setattr(pq.ParquetWriter, "write_table", real)
    write_parquet(_table(10), tmp_path / "t.parquet", SCHEMA)
    assert [p.name for p in tmp_path.iterdir()] == ["t.parquet"]


def test_full_disk_for_any_atomic_file(tmp_path):
    with pytest.raises(OSError, match=r"cannot write .*fig.png"):
        with atomic.atomic_path(tmp_path / "fig.png"):
            raise OSError(errno.ENOSPC, "No space left on device")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(FileNotFoundError):  # an unrelated error inside the block is not relabelled
        with atomic.atomic_path(tmp_path / "fig.png"):
            open(tmp_path / "missing-input.txt")


# ----------------------------------------------------------------------------------------------
# End to end: detected by the consumer, rebuilt by the next snakemake run
# ----------------------------------------------------------------------------------------------
SNAKEFILE = """
rule all:
    input: "b.txt"
rule a:
    output: "a.parquet"
    run:
        from pipeline.core.formats import write_parquet
        write_parquet({"x": list(range(20000))}, output[0])
rule b:
    input: "a.parquet"
    output: "b.txt"
    run:
        from pipeline.core.formats import read_parquet
        open(output[0], "w").write(str(int(read_parquet(input[0]).x.sum())))
"""


def test_snakemake_rebuilds_a_corrupted_table(tmp_path):
    """Bit rot (the mtime kept, so nothing looks out of date): the next job reading the table fails naming it and
    moves it aside; the run after that rebuilds it and its consumers, with the right result."""
    import subprocess

    from tests.conftest import ROOT, SNAKEMAKE

    (tmp_path / "Snakefile").write_text(SNAKEFILE)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}

    def run(*args):
        cmd = [*SNAKEMAKE, "-s", str(tmp_path / "Snakefile"), "-d", str(tmp_path), "--cores", "1", *args]
        return subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)

    assert run().returncode == 0
    a = tmp_path / "a.parquet"
    stat = a.stat()
    data = bytearray(a.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 64] = bytes(64)
    a.write_bytes(bytes(data))
    os.utime(a, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    failed = run("--forcerun", "b")
    assert failed.returncode != 0
    out = failed.stdout + failed.stderr
    assert "corrupted Parquet file" in out and "a.parquet" in out, out[-3000:]
    assert not a.exists() and quarantine_path(a).exists()
    assert run().returncode == 0  # a is missing: snakemake reruns a, then b
    assert (tmp_path / "b.txt").read_text() == str(sum(range(20000)))
    verify_parquet(a)


def test_json_artifacts_are_sealed_and_checked(tmp_path):
    """decomposition.json and the CHOP layers' status.json (read by later jobs and by the DAG itself) carry their
    SHA-256 like the binary artifacts: a changed digit is an error naming the file, never a silently wrong number;
    the seal is removed on reading, and numpy scalars go through `default`."""
    from pipeline.core.formats import JSON_DIGEST_KEY, read_json, write_json
    from pipeline.core.sealing import CorruptFileError

    path = write_json({"n_parts": np.int64(7), "seconds": 1.25, "nested": {"b": [1, 2], "a": None}}, tmp_path / "s.json",
                      default=float)  # fmt: skip
    assert JSON_DIGEST_KEY in path.read_text()
    assert read_json(path) == {"n_parts": 7.0, "seconds": 1.25, "nested": {"a": None, "b": [1, 2]}}
    path.write_text(path.read_text().replace("1.25", "1.26"))
    with pytest.raises(CorruptFileError, match=r"corrupted json file .*s\.json: SHA-256 mismatch"):
        read_json(path)
    path.write_text('{"n_parts": 3')  # truncated
    with pytest.raises(CorruptFileError, match="not JSON"):
        read_json(path)
    (tmp_path / "user.json").write_text('{"a": 1}')  # unsealed: as it is
    assert read_json(tmp_path / "user.json") == {"a": 1}
