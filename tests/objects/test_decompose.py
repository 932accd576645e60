"""Convex decomposition and the MuJoCo model contract (pipeline/objects/decompose.py, docs/objects.md)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import trimesh
import yaml

from pipeline.objects import classes as OC
from pipeline.objects import decompose as DEC
from pipeline.objects import objectset as OS
from pipeline.objects import recipes as REC

COARSE = {"threshold": 0.3, "mcts_iterations": 20, "mcts_max_depth": 2, "mcts_nodes": 8, "resolution": 500}


def _smoke_objects(root):
    from snakemake.utils import update_config

    from pipeline.config import validate_config

    config = yaml.safe_load(open(root / "config.yaml"))
    update_config(config, yaml.safe_load(open(root / "profiles" / "smoke.yaml")))
    validate_config(config)
    o = config["objects"]
    return OS.make_objects(o["counts"], o["test_fraction"], config["seed"], o["max_extent"]), o["coacd"]


@pytest.fixture(scope="module")
def smoke_assets(tmp_path_factory, root):
    """Every object of the smoke profile, decomposed with the smoke profile's CoACD settings."""
    out = tmp_path_factory.mktemp("objects")
    objs, coacd = _smoke_objects(root)
    assets = {}
    for row in objs.catalog.itertuples():
        dec = DEC.convex_decomposition(objs.meshes[row.object_id], coacd)
        stats = DEC.write_asset(row.object_id, row.class_name, dec, out / row.object_id)
        assets[row.object_id] = (out / row.object_id / "model.xml", stats, objs.meshes[row.object_id], row)
    return assets


def test_smoke_models_follow_the_contract(smoke_assets):
    for oid, (path, stats, mesh, row) in smoke_assets.items():
        model = mujoco.MjModel.from_xml_path(str(path))
        assert model.nbody == 2 and mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, 1) == "object"
        assert model.njnt == 1 and mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, 0) == "object_free"
        assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
        assert model.ngeom == stats["n_parts"] >= 1 and all(model.geom_type == mujoco.mjtGeom.mjGEOM_MESH)
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_MESH, k) for k in range(model.nmesh)]
        assert all(n.startswith(f"{oid}_part_") for n in names)
        assert model.body_mass[1] == pytest.approx(DEC.reference_mass_kg(row.class_name), rel=1e-4)
        assert np.all(model.body_inertia[1] > 0)
        # the parts cover the mesh: their hulls hold at least its volume, the frame is the mesh's
        assert stats["parts_volume"] >= 0.95 * mesh.volume
        lo = min(trimesh.load(path.parent / f"convex/part_{k:03d}.obj").bounds[0, 2] for k in range(model.nmesh))
        assert lo == pytest.approx(0.0, abs=2e-3)


def test_smoke_objects_come_to_rest_on_a_table(smoke_assets):
    """Acceptance: each asset, dropped on a table, comes to rest without exploding."""
    for oid, (path, _stats, _mesh, _row) in smoke_assets.items():
        r = DEC.drop_test(path, height=0.03, seconds=3.0)
        assert r["exploded"] == 0.0, (oid, r)
        assert r["final_speed"] < 0.02 and r["final_angular_speed"] < 0.5, (oid, r)
        assert r["displacement"] < 0.3 and -0.005 < r["final_z"] < 0.2, (oid, r)


def test_object_spec_attaches_into_a_scene(smoke_assets, tmp_path):
    path = next(iter(smoke_assets.values()))[0]
    scene = mujoco.MjSpec()
    scene.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.01])
    frame = scene.worldbody.add_frame(pos=[0, 0, 0.1])
    frame.attach_body(DEC.object_spec(path).body("object"), "obj_", "")
    model = scene.compile()
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "obj_object") >= 0


def test_mug_splits_into_several_parts():
    mesh, _ = REC.generate("mug", 0, 11)
    dec = DEC.convex_decomposition(mesh, COARSE)
    assert 2 <= len(dec.parts) <= 40 and dec.seconds > 0
    assert all(p.is_convex and p.volume > 0 for p in dec.parts)


def test_mjcf_text_masses_split_by_volume():
    text = DEC.mjcf("x_00", ["convex/part_000.obj", "convex/part_001.obj"], [1.0, 3.0], 0.2)
    assert 'mass="0.05"' in text and 'mass="0.15"' in text and '<freejoint name="object_free"/>' in text


@pytest.mark.slow
@pytest.mark.parametrize("cls", OC.CLASSES)
def test_every_class_decomposes_and_rests(cls, tmp_path):
    mesh, _ = REC.generate(cls, 0, 3)
    dec = DEC.convex_decomposition(mesh, COARSE)
    DEC.write_asset(f"{cls}_00", cls, dec, tmp_path)
    r = DEC.drop_test(tmp_path / "model.xml", seconds=3.0)
    assert r["exploded"] == 0.0 and r["final_speed"] < 0.02, r
