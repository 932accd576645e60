"""Where GM's fingers are at the grip, class by class, on the test scenes of a finished run (docs/generative.md,
"What GM reaches, and where it fails"; thesis Table 5.2).

For every counted GM test grasp: the settled scene (the run's own scene row and object model), the hand posed at
its grip, the last of the 10 waypoints (wrist pose and finger targets, before the squeeze), and the distance of
each finger's and the palm's collision geoms to the object's convex parts (`mujoco.mj_geomDistance`, negative inside,
capped at 5 cm). No physics runs, so a run's whole test split takes seconds. Per class: grasps, success (from the
run's rollouts), the share with the thumb within `--near` of the object, the mean number of the four fingers
within it, "opposed" (the thumb and at least one finger within it), success with and without opposition, and the
median distance of the nearest digit (thumb included) and of the thumb. The finger targets lie past where a closing
stops, so a digit the closing presses on the object sits a few mm inside it; a grasp whose digits are nowhere near
the object at its grip closes on air.

    .venv/bin/python benchmarks/diag_grip_contacts.py --run RUN [--near 0.005] [--out grip.parquet]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import yaml  # noqa: E402

from benchmarks.runs import read_stage  # noqa: E402
from pipeline.config import validate_config  # noqa: E402
from pipeline.sim import candidates as K  # noqa: E402
from pipeline.sim import hand as H  # noqa: E402
from pipeline.sim import rollout as R  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402
from pipeline.sim.catalog import object_source, physics_kwargs  # noqa: E402

FINGERS = ("ff", "mf", "rf", "lf")
CAP_M = 0.05


def part_geoms(m: mujoco.MjModel) -> tuple[list[int], dict[str, list[int]]]:
    """The object's convex parts, and the hand's collision geoms by part (th, ff, mf, rf, lf, palm)."""
    obj = [g for g in range(m.ngeom) if "object_part" in m.geom(g).name]
    hand: dict[str, list[int]] = {}
    for g in range(m.ngeom):
        if not m.geom(g).name.startswith(H.PREFIX + "C_"):
            continue
        body = m.body(m.geom_bodyid[g]).name.removeprefix(H.PREFIX)
        part = next((p for p in ("th", *FINGERS, "palm") if body.startswith(p)), None)
        if part:
            hand.setdefault(part, []).append(g)
    return obj, hand


def grip_distances(scene: S.Scene, grips: np.ndarray) -> pd.DataFrame:
    """(n, 27) grip waypoints -> per grasp, each hand part's least distance to the object, m. The hand is posed as
    the executor poses a grasp's first waypoint (`rollout.initial_states`), here at its grip."""
    m = scene.model
    d = mujoco.MjData(m)
    obj, hand = part_geoms(m)
    states = R.initial_states(scene, R.settled_state(scene), grips)
    fromto = np.zeros(6)
    rows = []
    for state in states:
        mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_kinematics(m, d)
        rows.append({f"d_{p}": min(mujoco.mj_geomDistance(m, d, g, o, CAP_M, fromto) for g in gs for o in obj)
                     for p, gs in hand.items()})  # fmt: skip
    return pd.DataFrame(rows)


def summarise(df: pd.DataFrame, near: float) -> pd.DataFrame:
    fingers = [f"d_{f}" for f in FINGERS]
    df = df.assign(thumb_near=df["d_th"] < near, fingers_near=(df[fingers] < near).sum(axis=1))
    df["opposed"] = df["thumb_near"] & (df["fingers_near"] >= 1)
    df["nearest_digit_mm"] = 1000 * df[fingers + ["d_th"]].min(axis=1)
    g = df.groupby("class_name")
    return pd.DataFrame({
        "grasps": g.size(),
        "success %": 100 * g["success"].mean(),
        "thumb near %": 100 * g["thumb_near"].mean(),
        "fingers near (of 4)": g["fingers_near"].mean(),
        "opposed %": 100 * g["opposed"].mean(),
        "success if opposed %": g.apply(lambda x: 100 * x.loc[x["opposed"], "success"].mean()),
        "success if not %": g.apply(lambda x: 100 * x.loc[~x["opposed"], "success"].mean()),
        "nearest digit, median mm": g["nearest_digit_mm"].median(),
        "thumb, median mm": g.apply(lambda x: 1000 * x["d_th"].median()),
    }).round(1)  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, required=True, help="a finished run folder (its config.yaml and results/)")
    ap.add_argument("--near", type=float, default=0.005, help="within this of the object counts as touching, m")
    ap.add_argument("--out", type=Path, default=None, help="write the per-grasp distances here (Parquet)")
    args = ap.parse_args()
    cfg = yaml.safe_load((args.run / "config.yaml").read_text())
    validate_config(cfg)
    sim = cfg["sim"]
    scenes, cands = read_stage(args.run, "scenes"), read_stage(args.run, "candidates")
    rolls = read_stage(args.run, "rollouts")
    rolls = rolls.loc[rolls["counted"], ["scene_id", "candidate_id", "success", "contacts_close"]]
    cands = cands[cands["source"] == "gm"].merge(rolls, on=["scene_id", "candidate_id"])
    parts = []
    for _, row in scenes.iterrows():
        sub = cands[cands["scene_id"] == row["scene_id"]]
        if sub.empty:
            continue
        scene = S.build_scene(row.to_dict(), object_source(row, args.run), physics=physics_kwargs(sim),
                              hand_settings=H.HandSettings.from_config(sim["physics"]))  # fmt: skip
        w, _ = K.unpack(sub)
        dist = grip_distances(scene, w[:, -1])
        keep = sub[["scene_id", "candidate_id", "grasp_type", "success", "contacts_close"]].reset_index(drop=True)
        parts.append(pd.concat([keep.assign(class_name=row["class_name"]), dist], axis=1))
    df = pd.concat(parts, ignore_index=True)
    if args.out:
        df.to_parquet(args.out)
    print(f"Counted GM test grasps of {args.run}, the hand at its grip; near = within {1000 * args.near:g} mm")
    print(summarise(df, args.near).to_markdown())


if __name__ == "__main__":
    main()
