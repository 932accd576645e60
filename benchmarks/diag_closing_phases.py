"""How a class's grasps close and where they lose the object, phase by phase, from a finished run (docs/generative.md,
"What GM reaches, and where it fails"; the follow-up of diag_grip_contacts.py).

Per class, `--n` counted test grasps (failed ones, or successful ones with `--success`; GM's, or the random
baseline's with `--source random`) are drawn with a fixed seed; unless `--all`, only opposed ones (the thumb and
at least one finger within `--near` of the object at the grip, diag_grip_contacts.grip_distances) are kept.  Each
is re-run step by step in Python with the executor's own initial state and controls (`rollout.initial_states`,
`rollout.control_sequence`), recording per step the hand-object contacts and their normal force per digit (th, ff,
mf, rf, lf, palm; wrist and forearm contacts count only as hand contact), the object's position in the palm frame
and its height.  Rows are the executor's sensordata rows (row i: the state before step i), so the hand-object
contacts at the closing's end equal the run's `contacts_close` (printed as a check).  Per grasp: the digits touching
at the approach's end, mid-closing and the closing's end, the summed normal force then, whether the thumb was lost
during the closing (touching at some step of it, not at its end), how far the object moved relative to the palm
while closing, the time of the last hand-object contact and the object's height gain then, and a kind:

  empty_close  no hand-object contact at the closing's end
  lift_onset   in the hand at the closing's end, lost before rising 2 cm
  lift_slide   lost after rising >= 2 cm, before the lift's end
  held_short   in the hand at the lift's end, yet a failure (lost or slipped in the hold, or not lifted 90 %)
  success      in the hand at the lift's end, a success

Prints one row per class (medians over its grasps where it says so).  Each grasp takes well under a second.

    .venv/bin/python benchmarks/diag_closing_phases.py --run RUN --class ball,can [--class mug] [--n 20] [--success]
        [--all] [--source gm|random] [--near 0.005] [--seed 0] [--out phases.parquet]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import yaml  # noqa: E402

from benchmarks.diag_grip_contacts import FINGERS, grip_distances, part_geoms  # noqa: E402
from benchmarks.runs import read_stage  # noqa: E402
from pipeline.config import validate_config  # noqa: E402
from pipeline.sim import candidates as K  # noqa: E402
from pipeline.sim import hand as H  # noqa: E402
from pipeline.sim import rollout as R  # noqa: E402
from pipeline.sim import scenes as S  # noqa: E402
from pipeline.sim import sensors as SN  # noqa: E402
from pipeline.sim.catalog import object_source, physics_kwargs  # noqa: E402

PARTS = ("th", *FINGERS, "palm")
OTHER = len(PARTS)  # the hand's other collision geoms (wrist, forearm)
INSTANTS = ("app", "mid", "close")
LIFT_ONSET_M = 0.02


def trace(scene: S.Scene, w: np.ndarray, c: np.ndarray, timing: R.Timing) -> dict[str, np.ndarray]:
    """One grasp, (10, 27) waypoints and (20,) closing targets, stepped as the executor steps it.  Per row (the
    state before each step): contacts `n` and normal force `f` (nstep, 7) per PARTS + other, the object's position
    in the palm frame `rel` (nstep, 3) and its height `z` (nstep,)."""
    m = scene.model
    d = mujoco.MjData(m)
    part = np.full(m.ngeom, -1)
    part[[g for g in range(m.ngeom) if m.geom(g).name.startswith(H.PREFIX + "C_")]] = OTHER
    for p, gs in part_geoms(m)[1].items():
        part[gs] = PARTS.index(p)
    is_obj = np.zeros(m.ngeom, bool)
    is_obj[scene.object_geoms] = True
    palm, ob = m.body(SN.PALM_BODY).id, scene.object_body
    mujoco.mj_setState(m, d, R.initial_states(scene, R.settled_state(scene), w[None, 0])[0],
                       mujoco.mjtState.mjSTATE_FULLPHYSICS)  # fmt: skip
    ctrl = R.control_sequence(w[None], c[None], m.opt.timestep, timing)[0]
    nstep = len(ctrl)
    n, f = np.zeros((nstep, OTHER + 1), int), np.zeros((nstep, OTHER + 1))
    rel, z = np.zeros((nstep, 3)), np.zeros(nstep)
    f6 = np.zeros(6)
    for t in range(nstep):
        d.ctrl[:], d.mocap_pos[0], d.mocap_quat[0] = ctrl[t, H.CTRL], ctrl[t, H.POS], ctrl[t, H.QUAT]
        mujoco.mj_step(m, d)  # contacts and poses in d are now those of the state before this step
        geom = d.contact.geom
        for i in np.flatnonzero(is_obj[geom[:, 0]] != is_obj[geom[:, 1]]):
            k = part[geom[i, 1] if is_obj[geom[i, 0]] else geom[i, 0]]
            if k >= 0:
                mujoco.mj_contactForce(m, d, int(i), f6)
                n[t, k] += 1
                f[t, k] += f6[0]
        rel[t] = d.xmat[palm].reshape(3, 3).T @ (d.xpos[ob] - d.xpos[palm])
        z[t] = d.xpos[ob][2]
    return {"n": n, "f": f, "rel": rel, "z": z}


def phases(tr: dict[str, np.ndarray], steps: dict[str, int], dt: float, success: bool) -> dict:
    """The per-grasp record of a `trace` (module docstring)."""
    n, f, z = tr["n"], tr["f"], tr["z"] - tr["z"][0]
    ia, ic, il = steps["approach"], steps["close_end"], steps["lift_end"]
    at = {"app": ia, "mid": ia + steps["close"] // 2, "close": ic}
    touching = np.flatnonzero(n.sum(axis=1) > 0)
    last = int(touching.max()) if len(touching) else -1
    rec: dict = {}
    for tag, i in at.items():
        rec[f"th_{tag}"] = bool(n[i, 0] > 0)
        rec[f"fing_{tag}"] = int((n[i, 1:5] > 0).sum())
        rec[f"palm_{tag}"] = bool(n[i, 5] > 0)
        rec[f"F_{tag}"] = float(f[i].sum())
    thumb = n[ia : ic + 1, 0] > 0
    rec["th_lost_in_close"] = bool(thumb.any() and not thumb[-1])
    rec["thumb_F_max_close"] = float(f[ia : ic + 1, 0].max())
    rec["close_move_palm_mm"] = 1000 * float(np.linalg.norm(tr["rel"][ic] - tr["rel"][ia]))
    rec["t_last_contact"] = last * dt if last >= 0 else np.nan
    rec["gain_at_loss_mm"] = 1000 * float(z[last]) if last >= 0 else np.nan
    rec["gain_lift_end_mm"], rec["gain_end_mm"] = 1000 * float(z[il]), 1000 * float(z[-1])
    rec["contacts_close_trace"] = int(n[ic].sum())
    if n[ic].sum() == 0:
        rec["kind"] = "empty_close"
    elif last < il:
        rec["kind"] = "lift_onset" if z[last] < LIFT_ONSET_M else "lift_slide"
    else:
        rec["kind"] = "success" if success else "held_short"
    return rec


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    def three(x: pd.DataFrame, col: str, scale: float, fmt: str, how: str = "mean") -> str:
        return " / ".join(format(scale * getattr(x[f"{col}_{t}"], how)(), fmt) for t in INSTANTS)

    rows = {}
    for cls, x in df.groupby("class_name"):
        rows[cls] = {
            "grasps": len(x),
            "kinds": ", ".join(f"{k} {v}" for k, v in x["kind"].value_counts().items()),
            "thumb touching % (app/mid/close)": three(x, "th", 100, ".0f"),
            "fingers touching, of 4": three(x, "fing", 1, ".2f"),
            "palm touching %": three(x, "palm", 100, ".0f"),
            "contact force N, median": three(x, "F", 1, ".1f", "median"),
            "weight N, median": round(x["weight_N"].median(), 2),
            "thumb lost in closing %": round(100 * x["th_lost_in_close"].mean()),
            "moved in palm frame while closing, median mm": round(x["close_move_palm_mm"].median()),
            "last contact, median s": round(x["t_last_contact"].median(), 2),
            "gain at last contact, median mm": round(x["gain_at_loss_mm"].median()),
        }
    return pd.DataFrame.from_dict(rows, orient="index")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, required=True, help="a finished run folder (its config.yaml and results/)")
    ap.add_argument("--class", dest="classes", action="append", required=True, help="class name(s), repeatable")
    ap.add_argument("--n", type=int, default=20, help="grasps per class")
    ap.add_argument("--success", action="store_true", help="successful grasps instead of failed ones")
    ap.add_argument("--all", action="store_true", help="not only opposed grasps")
    ap.add_argument("--source", choices=("gm", "random"), default="gm", help="GM's grasps or the random baseline's")
    ap.add_argument("--near", type=float, default=0.005, help="within this of the object counts as touching, m")
    ap.add_argument("--seed", type=int, default=0, help="the sampling seed")
    ap.add_argument("--out", type=Path, default=None, help="write the per-grasp table here (Parquet)")
    args = ap.parse_args()
    classes = [c for arg in args.classes for c in arg.split(",") if c]
    cfg = yaml.safe_load((args.run / "config.yaml").read_text())
    validate_config(cfg)
    sim = cfg["sim"]
    timing = R.Timing.from_config(sim["executor"])
    base = "" if args.source == "gm" else "baseline/"
    scenes = read_stage(args.run, "scenes").set_index("scene_id", drop=False)
    cands, rolls = read_stage(args.run, base + "candidates"), read_stage(args.run, base + "rollouts")
    rolls = rolls.loc[rolls["counted"] & (rolls["success"] == args.success)]
    cols = ["scene_id", "candidate_id", "outcome", "success", "contacts_close"]
    cands = cands[cands["source"] == args.source].merge(rolls[cols], on=["scene_id", "candidate_id"])
    cands["class_name"] = scenes.loc[cands["scene_id"], "class_name"].to_numpy()
    unknown = sorted(set(classes) - set(cands["class_name"]))
    if unknown:
        raise SystemExit(f"no such grasps of {unknown}; classes with some: {sorted(set(cands['class_name']))}")
    built: dict[str, S.Scene] = {}

    def scene(sid: str) -> S.Scene:
        if sid not in built:
            row = scenes.loc[sid]
            built[sid] = S.build_scene(row.to_dict(), object_source(row, args.run), physics=physics_kwargs(sim),
                                       hand_settings=H.HandSettings.from_config(sim["physics"]))  # fmt: skip
        return built[sid]

    rows = []
    for cls in classes:
        pool = cands[cands["class_name"] == cls].sample(frac=1.0, random_state=args.seed)
        picked: list[pd.DataFrame] = []
        for lo in range(0, len(pool), 4 * args.n):  # grip distances of 4 x n at a time until n are kept
            chunk = pool.iloc[lo : lo + 4 * args.n]
            for sid, sub in chunk.groupby("scene_id", sort=False):
                dist = grip_distances(scene(sid), K.unpack(sub)[0][:, -1]).set_index(sub.index)
                near = dist[[f"d_{p}" for p in FINGERS]] < args.near
                picked.append(sub.join(dist).assign(opposed=(dist["d_th"] < args.near) & near.any(axis=1)))
            if args.all or sum(int(p["opposed"].sum()) for p in picked) >= args.n:
                break
        kept = pd.concat(picked).loc[pool.index[: lo + len(chunk)]]  # back in the sampled order
        if not args.all:
            kept = kept[kept["opposed"]]
        for idx, s in kept.iloc[: args.n].iterrows():
            sc = scene(s["scene_id"])
            dt = sc.model.opt.timestep
            w, c = K.unpack(kept.loc[[idx]])
            rec = phases(trace(sc, w[0], c[0], timing), timing.steps(dt), dt, bool(s["success"]))
            mass = float(scenes.loc[s["scene_id"], "mass_kg"])
            rows.append({**s.drop(["waypoints", "close_ctrl"]).to_dict(), "weight_N": -mass * sc.model.opt.gravity[2],
                         "friction": float(scenes.loc[s["scene_id"], "friction"]), **rec})  # fmt: skip
    df = pd.DataFrame(rows)
    if df.empty:
        raise SystemExit("no grasps kept (try --all)")
    if args.out:
        df.to_parquet(args.out)
    dt = next(iter(built.values())).model.opt.timestep
    steps = timing.steps(dt)
    kind = "successful" if args.success else "failed"
    print(f"{len(df)} {kind} counted {args.source} test grasps of {args.run}{'' if args.all else ', opposed'}; "
          f"closing ends at {steps['close_end'] * dt:g} s, lift at {steps['lift_end'] * dt:g} s; "
          f"trace = run's contacts at the closing's end: {(df['contacts_close_trace'] == df['contacts_close']).sum()}"
          f" of {len(df)}")  # fmt: skip
    print(summarise(df).to_markdown())


if __name__ == "__main__":
    main()
