"""The hybrid of thesis Section 6.3: a CNN whose first two convolutions start from a CHOP vocabulary, fine-tuned
discriminatively, against the same CNN from a random start.

Section 6.3 proposes encoding the representations a compositional hierarchy discovers "as initial weights in a DNN
with the same structure" and hypothesises that this pre-training reduces training and convergence times. The
network (`hybrid_cnn`): conv1 (2 theta channels, the layer-1 filter size) + ReLU + 2 x 2 max pool, conv2 (`channels`,
`kernel` x `kernel`) + ReLU + 2 x 2 max pool, adaptive pooling to 7 x 7 and two linear layers (the head of
`pipeline.experiments.cnn`). The encoding:

- conv1 (`layer1_kernels`): CHOP's layer-1 filters (Section 3.3.1, `pipeline.chop.features.filter_bank`) and their
  negations, flipped (conv2d correlates; the extraction convolves). After the ReLU a pair sums to |f_i * s|, the
  superposed polarised pair of 3.3.1, so channel i and i + theta carry orientation bin i.
- conv2 (`layer2_kernels`): each layer-2 part (a centre layer-1 part and peripheral layer-1 parts at the mean offsets
  mu of their modes, Sections 3.1 and 3.3.2) becomes a kernel over the conv1 channels: a unit-mass Gaussian at each
  sub-part's offset (halved by the max pool, the 3.3.6 downsampling), in both polarity channels of its orientation,
  with the mode's covariance (halved likewise) plus `bump_sigma`^2. The best `channels` parts (MDL rank) fill the
  first output channels; any channels beyond the vocabulary's parts keep their random start.
- Each CHOP kernel is then made zero-mean (a uniform input gives no response, as the layer-1 filters) and scaled to
  the L2 norm PyTorch's default initialisation gives a kernel in expectation (1/sqrt(3)), its bias zero, so the two
  starts differ in structure, not in scale. Neither MDL nor max pooling over part labels is encoded: conv2 is linear.

Both networks share the seed (hence every random weight CHOP does not replace), the optimiser (Adam), the data
order and the splits; every epoch's validation accuracy is recorded (epoch 0 = the starting weights), the test
accuracy is that of the best validation epoch's weights.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.chop import features
from pipeline.experiments.splits import stratified_subset

INITS = ("chop", "chop_layer1", "random")  # chop_layer1: conv1 from CHOP, conv2 random (which layer helps)
COLOURS = {"chop": "tab:red", "chop_layer1": "tab:orange", "random": "tab:blue"}
DEFAULT_NORM = 1.0 / np.sqrt(3.0)  # E|w| of a kernel under PyTorch's default conv init (kaiming_uniform, a=sqrt(5))

CURVES_SCHEMA = pa.schema(
    [
        ("dataset", pa.string()),
        ("init", pa.string()),
        ("seed", pa.int32()),
        ("epoch", pa.int32()),
        ("val_accuracy", pa.float64()),
        ("train_loss", pa.float64()),
        ("seconds", pa.float64()),
    ]
)
RUNS_SCHEMA = pa.schema(
    [
        ("dataset", pa.string()),
        ("init", pa.string()),
        ("seed", pa.int32()),
        ("target", pa.float64()),
        ("epochs_to_target", pa.float64()),  # NaN: never reached
        ("best_epoch", pa.int32()),
        ("best_val_accuracy", pa.float64()),
        ("test_accuracy", pa.float64()),
        ("chop_channels", pa.int32()),
        ("n_train", pa.int32()),
        ("n_val", pa.int32()),
        ("n_test", pa.int32()),
        ("train_s", pa.float64()),
    ]
)
SUMMARY_SCHEMA = pa.schema(
    [
        ("dataset", pa.string()),
        ("init", pa.string()),
        ("seeds", pa.int32()),
        ("target", pa.float64()),
        ("reached", pa.int32()),
        ("epochs_to_target_mean", pa.float64()),
        ("epochs_to_target_std", pa.float64()),
        ("test_accuracy_mean", pa.float64()),
        ("test_accuracy_std", pa.float64()),
        ("best_val_accuracy_mean", pa.float64()),
    ]
)


# ----------------------------------------------------------------------------------------------
# CHOP parts as kernels
# ----------------------------------------------------------------------------------------------
def layer1_kernels(theta: int, size: int, sigma: float) -> np.ndarray:
    """(2 theta, 1, size, size): the layer-1 filters and their negations, flipped for conv2d's correlation."""
    bank = features.filter_bank(theta, size, sigma)[:, ::-1, ::-1]
    return np.concatenate([bank, -bank])[:, None].astype(np.float32)


def part_offsets(parts: pd.DataFrame, modes: pd.DataFrame) -> list[list[tuple[int, float, float, np.ndarray]]]:
    """Each layer-2 part (rows of `parts` at layer 2, in part order) as its sub-parts: (layer-1 label, mu_x, mu_y,
    2 x 2 covariance) in layer-1 units (pixels), the centre first at the origin with zero covariance. An edge
    label without a mode row (not written by learning) falls back to the origin, as `grouping.project_parts`."""
    p = parts[parts["layer"] == 2].sort_values("part")
    m = modes[modes["layer"] == 1]
    mu = {
        (int(r.centre), int(r.node), int(r.mode)): (
            r.mu_x,
            r.mu_y,
            np.array([[r.cov_xx, r.cov_xy], [r.cov_xy, r.cov_yy]]),
        )
        for r in m.itertuples(index=False)
    }
    zero = np.zeros((2, 2))
    out = []
    for c, nl, el in zip(p["centre"], p["node_labels"], p["edge_labels"]):  # tens of parts
        subs = [(int(c), 0.0, 0.0, zero)]
        for n, e in zip(nl, el):
            mx, my, cov = mu.get((int(c), int(n), int(e)), (0.0, 0.0, zero))
            subs.append((int(n), float(mx), float(my), cov))
        out.append(subs)
    return out


def layer2_kernels(
    subparts: Sequence[Sequence[tuple[int, float, float, np.ndarray]]],
    theta: int,
    size: int,
    scale: float = 0.5,
    bump_sigma: float = 0.5,
) -> np.ndarray:
    """(parts, 2 theta, size, size) unnormalised kernels: a unit-mass Gaussian per sub-part at its offset times
    `scale` (conv1's pooling), covariance cov * scale^2 + bump_sigma^2 I, in channels label and label + theta.
    Kernel index (size // 2 + dy, size // 2 + dx) weighs the input dy rows below, dx columns right of the output
    (conv2d's correlation), so a sub-part's mass lies where the part expects it. Mass outside the kernel is lost."""
    half = size // 2
    out = np.zeros((len(subparts), 2 * theta, size, size), np.float64)
    for k, subs in enumerate(subparts):  # tens of parts x a few sub-parts
        for lab, mx, my, cov in subs:
            s = np.asarray(cov, np.float64) * scale**2 + bump_sigma**2 * np.eye(2)
            c = np.array([mx, my]) * scale
            # normalised on a grid wide enough to hold the whole bump, then cropped: mass outside the kernel is lost
            r = half + int(np.ceil(np.abs(c).max() + 4 * np.sqrt(s.diagonal().max())))
            yy, xx = np.mgrid[-r : r + 1, -r : r + 1].astype(np.float64)
            d = np.stack([xx.ravel(), yy.ravel()], 1) - c
            g = np.exp(-0.5 * np.einsum("ni,ij,nj->n", d, np.linalg.inv(s), d)).reshape(2 * r + 1, 2 * r + 1)
            g = (g / g.sum())[r - half : r + half + 1, r - half : r + half + 1]
            out[k, lab] += g
            out[k, lab + theta] += g
    return out.astype(np.float32)


def normalise(kernels: np.ndarray, zero_mean: bool = True) -> np.ndarray:
    """Each output channel's kernel zero-mean (optional) and of L2 norm `DEFAULT_NORM`."""
    k = np.asarray(kernels, np.float64)
    flat = k.reshape(len(k), int(np.prod(k.shape[1:])))  # a vocabulary without layer-2 parts gives 0 rows
    if zero_mean:
        flat = flat - flat.mean(1, keepdims=True)
    norm = np.linalg.norm(flat, axis=1, keepdims=True)
    return (flat / np.where(norm > 0, norm, 1.0) * DEFAULT_NORM).reshape(k.shape).astype(np.float32)


def chop_kernels(parts: pd.DataFrame, modes: pd.DataFrame, params: Mapping[str, Any], channels: int, kernel: int,
                 bump_sigma: float) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(conv1 weights, conv2 weights of the best min(channels, parts) layer-2 parts), normalised."""
    theta = int(params["theta"])
    w1 = normalise(layer1_kernels(theta, int(params["filter_size"]), float(params["filter_sigma"])))
    subs = part_offsets(parts, modes)[: int(channels)]
    w2 = layer2_kernels(subs, theta, int(kernel), 0.5, bump_sigma) if subs else np.zeros((0, 2 * theta, kernel, kernel))
    return w1, normalise(w2)


# ----------------------------------------------------------------------------------------------
# The network and its training
# ----------------------------------------------------------------------------------------------
def hybrid_cnn(n_classes: int, theta: int, filter_size: int, channels: int, kernel: int, hidden: int):
    """conv1 (2 theta, filter_size) / conv2 (channels, kernel), each + ReLU + 2 x 2 max pool, then the baseline's head."""
    import torch.nn as nn

    return nn.Sequential(
        nn.Conv2d(1, 2 * theta, filter_size, padding=filter_size // 2),
        nn.ReLU(),
        nn.MaxPool2d(2),
        nn.Conv2d(2 * theta, channels, kernel, padding=kernel // 2),
        nn.ReLU(),
        nn.MaxPool2d(2),
        nn.AdaptiveAvgPool2d(7),
        nn.Flatten(),
        nn.Linear(channels * 49, hidden),
        nn.ReLU(),
        nn.Linear(hidden, n_classes),
    )


def load_chop(net, w1: np.ndarray, w2: np.ndarray) -> int:
    """Copy the CHOP kernels into conv1 and the first len(w2) channels of conv2 (biases zero); returns len(w2)."""
    import torch

    conv1, conv2 = net[0], net[3]
    with torch.no_grad():
        conv1.weight.copy_(torch.from_numpy(w1))
        conv1.bias.zero_()
        n = min(len(w2), conv2.out_channels)
        conv2.weight[:n] = torch.from_numpy(w2[:n])
        conv2.bias[:n] = 0.0
    return n


def make_net(init: str, n_classes: int, chop_params: Mapping[str, Any], params: Mapping[str, Any], w1, w2, seed: int):
    """The network of one run: seeded random weights, then, for `init` "chop", the CHOP kernels loaded over conv1
    and conv2's first channels ("chop_layer1": conv1 only); returns (network, CHOP-initialised conv2 channels)."""
    import torch

    if init not in INITS:
        raise ValueError(f"unknown start {init!r} (one of {', '.join(INITS)})")
    torch.manual_seed(int(seed))  # the same random weights for both starts
    net = hybrid_cnn(n_classes, int(chop_params["theta"]), int(chop_params["filter_size"]), int(params["channels"]),
                     int(params["kernel"]), int(params["hidden"]))  # fmt: skip
    if init == "random":
        return net, 0
    return net, load_chop(net, w1, w2 if init == "chop" else w2[:0])


def train_curve(
    net,
    x_fit: np.ndarray,
    y_fit: np.ndarray,
    x_val: np.ndarray,
    y_val: np.ndarray,
    params: Mapping[str, Any],
    seed: int,
    log=None,
) -> tuple[list[tuple[int, float, float, float]], dict]:
    """Adam for `epochs` epochs (no early stop: the whole curve is the measurement); returns per-epoch rows
    (epoch, validation accuracy, mean training loss, seconds) from epoch 0 (the start) and the best epoch's state."""
    import time

    import torch

    f = torch.nn.functional
    opt = torch.optim.Adam(net.parameters(), lr=float(params["lr"]), weight_decay=float(params["weight_decay"]))
    xt, yt = torch.from_numpy(x_fit), torch.from_numpy(y_fit)
    xv, yv = torch.from_numpy(x_val), torch.from_numpy(y_val)
    gen = torch.Generator().manual_seed(int(seed) % 2**63)  # the same batches for both starts
    bs = int(params["batch_size"])

    def val_acc() -> float:
        net.eval()
        with torch.no_grad():
            return float((net(xv).argmax(1) == yv).float().mean())

    rows = [(0, val_acc(), float("nan"), 0.0)]
    best, state = rows[0][1], {k: v.detach().clone() for k, v in net.state_dict().items()}
    for epoch in range(1, int(params["epochs"]) + 1):
        t0 = time.perf_counter()
        net.train()
        perm = torch.randperm(len(xt), generator=gen)
        losses = []
        for i in range(0, len(xt), bs):
            sel = perm[i : i + bs]
            opt.zero_grad()
            loss = f.cross_entropy(net(xt[sel]), yt[sel])
            loss.backward()
            opt.step()
            losses.append(float(loss.detach()))
        acc = val_acc()
        rows.append((epoch, acc, float(np.mean(losses)), time.perf_counter() - t0))
        if log:  # a long run's curve survives in the log if it is stopped
            log(f"epoch {epoch}: validation {acc:.4f}, loss {rows[-1][2]:.4f}, {rows[-1][3]:.1f} s")
        if acc > best:
            best, state = acc, {k: v.detach().clone() for k, v in net.state_dict().items()}
    return rows, state


def epochs_to(curve: Sequence[float], target: float) -> float:
    """First epoch (index into `curve`, epoch 0 = the start) whose validation accuracy reaches `target`; NaN if none."""
    hit = np.flatnonzero(np.asarray(curve) >= target - 1e-12)
    return float(hit[0]) if len(hit) else float("nan")


def run_dataset(
    dataset: str,
    images: np.ndarray,
    labels: np.ndarray,
    split: np.ndarray,
    parts: pd.DataFrame,
    modes: pd.DataFrame,
    chop_params: Mapping[str, Any],
    params: Mapping[str, Any],
    base_seed: int = 0,
    log=None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every seed x start on one dataset: (curves rows, runs rows). The train split less a stratified validation
    share (`val_fraction`, drawn per seed) is fitted; the test split is scored once, at the best validation epoch.
    Seed s draws from `base_seed` + s (torch) and [base_seed, s] (the validation split)."""
    import time

    import torch

    torch.set_num_threads(1)  # fixed, so the floats do not depend on --cores
    classes, y = np.unique(labels, return_inverse=True)
    x = np.asarray(images, np.float32)[:, None] / 255.0
    tr, te = np.flatnonzero(split == "train"), np.flatnonzero(split == "test")
    target = float(params["target_accuracy"])
    w1, w2 = chop_kernels(parts, modes, chop_params, int(params["channels"]), int(params["kernel"]),
                          float(params["bump_sigma"]))  # fmt: skip
    curves, runs = [], []
    for seed in params["seeds"]:
        rng = np.random.default_rng([int(base_seed), int(seed)])
        val = stratified_subset(tr, y, float(params["val_fraction"]), rng)
        fit = np.setdiff1d(tr, val)
        for init in params["starts"]:
            net, n_chop = make_net(init, len(classes), chop_params, params, w1, w2, int(base_seed) + int(seed))
            t0 = time.perf_counter()
            rows, state = train_curve(net, x[fit], y[fit], x[val], y[val], params, int(base_seed) + int(seed), log)
            train_s = time.perf_counter() - t0
            net.load_state_dict(state)
            net.eval()
            with torch.no_grad():
                xe = torch.from_numpy(x[te])
                pred = torch.cat([net(xe[i : i + 1024]).argmax(1) for i in range(0, len(xe), 1024)]).numpy()
            test = float(np.mean(pred == y[te]))
            acc = [r[1] for r in rows]
            best = int(np.argmax(acc))
            curves += [(dataset, init, int(seed), *r) for r in rows]
            runs.append((dataset, init, int(seed), target, epochs_to(acc, target), best, acc[best], test, n_chop,
                         len(fit), len(val), len(te), train_s))  # fmt: skip
            if log:
                log(f"{dataset} seed {seed} {init}: test {test:.4f}, best val {acc[best]:.4f} at epoch {best}, "
                    f"target {target} at epoch {runs[-1][4]}, {train_s:.1f} s")  # fmt: skip
    return pd.DataFrame(curves, columns=CURVES_SCHEMA.names), pd.DataFrame(runs, columns=RUNS_SCHEMA.names)


# ----------------------------------------------------------------------------------------------
# Tables and the figure
# ----------------------------------------------------------------------------------------------
def summarise(runs: pd.DataFrame) -> pd.DataFrame:
    """Per (dataset, start): epochs to the target over the seeds that reached it, test accuracy mean and sd (ddof 1)."""

    def sd(a) -> float:
        a = np.asarray(a, np.float64)
        a = a[np.isfinite(a)]
        return float(np.std(a, ddof=1)) if len(a) > 1 else np.nan  # one seed: no spread

    g = runs.groupby(["dataset", "init"], sort=False)
    return g.agg(
        seeds=("seed", "nunique"),
        target=("target", "first"),
        reached=("epochs_to_target", lambda a: int(np.isfinite(a).sum())),
        epochs_to_target_mean=("epochs_to_target", lambda a: float(np.nanmean(a)) if np.isfinite(a).any() else np.nan),
        epochs_to_target_std=("epochs_to_target", sd),
        test_accuracy_mean=("test_accuracy", "mean"),
        test_accuracy_std=("test_accuracy", sd),
        best_val_accuracy_mean=("best_val_accuracy", "mean"),
    ).reset_index()


def markdown(summary: pd.DataFrame, epochs: int) -> str:
    lines = [
        "### CHOP-initialised vs randomly initialised CNN (thesis 6.3)",
        "",
        f"Same network, optimiser, data order and splits; {epochs} epochs; test accuracy at the best validation epoch.",
        "",
        "| dataset | start | seeds | target val. acc. | reached | epochs to target | test accuracy % |",
        "|:---|:---|---:|---:|---:|:---|:---|",
    ]

    def pm(sd: float, scale: float, digits: int) -> str:  # one seed: no spread
        return "" if np.isnan(sd) else f" ± {scale * sd:.{digits}f}"

    for r in summary.itertuples(index=False):
        ep = "-" if not r.reached else f"{r.epochs_to_target_mean:.1f}{pm(r.epochs_to_target_std, 1, 1)}"
        lines.append(f"| {r.dataset} | {r.init} | {r.seeds} | {100 * r.target:.0f} % | {r.reached}/{r.seeds} | {ep} | "
                     f"{100 * r.test_accuracy_mean:.2f}{pm(r.test_accuracy_std, 100, 2)} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def figure(curves: pd.DataFrame, runs: pd.DataFrame):
    """Validation accuracy per epoch, one panel per dataset: each seed thin, the mean thick, the target dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    datasets = list(dict.fromkeys(curves["dataset"]))
    fig, axes = plt.subplots(1, max(1, len(datasets)), figsize=(5 * max(1, len(datasets)), 3.6), squeeze=False)
    for ax, ds in zip(axes[0], datasets):
        for init in [i for i in INITS if i in set(curves.init)]:
            sub, colour = curves[(curves.dataset == ds) & (curves.init == init)], COLOURS[init]
            for _, s in sub.groupby("seed"):
                ax.plot(s.epoch, 100 * s.val_accuracy, color=colour, alpha=0.3, lw=0.8)
            m = sub.groupby("epoch").val_accuracy.mean()
            ax.plot(m.index, 100 * m.values, color=colour, lw=2, label=f"{init} init")
        ax.axhline(100 * runs[runs.dataset == ds].target.iloc[0], color="k", ls="--", lw=0.8, label="target")
        ax.set(title=ds, xlabel="epoch (0 = start)", ylabel="validation accuracy %")
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.legend(fontsize=8)
    fig.suptitle("Section 6.3 hybrid: CHOP-initialised vs random CNN", fontsize=10)
    fig.tight_layout()
    return fig
