"""Batches for training and validation: collation, loaders, device copies, validation means.

    loader = make_loader(stream, batch_size=16, workers=1)      # stream: any IterableDataset of sample dicts

`open_stream(root, **options)` opens a model's sample stream; options are seed, shuffle, augment,
repeat, start_epoch and max_samples (each model's stream takes them all); `perception.training.streams`
builds the loop's batches and validation from it.
"""
from __future__ import annotations

from typing import Callable, Iterable, Iterator

import numpy as np
import torch
from torch import nn
from torch.utils.data import DataLoader, IterableDataset, get_worker_info

Batch = dict[str, torch.Tensor]
LossFn = Callable[[nn.Module, Batch], dict[str, torch.Tensor]]
OpenStream = Callable[..., IterableDataset]


def epochs(epoch_samples: Callable[[int, int, int], Iterable[dict]], start_epoch: int, repeat: bool,
           max_samples: int | None) -> Iterator[dict]:
    """The samples of a stream, epoch after epoch: `epoch_samples(epoch, worker, workers)` gives one
    epoch's samples for this DataLoader worker; stops after one epoch unless `repeat`, and after
    `max_samples` samples (per worker). RuntimeError when a repeating stream's epoch is empty."""
    info = get_worker_info()
    worker, workers = (info.id, info.num_workers) if info is not None else (0, 1)
    epoch, produced = start_epoch, 0
    while True:
        yielded_any = False
        for sample in epoch_samples(epoch, worker, workers):
            yielded_any = True
            yield sample
            produced += 1
            if max_samples is not None and produced >= max_samples:
                return
        if not repeat:
            return
        if not yielded_any:
            raise RuntimeError(f"epoch {epoch} gave no usable sample; check the data and the filters")
        epoch += 1


def collate(samples: list[dict[str, np.ndarray]]) -> Batch:
    """Stack samples into a batch: arrays gain a leading B axis; scalars become (B,) tensors."""
    if not samples:
        raise ValueError("cannot collate an empty list of samples")
    return {key: torch.from_numpy(np.stack([np.asarray(s[key]) for s in samples])) for key in samples[0]}


def make_loader(dataset: IterableDataset, batch_size: int, workers: int = 0, seed: int = 0) -> DataLoader:
    """A DataLoader over a sample stream with `collate` (last partial batch kept). Its worker seeds
    come from a generator of its own seeded with `seed`: starting it draws nothing from torch's
    global RNG, so training that resumes mid-run sees the same random numbers as one that did not stop."""
    return DataLoader(dataset, batch_size=batch_size, num_workers=workers, collate_fn=collate,
                      persistent_workers=False, pin_memory=torch.cuda.is_available(),
                      generator=torch.Generator().manual_seed(seed))


def batch_to(batch: Batch, device: torch.device | str) -> Batch:
    """Every tensor of `batch` on `device` (non-blocking copies)."""
    return {k: v.to(device, non_blocking=True) for k, v in batch.items()}


def mean_terms(model: nn.Module, loss: LossFn, batches: Iterable[Batch], device: torch.device | str,
               extra: Callable[[nn.Module, Batch], dict[str, torch.Tensor]] | None = None) -> dict[str, float]:
    """Loss terms (plus `extra`'s figures) averaged over `batches` (a validation pass)."""
    sums: dict[str, float] = {}
    n = 0
    for batch in batches:
        batch = batch_to(batch, device)
        terms = {**loss(model, batch), **(extra(model, batch) if extra else {})}
        for k, v in terms.items():
            sums[k] = sums.get(k, 0.0) + float(v)
        n += 1
    return {k: v / max(n, 1) for k, v in sums.items()}
