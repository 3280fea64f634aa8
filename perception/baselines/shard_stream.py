"""A seeded streaming dataset over shard files, generic over how shards load and samples prepare.

    stream = ShardStream(shards, load=load_fn, prepare=prepare_fn, seed=0, shuffle=True, repeat=True)
    loader = make_loader(stream, batch_size=8, workers=1)

Determinism as StereoPose's loader: the shard order of epoch e comes from Generator(seed, e), the
sample order inside a group of shards from Generator(seed, e, first shard, 1), each sample's
random draws from Generator(seed, e, shard, index); so a seed fixes the samples whatever the
worker count. `prepare` may return None to skip a sample (counted in `skipped`, per worker).
`load` and `prepare` must be picklable (module-level functions or partials) for worker processes.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
from torch.utils.data import IterableDataset

from perception.training.batches import collate, epochs, make_loader

Arrays = dict[str, np.ndarray]
LoadFn = Callable[[Path, int], Arrays]
PrepareFn = Callable[[Arrays, int, np.random.Generator], "dict[str, np.ndarray] | None"]
__all__ = ["ShardStream", "collate", "make_loader"]


class ShardStream(IterableDataset):
    """Streams prepared samples of `shards` [(path, samples), ...]; see the module docstring."""

    def __init__(self, shards: list[tuple[Path, int]], load: LoadFn, prepare: PrepareFn, seed: int = 0,
                 shuffle: bool = True, repeat: bool = False, start_epoch: int = 0, shards_in_memory: int = 2,
                 max_samples: int | None = None):
        super().__init__()
        if not shards:
            raise ValueError("ShardStream needs at least one shard")
        self.shards = [(Path(p), int(n)) for p, n in shards]
        self.load, self.prepare = load, prepare
        self.seed, self.shuffle, self.repeat = int(seed), shuffle, repeat
        self.start_epoch, self.shards_in_memory, self.max_samples = int(start_epoch), max(1, shards_in_memory), max_samples
        self.skipped = 0

    @property
    def samples(self) -> int:
        return sum(n for _, n in self.shards)

    def __iter__(self):
        return epochs(self._epoch, self.start_epoch, self.repeat, self.max_samples)

    def _epoch(self, epoch: int, worker: int, workers: int):
        order = list(range(len(self.shards)))
        if self.shuffle:
            order = [int(k) for k in np.random.default_rng([self.seed, epoch]).permutation(len(self.shards))]
        split_samples = len(self.shards) < workers
        mine = order if split_samples else order[worker::workers]
        for start in range(0, len(mine), self.shards_in_memory):
            group = mine[start:start + self.shards_in_memory]
            decoded = {g: self.load(*self.shards[g]) for g in group}
            items = [(g, i) for g in group for i in range(self.shards[g][1])
                     if not split_samples or i % workers == worker]
            if self.shuffle:
                perm = np.random.default_rng([self.seed, epoch, group[0], 1]).permutation(len(items))
                items = [items[k] for k in perm]
            for g, i in items:
                sample = self.prepare(decoded[g], i, np.random.default_rng([self.seed, epoch, g, i]))
                if sample is None:
                    self.skipped += 1
                    continue
                yield sample

