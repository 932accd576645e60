"""Seeds and config hashes: every random draw derives from (global seed, stage, shard...) through
`numpy.random.SeedSequence`, never from worker order, so results do not depend on `--cores` or the executor
(docs/architecture.md section 3)."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Any

import numpy as np


def config_hash(config: Mapping[str, Any] | None) -> str:
    """Stable 16-hex-digit hash of a (JSON-serialisable) config: key order does not matter."""
    if config is None:
        return ""
    blob = json.dumps(config, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _key_words(key: Any) -> list[int]:
    """A key (str, int, ...) as 32-bit words for SeedSequence; strings are hashed, not Python-hash()ed."""
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool) and key >= 0:
        return [int(key) & 0xFFFFFFFF, int(key) >> 32 & 0xFFFFFFFF]
    digest = hashlib.sha256(str(key).encode()).digest()
    return [int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4)]


def derive_seed(global_seed: int, stage: str, *shard: Any) -> int:
    """Seed for (global seed, stage, shard...): same inputs, same seed, on any machine or worker.

    >>> derive_seed(0, "prepare_shapes", "mnist") == derive_seed(0, "prepare_shapes", "mnist")
    True
    """
    words = [int(global_seed) & 0xFFFFFFFF]
    for key in (stage, *shard):
        words += _key_words(key)
    return int(np.random.SeedSequence(words).generate_state(2, np.uint32).view(np.uint64)[0] >> 1)


def rng_for(global_seed: int, stage: str, *shard: Any) -> np.random.Generator:
    """A numpy Generator seeded by `derive_seed`."""
    return np.random.default_rng(derive_seed(global_seed, stage, *shard))
