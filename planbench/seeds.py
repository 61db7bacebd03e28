"""Run seeds (0 .. 2**63-1) turned into the narrower seeds random generators take, from the whole value.

Reducing a seed modulo 2**32 made seed 2**70 replay seed 0; instead a seed that fits the generator is
used as it is (so results of small seeds never change) and a larger one is mixed by numpy's
SeedSequence, which reads every bit of it.
"""
from __future__ import annotations

INT64_MAX = 2**63 - 1  # SQLite's integers: every count and seed the harness stores fits
SEED_MAX = INT64_MAX


def generator_seed(seed: int, size: int = 2**32) -> int:
    """A seed in [0, size) for a generator that takes only that many values, derived from all of ``seed``."""
    seed = int(seed)
    if 0 <= seed < size:
        return seed
    import numpy as np  # here, not at the top: the command line reads SEED_MAX without loading numpy

    state = np.random.SeedSequence(abs(seed), spawn_key=(1,) if seed < 0 else ()).generate_state(2, np.uint64)
    return int((int(state[0]) << 64 | int(state[1])) % size)
