"""Faults (docs/robustness.md): jobs killed with SIGKILL midway and rerun with
`--rerun-incomplete` end with the artifacts of an uninterrupted run (training resumes from its checkpoint), and
every non-Parquet artifact (npz, PyTorch, MCAP) carries a SHA-256 that its readers check before they use a byte.

The DAG test runs one upstream (the smoke profile, random candidates, two test scenes, 80 training epochs) and copies
it: one copy runs `rollout` and `train` uninterrupted, the other has each job killed midway (the whole process
group, SIGKILL: no Python cleanup) and then runs `snakemake --rerun-incomplete` to the same targets.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from mcap.reader import make_reader

from pipeline.core.atomic import partial_files
from pipeline.core.formats import load_npz, load_torch, read_parquet, save_npz, save_torch, verify_file
from pipeline.core.mcap import McapLog, mcap_summary, read_mcap
from pipeline.core.sealing import DIGEST_KEY, CorruptFileError, quarantine_path, read_verified
from tests.conftest import ROOT, SNAKEMAKE, run_snakemake
from tests.helpers.tables import TIMING, assert_same_table

SMOKE = str(ROOT / "profiles" / "smoke.yaml")
EPOCHS = 40  # 30-200 ms each on the loaded machine: the kill at epoch 3 lands well before the end
OVERLAY = {  # two bottles (one for training, one for testing) instead of the smoke profile's seven objects
    "objects": {"counts": {"bottle": 2, "can": 0, "box": 0, "mug": 0, "fork": 0, "teapot": 0}, "test_fraction": 0.5},
    "sim": {"candidate_source": "random", "scenes_per_shard": 2, "candidates_per_scene": 8},
    "evaluative": {"epochs": EPOCHS, "patience": EPOCHS},
}
ROLL = "results/grasping/rollouts/test/0.parquet"
MCAP = "results/grasping/rollouts/test/0.mcap"
WEIGHTS = "results/grasping/models/em1.pt"
TRAIN_LOG = "results/grasping/models/em1_log.parquet"
CKPT = WEIGHTS + ".checkpoint"
UPSTREAM = [
    "results/grasping/candidates/test/0.parquet",
    "results/grasping/dataset/train.parquet",
    "results/grasping/models/em1_backbone.pt",
]


# ----------------------------------------------------------------------------------------------
# Checksums of npz, PyTorch and MCAP files (one mechanism: pipeline.core.sealing.seal_file / read_verified)
# ----------------------------------------------------------------------------------------------
def _npz(path: Path) -> None:
    save_npz(path, {"x": np.arange(2000, dtype=np.float64), "n": np.array(3)})


def _pt(path: Path) -> None:
    save_torch(path, {"state_dict": {"w": torch.arange(2000, dtype=torch.float32)}, "meta": "{}"})


def _mcap(path: Path) -> None:
    with McapLog(path, metadata={"seed": "7"}) as log:
        log.channel("/t", "t", {"type": "object"})
        for i in range(50):
            log.write("/t", i, {"i": i, "pad": "x" * 40})


WRITERS = {"npz": _npz, "pt": _pt, "mcap": _mcap}


def _flip(path: Path, at: int) -> None:
    data = bytearray(path.read_bytes())
    data[at] ^= 0x10
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("kind", sorted(WRITERS))
def test_sealed_files_still_read_with_their_formats_own_readers(kind, tmp_path):
    path = tmp_path / f"a.{kind}"
    WRITERS[kind](path)
    if kind == "npz":
        assert np.load(path, allow_pickle=False)["x"].sum() == np.arange(2000).sum()
        assert zipfile.ZipFile(path).comment.startswith(b"pipeline.sha256=")
    elif kind == "pt":
        assert torch.load(path, weights_only=True)["state_dict"]["w"].shape == (2000,)
    else:
        with open(path, "rb") as fh:
            reader = make_reader(fh, validate_crcs=True)
            assert sum(1 for _ in reader.iter_messages()) == 50
            meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["pipeline"]["seed"] == "7" and len(meta["pipeline"][DIGEST_KEY]) == 64
    verify_file(path)  # intact: no error, nothing moved
    assert path.exists()


@pytest.mark.parametrize("kind", sorted(WRITERS))
def test_a_flipped_bit_anywhere_is_detected_and_the_file_moved_aside(kind, tmp_path):
    reference = tmp_path / f"ref.{kind}"
    WRITERS[kind](reference)
    size = reference.stat().st_size
    seal = reference.read_bytes().find(DIGEST_KEY.encode())  # the seal's own key, too
    for at in sorted({0, 9, size // 3, size // 2, size - 70, size - 30, size - 1, seal, seal + 5}):
        path = tmp_path / f"a.{kind}"
        shutil.copyfile(reference, path)
        _flip(path, at)
        with pytest.raises(CorruptFileError, match=rf"corrupted \w+ file .*a\.{kind}: .*moved it to"):
            read_verified(path)
        assert not path.exists() and quarantine_path(path).exists(), at
        quarantine_path(path).unlink()


@pytest.mark.parametrize("kind", sorted(WRITERS))
@pytest.mark.parametrize("keep", [0.5, -1, -40])
def test_a_truncated_file_is_detected(kind, keep, tmp_path):
    path = tmp_path / f"a.{kind}"
    WRITERS[kind](path)
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)] if keep > 0 else data[:keep])
    with pytest.raises(CorruptFileError, match="truncated|SHA-256 mismatch"):
        verify_file(path, quarantine=True)
    assert quarantine_path(path).exists()


def test_unsealed_files_of_older_runs_or_users_still_load(tmp_path):
    np.savez(tmp_path / "old.npz", x=np.ones(3))
    torch.save({"w": torch.ones(2)}, tmp_path / "user.pt")
    assert load_npz(tmp_path / "old.npz")["x"].tolist() == [1, 1, 1]
    assert load_torch(tmp_path / "user.pt")["w"].tolist() == [1, 1]


def test_pipeline_readers_check_models_weights_and_logs(tmp_path):
    """The readers that matter: GM models (generative.load_model), EM weights (model_files.load_model / load_state,
    evaluative.load_backbone_state_dict) and the MCAP readers; each refuses a damaged file, naming it."""
    from pipeline.grasping.evaluative import model_files as MF
    from pipeline.grasping.evaluative import networks as EV
    from pipeline.grasping.generative import model as G

    # the digest is checked before the arrays are read, so any sealed npz shows the GM reader's check
    gm = tmp_path / "gm.npz"
    save_npz(gm, {"x": np.ones(4)})
    _flip(gm, gm.stat().st_size // 2)
    with pytest.raises(CorruptFileError, match="gm.npz"):
        G.load_model(gm)

    spec = EV.ModelSpec(name="em1", width=0.0625, image_size=32, init="scratch")
    model = EV.build_model(spec, seed=0)
    weights = tmp_path / "em1.pt"
    MF.save_model(model, weights)
    loaded = MF.load_model(weights).state_dict()
    assert all(torch.equal(loaded[k], v) for k, v in model.state_dict().items())
    for reader in (MF.load_model, MF.load_state, lambda p: EV.load_backbone_state_dict(model, p)):
        MF.save_model(model, weights)
        _flip(weights, weights.stat().st_size // 2)
        with pytest.raises(CorruptFileError, match="corrupted PyTorch file .*em1.pt"):
            reader(weights)
        assert quarantine_path(weights).exists() and not weights.exists()

    log = tmp_path / "r.mcap"
    for reader in (lambda p: list(read_mcap(p)), mcap_summary):
        _mcap(log)
        _flip(log, log.stat().st_size // 2)
        with pytest.raises(CorruptFileError, match="corrupted MCAP file"):
            reader(log)


def test_a_corrupted_checkpoint_restarts_training_from_the_first_epoch(tmp_path, caplog, one_torch_thread):
    from pipeline.grasping.evaluative import networks as EV
    from pipeline.grasping.evaluative import training as TRN
    from tests.helpers.grasp_data import synthetic_grasp_data

    data = synthetic_grasp_data(n_views=8, grasps_per_view=4, size=32)
    spec = EV.ModelSpec(name="em1", width=0.0625, image_size=32, init="scratch")
    cfg = TRN.TrainConfig(epochs=2, batch_size=8)
    ckpt = tmp_path / "em1.pt.checkpoint"
    ref, _ = TRN.train(EV.build_model(spec, seed=0), data, None, cfg)
    TRN.train(EV.build_model(spec, seed=0), data, None, TRN.TrainConfig(epochs=1, batch_size=8), checkpoint=ckpt)
    _flip(ckpt, ckpt.stat().st_size // 2)
    state, metrics = TRN.train(EV.build_model(spec, seed=0), data, None, cfg, checkpoint=ckpt)
    assert "corrupted PyTorch file" in caplog.text and "starts from the first epoch" in caplog.text
    assert metrics["epoch"].tolist() == [1, 2] and quarantine_path(ckpt).exists()
    assert all(torch.equal(ref[k], state[k]) for k in ref)


# ----------------------------------------------------------------------------------------------
# SIGKILL midway, then --rerun-incomplete
# ----------------------------------------------------------------------------------------------
def _args(folder: Path) -> list[str]:
    return ["--configfile", SMOKE, str(folder / "faults.yaml")]


def _kill_midway(folder: Path, target: str, ready) -> None:
    """Start `snakemake <target>` in its own process group; SIGKILL the whole group once `ready()` holds."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    cmd = [*SNAKEMAKE, "-s", str(ROOT / "Snakefile"), "-d", str(folder), "--cores", "2", target, *_args(folder)]
    proc = subprocess.Popen(
        cmd, cwd=folder, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.time() + 180
    try:
        while not ready():
            assert proc.poll() is None, f"{target}: the job ended before it could be killed midway"
            assert time.time() < deadline, f"{target}: no progress in 180 s"
            time.sleep(0.01)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert not (folder / target).exists(), f"{target}: finished before the kill"
    run_snakemake("--unlock", *_args(folder), cwd=folder)  # the killed run's lock, as after any crash


def _epochs_logged(folder: Path) -> int:
    log = folder / "logs" / "train" / "em1.log"
    return log.read_text().count(f"/{EPOCHS}: train loss") if log.exists() else 0


@pytest.fixture(scope="module")
def killed_and_whole(tmp_path_factory):
    whole = tmp_path_factory.mktemp("whole")
    (whole / "faults.yaml").write_text(yaml.safe_dump(OVERLAY))
    run_snakemake("--cores", "2", *UPSTREAM, *_args(whole), cwd=whole)
    killed = tmp_path_factory.mktemp("killed") / "run"
    shutil.copytree(whole, killed, symlinks=True)

    rollout_mcap = killed / MCAP
    _kill_midway(killed, ROLL, lambda: bool(partial_files(rollout_mcap)))
    assert partial_files(rollout_mcap), "the killed rollout left its temp file"
    left = {p.name for p in rollout_mcap.parent.iterdir()}
    # What a rerun would do for the killed shard and the training side beside it (the dataset needs the
    # training shard's rollouts, which are whole): the killed rollout alone.
    plan = run_snakemake("-n", "--cores", "2", "--rerun-incomplete", ROLL, UPSTREAM[1], *_args(killed), cwd=killed)
    _kill_midway(killed, WEIGHTS, lambda: _epochs_logged(killed) >= 3)
    after = load_torch(killed / CKPT)["epoch"]
    assert 1 <= after < EPOCHS, after
    run_snakemake("--cores", "2", "--rerun-incomplete", ROLL, WEIGHTS, *_args(killed), cwd=killed)
    resumed_log = (killed / "logs" / "train" / "em1.log").read_text()

    run_snakemake("--cores", "2", ROLL, WEIGHTS, *_args(whole), cwd=whole)
    return killed, whole, after, resumed_log, left, plan.stdout


def _same_table(a: Path, b: Path) -> None:
    assert any(TIMING.search(c) for c in read_parquet(a).columns), "a timing column is excepted, not every column"
    assert_same_table(a, b)


@pytest.mark.dag
def test_killed_rollout_rerun_equals_an_uninterrupted_run(killed_and_whole):
    killed, whole, _, _, _, _ = killed_and_whole
    _same_table(killed / ROLL, whole / ROLL)
    assert len(read_parquet(whole / ROLL)) == 16  # two test scenes, eight candidates each
    assert list(read_mcap(killed / MCAP)) == list(read_mcap(whole / MCAP))
    assert not [p for p in (killed / "results").rglob("*") if ".partial-" in p.name], "temp files removed"


@pytest.mark.dag
def test_a_killed_rollout_leaves_only_temp_files_and_the_rerun_plans_it_alone(killed_and_whole):
    _, _, _, _, left, plan = killed_and_whole
    assert not left & {"0.parquet", "0.mcap"}, f"a killed job leaves no final name: {left}"
    assert left and all(".partial-" in name for name in left), left
    stats = plan.split("Job stats:")[1] if "Job stats:" in plan else ""
    jobs = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", stats, re.M)}
    assert jobs == {"rollout": 1, "total": 1}, plan


@pytest.mark.dag
def test_killed_training_resumes_from_its_checkpoint_and_equals_an_uninterrupted_run(killed_and_whole):
    from pipeline.grasping.evaluative import dataset as DS
    from pipeline.grasping.evaluative import model_files as MF
    from pipeline.grasping.evaluative import training as TRN

    killed, whole, after, resumed_log, _, _ = killed_and_whole
    assert f"em1: resuming from {CKPT} after epoch {after}" in resumed_log, resumed_log[-2000:]
    assert f"em1 epoch {after}/{EPOCHS}" not in resumed_log and f"em1 epoch {after + 1}/{EPOCHS}" in resumed_log
    _same_table(killed / TRAIN_LOG, whole / TRAIN_LOG)
    sk, mk = MF.load_state(killed / WEIGHTS)
    sw, mw = MF.load_state(whole / WEIGHTS)
    assert sk.keys() == sw.keys() and mk == mw
    assert all(torch.equal(sk[k], sw[k]) for k in sk), "final weights differ after the resume"
    data = DS.load_grasp_data(whole / UPSTREAM[1], whole / "results/grasping/dataset/train_views.parquet", "train")
    pk, pw = TRN.predict(MF.load_model(killed / WEIGHTS), data), TRN.predict(MF.load_model(whole / WEIGHTS), data)
    np.testing.assert_array_equal(pk, pw)
    assert not (killed / CKPT).exists() and not (whole / CKPT).exists(), "the finished job removes its checkpoint"
