"""pipeline.core (seeds, atomic, sealing, formats, mcap, stage): atomic Parquet with schema and metadata, seeds, MCAP round trips, logging."""

import os

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from pipeline import __version__
from pipeline.core.atomic import atomic_path
from pipeline.core.formats import read_metadata, read_parquet, write_parquet
from pipeline.core.mcap import FRAME_TRANSFORM_SCHEMA, McapLog, frame_transform, mcap_summary, read_mcap
from pipeline.core.seeds import config_hash, derive_seed, rng_for
from pipeline.core.stage import progress, stage_logger

SCHEMA = pa.schema([("a", pa.int64()), ("b", pa.string())])


def test_parquet_roundtrip_schema_and_metadata(tmp_path):
    path = tmp_path / "t.parquet"
    write_parquet(pd.DataFrame({"a": [1, 2], "b": ["x", "y"]}), path, SCHEMA, config={"k": 1}, seed=7,
                  metadata={"classes": ["x", "y"]})  # fmt: skip
    df = read_parquet(path)
    assert df["a"].tolist() == [1, 2] and df["b"].tolist() == ["x", "y"]
    meta = read_metadata(path)
    assert meta["version"] == __version__
    assert meta["config_hash"] == config_hash({"k": 1})
    assert meta["seed"] == "7"
    assert meta["classes"] == '["x", "y"]'


def test_parquet_schema_is_enforced(tmp_path):
    with pytest.raises((pa.ArrowInvalid, pa.ArrowTypeError, TypeError, ValueError)):
        write_parquet(pd.DataFrame({"a": ["not an int"], "b": ["x"]}), tmp_path / "t.parquet", SCHEMA)
    assert not list(tmp_path.iterdir()), "a failed write leaves nothing behind"


def test_parquet_write_is_deterministic(tmp_path):
    df = pd.DataFrame({"a": np.arange(100), "b": [str(i) for i in range(100)]})
    write_parquet(df, tmp_path / "1.parquet", SCHEMA, config={"x": 1}, seed=3)
    write_parquet(df, tmp_path / "2.parquet", SCHEMA, config={"x": 1}, seed=3)
    assert (tmp_path / "1.parquet").read_bytes() == (tmp_path / "2.parquet").read_bytes()


def test_atomic_path_keeps_old_file_on_failure(tmp_path):
    path = tmp_path / "f.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(path) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]


def test_config_hash_ignores_key_order():
    assert config_hash({"a": 1, "b": {"c": 2, "d": 3}}) == config_hash({"b": {"d": 3, "c": 2}, "a": 1})
    assert config_hash({"a": 1}) != config_hash({"a": 2})


def test_seeds_derive_from_keys_not_order():
    s = derive_seed(1, "rollout", "train", 3)
    assert s == derive_seed(1, "rollout", "train", 3)
    others = {derive_seed(1, "rollout", "train", 4), derive_seed(1, "rollout", "test", 3),
              derive_seed(2, "rollout", "train", 3), derive_seed(1, "render", "train", 3)}  # fmt: skip
    assert s not in others and len(others) == 4
    assert 0 <= s < 2**63
    np.testing.assert_array_equal(rng_for(5, "x", 1).random(4), rng_for(5, "x", 1).random(4))


@pytest.mark.parametrize(
    ("args", "seed"),
    [
        ((0, "stage"), 7918687924900922821),
        ((0, "stage", "train", 0), 5013701662722970198),
        ((0, "stage", "train", 1), 3120105634520920192),
        ((1, "rollout", "test", 3), 4739402192716988847),
        ((9, "stage", "shard", 2), 80425294519769650),
        ((0, "stage", 3), 8903140410779193446),  # an int shard is its own words ...
        ((0, "stage", "3"), 4128274029855351038),  # ... a str shard is hashed: they differ
        ((0, "stage", 2**40), 3611756446805229360),  # both 32-bit words of a large int count
        ((0, "stage", -1), 8051590853509511394),  # negative ints are hashed as their str
        ((0, "stage", "-1"), 8051590853509511394),
    ],
)
def test_seed_known_values(args, seed):
    """Literal values, computed once: any change of the derivation (it would change every table) fails here."""
    assert derive_seed(*args) == seed


def test_rng_known_values():
    np.testing.assert_array_equal(
        rng_for(5, "x", 1).random(4),
        [0.8985647304956653, 0.12508141762051628, 0.6827847598380721, 0.0011659180037958405],
    )


def test_seed_does_not_depend_on_python_hash_seed(tmp_path):
    import subprocess
    import sys

    code = "from pipeline.core.seeds import derive_seed; print(derive_seed(9, 'stage', 'shard', 2))"
    outs = {
        subprocess.run(
            [sys.executable, "-c", code],
            env={**os.environ, "PYTHONHASHSEED": h},
            capture_output=True,
            text=True,
            check=True,
        ).stdout  # fmt: skip
        for h in ("1", "2")
    }
    assert len(outs) == 1


def test_mcap_roundtrip(tmp_path):
    path = tmp_path / "log.mcap"
    with McapLog(path, metadata={"seed": 1}) as log:
        log.channel("/wrist", "foxglove.FrameTransform", FRAME_TRANSFORM_SCHEMA)
        log.channel("/joints", "joints", {"type": "object"})
        for i in range(10):
            log.write("/wrist", i * 1000, frame_transform(i * 1000, "world", "wrist", [i, 0, 0], [1, 0, 0, 0]))
        for i in range(5):
            log.write("/joints", i * 1000, {"q": np.arange(3) * i})
    assert log.count == 15
    msgs = list(read_mcap(path))
    assert len(msgs) == 15
    wrist = [m for t, _, m in msgs if t == "/wrist"]
    assert wrist[3]["translation"]["x"] == 3 and wrist[3]["rotation"]["w"] == 1
    assert mcap_summary(path) == {"/wrist": 10, "/joints": 5}


def test_logger_and_progress(tmp_path):
    log_file = tmp_path / "x.log"
    log = stage_logger(log_file, "t")
    assert list(progress(range(5), log, "loop", every_s=0.0)) == list(range(5))
    text = log_file.read_text()
    assert "loop: 1/5" in text and "loop: done, 5" in text


def test_atomic_files_are_world_readable(tmp_path):
    with atomic_path(tmp_path / "a.txt") as tmp:
        tmp.write_text("x")
    assert (tmp_path / "a.txt").stat().st_mode & 0o044 == 0o044


# ----------------------------------------------------------------------------------------------
# What a SIGKILLed writer leaves, and how the next write of the same path removes it
# ----------------------------------------------------------------------------------------------
def _mcap(path, n=20):
    with McapLog(path, metadata={"seed": 1}) as log:
        log.channel("/wrist", "foxglove.FrameTransform", FRAME_TRANSFORM_SCHEMA)
        for i in range(n):
            log.write("/wrist", i * 1000, frame_transform(i * 1000, "world", "wrist", [i, 0, 0], [1, 0, 0, 0]))


def _killed_writer(code, tmp_path):
    """Run `code` in a child Python that SIGKILLs itself at its end (nothing of Python's cleanup runs)."""
    import subprocess
    import sys

    from conftest import ROOT

    script = f"import os, signal\nfrom pipeline.core.atomic import atomic_path\nfrom pipeline.core.mcap import McapLog\n{code}\nos.kill(os.getpid(), signal.SIGKILL)\n"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert proc.returncode == -9, proc.stderr


def test_killed_mcap_leaves_a_hidden_partial_that_the_next_write_removes(tmp_path):
    from pipeline.core.atomic import partial_files

    out = tmp_path / "run"
    out.mkdir()
    _killed_writer(
        "log = McapLog('run/0.mcap').__enter__()\n"
        "log.channel('/j', 'j', {'type': 'object'})\n"
        "log.write('/j', 0, {'q': 1})",
        tmp_path,
    )
    (stale,) = partial_files(out / "0.mcap")
    assert stale.name.startswith(".0.mcap.partial-") and stale.suffix == ".mcap"
    assert [p.name for p in out.iterdir()] == [stale.name], "no final name after a kill"
    other = out / ".1.mcap.partial-abcdefgh.mcap"  # another path's temp file (a job still writing it)
    other.write_bytes(b"")

    _mcap(out / "0.mcap")
    assert sorted(p.name for p in out.iterdir()) == [".1.mcap.partial-abcdefgh.mcap", "0.mcap"]
    clean = tmp_path / "clean"
    _mcap(clean / "0.mcap")
    assert (out / "0.mcap").read_bytes() == (clean / "0.mcap").read_bytes(), "byte-identical to a clean write"


def test_killed_parquet_write_is_removed_by_the_next_write(tmp_path):
    df = pd.DataFrame({"a": [1, 2], "b": ["x", "y"]})
    _killed_writer("tmp = atomic_path('t.parquet').__enter__()\ntmp.write_bytes(b'PAR1 half')", tmp_path)
    assert [p.name for p in tmp_path.iterdir()][0].startswith(".t.parquet.partial-")
    write_parquet(df, tmp_path / "t.parquet", SCHEMA, seed=1)
    assert [p.name for p in tmp_path.iterdir()] == ["t.parquet"]
    write_parquet(df, tmp_path / "clean.parquet", SCHEMA, seed=1)
    assert (tmp_path / "t.parquet").read_bytes() == (tmp_path / "clean.parquet").read_bytes()


def test_partials_of_a_name_are_not_those_of_a_longer_name(tmp_path):
    from pipeline.core.atomic import partial_files, remove_partials

    for name in (".a.partial-1.txt", ".a.b.partial-1.txt", ".ab.partial-1.txt", "a.partial-1.txt"):
        (tmp_path / name).write_text("")
    assert [p.name for p in partial_files(tmp_path / "a")] == [".a.partial-1.txt"]
    assert [p.name for p in remove_partials(tmp_path / "[a]")] == []  # glob characters are literal
    assert partial_files(tmp_path / "missing" / "x") == []


def test_mcap_body_error_removes_the_temp_file(tmp_path):
    with pytest.raises(RuntimeError):
        with McapLog(tmp_path / "x.mcap") as log:
            log.channel("/j", "j", {"type": "object"})
            raise RuntimeError("killed")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("method", ["start", "finish"])
def test_mcap_writer_error_removes_the_temp_file(tmp_path, monkeypatch, method):
    from mcap.writer import Writer

    def fail(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(Writer, method, fail)
    with pytest.raises(OSError, match="disk full"):
        with McapLog(tmp_path / "x.mcap"):
            pass
    assert not list(tmp_path.iterdir())


def test_stage_removes_partials_of_its_outputs(tmp_path):
    import signal
    import sys
    from types import SimpleNamespace

    from pipeline.core.stage import Stage

    mine, theirs = tmp_path / "0.parquet", tmp_path / "1.parquet"
    (tmp_path / ".0.parquet.partial-abcdefgh.parquet").write_bytes(b"")
    (tmp_path / ".1.parquet.partial-abcdefgh.parquet").write_bytes(b"")
    smk = SimpleNamespace(config={"seed": 0}, output=[str(mine), str(tmp_path / "0.mcap")], log=[], threads=1)
    handler, hook = signal.getsignal(signal.SIGTERM), sys.excepthook
    try:
        Stage(smk, "test", 0)
    finally:
        signal.signal(signal.SIGTERM, handler)
        sys.excepthook = hook
    assert [p.name for p in tmp_path.iterdir()] == [".1.parquet.partial-abcdefgh.parquet"]
    assert not theirs.exists()
