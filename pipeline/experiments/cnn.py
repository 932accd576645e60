"""The small CNN baseline of the shape classification comparison (thesis Section 3.5, Chapter 6).

The "deep network" side of Chapter 6's comparison: a few 3 x 3 convolution + ReLU + 2 x 2 max-pool stages, adaptive
pooling to 7 x 7 and two linear layers, trained from scratch on CPU (seeded; Adam, cross-entropy), with early
stopping on a stratified validation split carved from the training images. `pipeline.experiments.classification`
runs it as the `cnn` method on the same splits as the other methods.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pipeline.experiments.splits import stratified_subset


def _cnn(n_classes: int, channels: Sequence[int], hidden: int):
    import torch.nn as nn

    layers: list[nn.Module] = []
    c_in = 1
    for c in channels:
        layers += [nn.Conv2d(c_in, c, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2)]
        c_in = c
    # adaptive pooling so any image size works; 28x28 after two 2x pools is already 7x7
    layers += [
        nn.AdaptiveAvgPool2d(7),
        nn.Flatten(),
        nn.Linear(c_in * 49, hidden),
        nn.ReLU(),
        nn.Linear(hidden, n_classes),
    ]
    return nn.Sequential(*layers)


def cnn_train(x_train: np.ndarray, y_train: np.ndarray, params: Mapping[str, Any], seed: int, threads: int = 1):
    """Train the small CNN on CPU (seeded; Adam, cross-entropy); returns (network, class of each output).

    With `val_fraction` > 0 a stratified validation split is carved from the training images and training stops
    when its accuracy has not improved for `patience` epochs (at most `epochs`); the best epoch's weights are kept
    (early stopping, so the baseline is trained to convergence rather than for a fixed count). `threads` is fixed by
    the caller, not by the scheduler: float reductions differ with the thread count, and the result must not
    depend on `--cores`."""
    import torch

    torch.set_num_threads(max(1, int(threads)))
    torch.manual_seed(int(seed) % 2**63)
    classes, y_idx = np.unique(y_train, return_inverse=True)
    net = _cnn(len(classes), params["channels"], int(params["hidden"]))
    opt = torch.optim.Adam(net.parameters(), lr=float(params["lr"]), weight_decay=float(params["weight_decay"]))
    x_all = torch.from_numpy(np.asarray(x_train, dtype=np.float32)[:, None] / 255.0)
    y_all = torch.from_numpy(y_idx.astype(np.int64))
    val_fraction = float(params.get("val_fraction", 0.0))
    rng = np.random.default_rng([int(seed) % 2**32, 1])
    val = (
        stratified_subset(np.arange(len(y_idx)), y_idx, val_fraction, rng)
        if val_fraction > 0 and len(y_idx) >= 2 * len(classes)
        else np.zeros(0, np.int64)
    )
    fit = np.setdiff1d(np.arange(len(y_idx)), val)
    xt, yt = x_all[fit], y_all[fit]
    gen = torch.Generator().manual_seed(int(seed) % 2**63)
    bs = int(params["batch_size"])
    patience = int(params.get("patience", 0))
    best, best_state, since = -1.0, None, 0
    for _ in range(int(params["epochs"])):
        net.train()
        perm = torch.randperm(len(xt), generator=gen)
        for i in range(0, len(xt), bs):
            sel = perm[i : i + bs]
            opt.zero_grad()
            loss = torch.nn.functional.cross_entropy(net(xt[sel]), yt[sel])
            loss.backward()
            opt.step()
        if len(val):
            net.eval()
            with torch.no_grad():
                acc = float((net(x_all[val]).argmax(1) == y_all[val]).float().mean())
            if acc > best:
                best, since = acc, 0
                best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
            else:
                since += 1
                if patience and since >= patience:
                    break
    if best_state is not None:
        net.load_state_dict(best_state)
    net.eval()
    return net, classes


def cnn_predict(net, classes: np.ndarray, x_test: np.ndarray) -> np.ndarray:
    """Labels of the test images from a `cnn_train` network (batches of 1024)."""
    import torch

    net.eval()
    with torch.no_grad():
        xe = torch.from_numpy(np.asarray(x_test, dtype=np.float32)[:, None] / 255.0)
        pred = torch.cat([net(xe[i : i + 1024]).argmax(1) for i in range(0, len(xe), 1024)]).numpy()
    return classes[pred]


def cnn_fit_predict(
    x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, params: Mapping[str, Any], seed: int, threads: int = 1
) -> np.ndarray:
    """Train the small CNN (`cnn_train`) and predict the test images' labels."""
    net, classes = cnn_train(x_train, y_train, params, seed, threads)
    return cnn_predict(net, classes, x_test)
