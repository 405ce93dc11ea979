"""The order training reads samples in: an endless, seeded, resumable stream of draws.

Training is counted in optimiser steps, not epochs, so the training loader is one endless stream
rather than a sequence of shuffled epochs. Draw ``n`` of the stream is::

    pass     = n // N                      (N samples in the split)
    index    = permutation(seed, pass)[n % N]

so the sample behind any draw is a pure function of (seed, n). Resuming after ``s`` optimiser
steps starts the stream at draw ``s * B * W`` (B: batch per process, W: processes), which is the
draw the uninterrupted run reached: the resumed run reads exactly the batches it would have. Each
item is ``(index, draw)``; the dataset seeds its augmentation from the draw, so the crops replay
too. With W processes (DDP), process ``r`` takes the ``r``-th block of B draws of every global
batch of B * W, so the processes never read the same draw.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import torch
from torch.utils.data import Sampler

# A 64-bit odd multiplier spreads (seed, counter) pairs over a generator's seed space.
SEED_MIX = 0x9E3779B97F4A7C15


def mixed_seed(seed: int, counter: int) -> int:
    """One generator seed per (seed, counter): seed * SEED_MIX + counter, folded into 63 bits."""
    return (int(seed) * SEED_MIX + int(counter)) % 2**63


class ShuffledStreamSampler(Sampler[tuple[int, int]]):
    """Endless ``(sample index, draw number)`` items; see the module docstring.

    num_samples: N, the split's size. seed: the run's seed. batch_size: B per process.
    start_step: optimiser steps already taken (the resume point). rank / world_size: this
    process's place among W data-parallel processes.
    """

    def __init__(self, num_samples: int, seed: int, batch_size: int, start_step: int = 0,
                 rank: int = 0, world_size: int = 1):
        if num_samples < 1 or batch_size < 1 or world_size < 1:
            raise ValueError(f"need num_samples ({num_samples}), batch_size ({batch_size}) and "
                             f"world_size ({world_size}) >= 1")
        if not 0 <= rank < world_size:
            raise ValueError(f"rank {rank} outside 0..{world_size - 1}")
        if start_step < 0:
            raise ValueError(f"start_step must be >= 0, got {start_step}")
        self.num_samples = int(num_samples)
        self.seed = int(seed)
        self.batch_size = int(batch_size)
        self.start_step = int(start_step)
        self.rank = int(rank)
        self.world_size = int(world_size)
        self._pass: int | None = None
        self._permutation: list[int] = []

    def permutation(self, pass_number: int) -> list[int]:
        """The sample order of one pass over the split (cached: passes are read in order)."""
        if pass_number != self._pass:
            generator = torch.Generator().manual_seed(mixed_seed(self.seed, pass_number))
            self._permutation = torch.randperm(self.num_samples, generator=generator).tolist()
            self._pass = pass_number
        return self._permutation

    def index_of(self, draw: int) -> int:
        """The sample index behind draw number ``draw``."""
        return self.permutation(draw // self.num_samples)[draw % self.num_samples]

    def __iter__(self) -> Iterator[tuple[int, int]]:
        global_batch = self.batch_size * self.world_size
        first = self.start_step * global_batch + self.rank * self.batch_size
        for block_start in itertools.count(first, global_batch):
            for draw in range(block_start, block_start + self.batch_size):
                yield self.index_of(draw), draw

