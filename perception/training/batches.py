"""Batches for training and validation: collation, loaders, device copies, validation means.

    loader = make_loader(stream, batch_size=16, workers=1)      # stream: any IterableDataset of sample dicts
    batches = stream_batches(open_stream, run)                    # the loop's start_epoch -> endless batches
    validate = stream_validation(open_stream, run, loss)          # None without run.val_data

`open_stream(root, **options)` opens a model's sample stream; options are seed, shuffle, augment,
repeat, start_epoch and max_samples (each model's stream takes them all).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable, Iterable, Iterator

import numpy as np
import torch
from torch import nn
from torch.utils.data import DataLoader, IterableDataset, get_worker_info

if TYPE_CHECKING:
    from perception.training.loop import TrainRun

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


def make_loader(dataset: IterableDataset, batch_size: int, workers: int = 0) -> DataLoader:
    """A DataLoader over a sample stream with `collate` (last partial batch kept)."""
    return DataLoader(dataset, batch_size=batch_size, num_workers=workers, collate_fn=collate,
                      persistent_workers=False, pin_memory=torch.cuda.is_available())


def endless(loader: DataLoader) -> Iterator[Batch]:
    """Iterate a loader over a repeating stream, restarting it if it ever ends."""
    while True:
        yielded = False
        for batch in loader:
            yielded = True
            yield batch
        if not yielded:
            raise RuntimeError("the training stream is empty")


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


def stream_batches(open_stream: OpenStream, run: "TrainRun") -> Callable[[int], Iterator[Batch]]:
    """start_epoch -> endless shuffled, augmented training batches of `run.data`."""
    t = run.config.train

    def batches(start_epoch: int) -> Iterator[Batch]:
        stream = open_stream(run.data, seed=run.seed, shuffle=True, augment=True, repeat=True,
                             start_epoch=start_epoch)
        return endless(make_loader(stream, t.batch_size, t.workers))
    return batches


def stream_validation(open_stream: OpenStream, run: "TrainRun", loss: LossFn,
                      extra: Callable[[nn.Module, Batch], dict[str, torch.Tensor]] | None = None
                      ) -> Callable[[nn.Module], dict[str, float]] | None:
    """model -> mean loss terms (and `extra`) over `train.val_batches` batches of `run.val_data`,
    in a fixed order without augmentation; None when the run has no validation data."""
    if run.val_data is None:
        return None
    t = run.config.train

    def validate(model: nn.Module) -> dict[str, float]:
        stream = open_stream(run.val_data, seed=run.seed, shuffle=False, augment=False, repeat=False,
                             start_epoch=0, max_samples=t.val_batches * t.batch_size)
        return mean_terms(model, loss, make_loader(stream, t.batch_size, 0), run.device, extra)
    return validate


def stream_training(run: "TrainRun", *, title: str, model: nn.Module, loss: LossFn, open_stream: OpenStream,
                    manifest_of: Callable, curve_terms: tuple[str, ...], info: dict | None = None,
                    val_extra: Callable[[nn.Module, Batch], dict[str, torch.Tensor]] | None = None):
    """The ModelTraining of a network trained on a sample stream: batches and validation from
    `open_stream`, train.json's config name and data specs from `manifest_of(root)` (a manifest
    with `samples` and `spec()`), plus `info`."""
    from perception.training.loop import ModelTraining

    manifest = manifest_of(run.data)
    info = {"config": run.config.name, "data": manifest.spec(),
            "val_data": manifest_of(run.val_data).spec() if run.val_data else None, **(info or {})}
    return ModelTraining(title=f"{title} '{run.config.name}'", model=model, loss=loss,
                         batches=stream_batches(open_stream, run), samples_per_epoch=manifest.samples,
                         curve_terms=curve_terms, info=info, validate=stream_validation(open_stream, run, loss, val_extra))
