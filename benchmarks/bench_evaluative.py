"""Training throughput of the evaluative networks EM1/EM2 (thesis 5.3) on this CPU, and the data-loader
check: the real training loop (`training.train` reading a GraspData) against an in-memory loop over the same
batches, materialised beforehand (same network, same batches, same maths; goal: ratio >= 0.9).

Per profile (width w, input side s) it reports, on synthetic views and grasps (random weights; speed only):
- cache views/s: the frozen layers (EM1 conv1_1-conv4_3 + pools, EM2 conv1-conv4_x) once per view, no gradients;
- train img/s: image-grasp pairs per second of one training epoch over the cached features (`train`);
- in-memory img/s and the loader ratio (train / in-memory), by wall time and by the process's CPU time (the one
  to read on a shared machine, run with --threads 1), and by parts: a batch's network CPU time against the CPU time
  of the loader's own gathers (np.unique of the batch's views, cached-feature and grasp/label/weight gathers),
  the most robust of the three when other jobs share the cores;
- scratch img/s: init `scratch` (nothing frozen, nothing cached; every layer trains), at the smaller profiles.

    .venv/bin/python benchmarks/bench_evaluative.py [--profiles 0.125x64 0.25x112 1x224] [--views 64] [--grasps-per-view 5]
                                                    [--batch 32] [--threads 2] [--full-views 8] [--no-scratch] [--repeats 3]
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

from pipeline.grasping.evaluative.networks import ModelSpec, network  # noqa: E402
from pipeline.grasping.evaluative.preprocessing import stem_features
from pipeline.grasping.evaluative.training import TrainConfig, epoch_order, train
from tests.helpers.grasp_data import synthetic_grasp_data


def in_memory_rate(model, data, cache: torch.Tensor, cfg: TrainConfig) -> float:
    """The same epoch as `train` with every batch's tensors built beforehand: the loop without the loader."""
    vi = np.asarray(data.view_index)
    batches = []
    for i in range(0, len(data), cfg.batch_size):
        idx = epoch_order(cfg.seed, 1, len(data))[i : i + cfg.batch_size]
        uniq, inv = np.unique(vi[idx], return_inverse=True)
        batches.append(
            (
                cache[torch.as_tensor(uniq)].clone(),
                torch.as_tensor(data.grasp[idx]),
                torch.as_tensor(data.label[idx]),
                torch.as_tensor(data.weight[idx]),
                torch.as_tensor(inv),
            )
        )
    opt = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=cfg.lr)
    model.train()
    t0, c0 = time.monotonic(), time.process_time()
    for feats, g, y, w, inv in batches:
        opt.zero_grad(set_to_none=True)
        logits = model.head(feats, g, inv)
        loss = (F.cross_entropy(logits, y, reduction="none") * w).sum() / w.sum()
        loss.backward()
        opt.step()
    return len(data) / (time.monotonic() - t0), len(data) / (time.process_time() - c0)


def loader_seconds_per_batch(data, cache: torch.Tensor, cfg: TrainConfig, repeats: int = 20) -> float:
    """CPU seconds per batch of the loader alone: the gathers `train`'s step does before the network runs."""
    vi = np.asarray(data.view_index)
    grasp, label = torch.as_tensor(data.grasp), torch.as_tensor(data.label)
    weight = torch.as_tensor(data.weight)
    order = epoch_order(cfg.seed, 1, len(data))
    n = 0
    c0 = time.process_time()
    for _ in range(repeats):
        for i in range(0, len(data), cfg.batch_size):
            idx = order[i : i + cfg.batch_size]
            uniq, inv = np.unique(vi[idx], return_inverse=True)
            it = torch.as_tensor(idx)
            _ = (cache[torch.as_tensor(uniq)], grasp[it], label[it], weight[it], torch.as_tensor(inv))
            n += 1
    return (time.process_time() - c0) / n


class EpochCPU(logging.Handler):
    """CPU seconds of `train`'s epochs: from its last message before an epoch to that epoch's callback.

    CPU time is what the loader comparison needs on a shared machine: other jobs stretch wall time, not the
    process's own CPU time (with one thread; more threads add their spin-waits to both loops alike).
    """

    def __init__(self) -> None:
        super().__init__()
        self.start = 0.0
        self.seconds: list[float] = []

    def emit(self, record: logging.LogRecord) -> None:
        msg = record.getMessage()
        if msg.startswith(("train ", "frozen features")):  # the last lines before epoch 1 starts
            self.start = time.process_time()

    def callback(self, row: dict) -> None:
        self.seconds.append(time.process_time() - self.start)


def run(
    name: str, width: float, size: int, n_views: int, gpv: int, batch: int, threads: int, scratch: bool, repeats: int
) -> dict:
    data = synthetic_grasp_data(n_views=n_views, grasps_per_view=gpv, size=size, seed=0)
    cfg = TrainConfig(epochs=1, batch_size=batch, threads=threads, patience=0)
    spec = ModelSpec(name, width, size, "imagenet")
    torch.set_num_threads(threads)
    model = network(spec)  # random weights, frozen like a loaded backbone: speed only
    t0 = time.monotonic()
    cache = stem_features(model, data.images, torch.device("cpu"), 16)
    cache_rate = n_views / (time.monotonic() - t0)
    # alternate in-memory and real epochs from the same start weights; best of `repeats` each (robust to the
    # other jobs of a shared machine, which only ever slow a run down)
    state0 = {k: v.clone() for k, v in model.state_dict().items()}
    mem = real = mem_cpu = real_cpu = 0.0
    clock = EpochCPU()
    log = logging.getLogger("bench_evaluative.train")
    log.handlers[:] = [clock]
    log.propagate = False
    log.setLevel(logging.INFO)
    for _ in range(repeats):
        model.load_state_dict(state0)
        wall, cpu = in_memory_rate(model, data, cache, cfg)
        mem, mem_cpu = max(mem, wall), max(mem_cpu, cpu)
        model.load_state_dict(state0)
        _, m = train(model, data, None, cfg, logger=log, callback=clock.callback)
        real = max(real, float(m["images_per_s"].iloc[0]))
        real_cpu = max(real_cpu, len(data) / clock.seconds[-1])
    row = {"net": name, "w": width, "s": size, "cache views/s": cache_rate, "train img/s": real}
    row |= {"in-memory img/s": mem, "ratio (wall)": real / mem, "ratio (cpu)": real_cpu / mem_cpu}
    # the same question by parts, robust to a busy machine: a batch's network time against its loader time
    step = cfg.batch_size / mem_cpu
    row["ratio (parts)"] = step / (step + loader_seconds_per_batch(data, cache, cfg))
    row["scratch img/s"] = float("nan")
    if scratch:
        sm = network(ModelSpec(name, width, size, "scratch"))
        _, ms = train(sm, data, None, cfg)
        row["scratch img/s"] = float(ms["images_per_s"].iloc[0])
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--profiles", nargs="+", default=["0.125x64", "0.25x112", "1x224"], help="WIDTHxSIZE")
    ap.add_argument("--views", type=int, default=64, help="views at the smaller profiles")
    ap.add_argument("--full-views", type=int, default=8, help="views at width 1 (slow)")
    ap.add_argument("--grasps-per-view", type=int, default=5, help="a scene: 20 views, up to 100 grasps")
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--no-scratch", action="store_true")
    ap.add_argument("--repeats", type=int, default=3, help="best of this many epochs (1 at width 1)")
    args = ap.parse_args()
    logging.getLogger("pipeline.grasping.evaluative.training").setLevel(logging.WARNING)
    rows = []
    for prof in args.profiles:
        w, s = prof.split("x")
        width, size = float(w), int(s)
        views = args.full_views if width >= 1 else args.views
        for name in ("em1", "em2"):
            row = run(
                name,
                width,
                size,
                views,
                args.grasps_per_view,
                args.batch,
                args.threads,
                scratch=not args.no_scratch and width < 1,
                repeats=args.repeats if width < 1 else 1,
            )
            rows.append(row)
            print(
                " | ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()), flush=True
            )
    cols = list(rows[0])
    print("\n| " + " | ".join(cols) + " |\n|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c]) for c in cols) + " |")
    # full-size rows run one short epoch (slow); the loader check is the smaller profiles' best-of-repeats
    small = [r for r in rows if r["w"] < 1] or rows
    ratio, parts = min(r["ratio (cpu)"] for r in small), min(r["ratio (parts)"] for r in small)
    print(
        f"\nfigure of merit: loader ratio (cpu time) min {ratio:.2f}, by parts {parts:.3f} (goal >= 0.9); "
        f"threads {args.threads}; "
        f"{args.grasps_per_view} grasps per view, batch {args.batch}"
    )


if __name__ == "__main__":
    main()
