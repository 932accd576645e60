"""Logs and the bridge from a Snakemake script to the pipeline: each rule logs to its own `log:` file; `progress`
reports long loops there at a bounded rate; `Stage` is what a `workflow/scripts/*.py` adapter needs."""

from __future__ import annotations

import logging
import os
import signal
import sys
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from pipeline.core.atomic import remove_partials
from pipeline.core.formats import write_parquet
from pipeline.core.seeds import derive_seed, rng_for


# ----------------------------------------------------------------------------------------------
# Logging
# ----------------------------------------------------------------------------------------------
def stage_logger(log_path: str | os.PathLike | None, name: str = "pipeline") -> logging.Logger:
    """A logger writing to the rule's `log:` file (and stderr), one timestamped line per record."""
    logger = logging.getLogger(name)
    logger.setLevel(logging.INFO)
    logger.handlers.clear()
    logger.propagate = False
    fmt = logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s", "%H:%M:%S")
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if log_path:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_path, mode="w"))
    for handler in handlers:
        handler.setFormatter(fmt)
        logger.addHandler(handler)
    return logger


def progress(
    items: Iterable[Any], logger: logging.Logger, desc: str, total: int | None = None, every_s: float = 5.0
) -> Iterator[Any]:
    """Yield from `items`, logging `desc: i/total (rate/s, eta)` at most every `every_s` seconds."""
    if total is None and hasattr(items, "__len__"):
        total = len(items)  # type: ignore[arg-type]
    start = last = time.monotonic()
    i = 0
    for i, item in enumerate(items, 1):
        yield item
        now = time.monotonic()
        if now - last >= every_s:
            last = now
            rate = i / max(now - start, 1e-9)
            eta = f", eta {(total - i) / rate:.0f}s" if total else ""
            logger.info("%s: %d/%s (%.1f/s%s)", desc, i, total if total else "?", rate, eta)
    logger.info("%s: done, %d in %.1fs", desc, i, time.monotonic() - start)


# ----------------------------------------------------------------------------------------------
# The bridge from a Snakemake script to the pipeline
# ----------------------------------------------------------------------------------------------
class Stage:
    """What a `workflow/scripts/*.py` adapter needs from its `snakemake` object, in one place.

    stage = Stage(snakemake, "prepare_shapes", snakemake.wildcards.dataset)
    stage.log.info(...); rng = stage.rng(); stage.write_parquet(df, path, schema)
    """

    def __init__(self, smk: Any, name: str, *shard: Any):
        self.smk = smk
        self.name = name
        self.shard = shard
        self.config: dict[str, Any] = dict(smk.config)
        self.seed = derive_seed(int(self.config.get("seed", 0)), name, *shard)
        for out in list(getattr(smk, "output", []) or []):
            remove_partials(out)  # what a killed earlier run of this job left beside its outputs
        log_files = list(getattr(smk, "log", []) or [])
        self.log = stage_logger(log_files[0] if log_files else None, name)
        threads = int(getattr(smk, "threads", 1) or 1)
        self.threads = threads
        os.environ.setdefault("OMP_NUM_THREADS", str(threads))
        self.log.info("stage %s %s: seed %d, %d thread(s)", name, "/".join(map(str, shard)), self.seed, threads)
        sys.excepthook = self._log_uncaught  # a failing script leaves its traceback in the rule's log
        # Snakemake stops jobs with SIGTERM: exit through Python so `atomic_path` removes its temp files.
        signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))

    def _log_uncaught(self, exc_type, exc, tb) -> None:
        self.log.error("%s failed", self.name, exc_info=(exc_type, exc, tb))

    def rng(self, *sub: Any) -> np.random.Generator:
        return rng_for(int(self.config.get("seed", 0)), self.name, *self.shard, *sub)

    def write_parquet(self, data: Any, path: str | os.PathLike, schema: pa.Schema | None = None, **meta: Any) -> Path:
        out = write_parquet(data, path, schema, config=self.config, seed=self.seed, metadata=meta or None)
        self.log.info("wrote %s", path)
        return out
