"""A network trained on a sample stream: the loop's batches and validation from `open_stream`.

    batches = stream_batches(open_stream, run)                    # the loop's epoch -> that epoch's batches
    validate = stream_validation(open_stream, run, loss)          # None without run.val_data
    training = stream_training(run, title="SPD", model=net, loss=loss, open_stream=open_stream, ...)

`open_stream(root, **options)`: see `perception.training.batches`.
"""
from __future__ import annotations

from typing import Callable, Iterator

import torch
from torch import nn

from perception.training.batches import Batch, LossFn, OpenStream, make_loader, mean_terms
from perception.training.loop import ModelTraining, TrainRun


def stream_batches(open_stream: OpenStream, run: TrainRun) -> Callable[[int], Iterator[Batch]]:
    """epoch -> the shuffled, augmented training batches of `run.data` in that epoch (a function
    of the seed and the epoch alone, as the loop's exact resume needs)."""
    t = run.config.train

    def batches(epoch: int) -> Iterator[Batch]:
        stream = open_stream(run.data, seed=run.seed, shuffle=True, augment=True, repeat=False, start_epoch=epoch)
        return iter(make_loader(stream, t.batch_size, t.workers, seed=epoch))
    return batches


def stream_validation(open_stream: OpenStream, run: TrainRun, loss: LossFn,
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


def stream_training(run: TrainRun, *, title: str, model: nn.Module, loss: LossFn, open_stream: OpenStream,
                    manifest_of: Callable, curve_terms: tuple[str, ...], info: dict | None = None,
                    val_extra: Callable[[nn.Module, Batch], dict[str, torch.Tensor]] | None = None):
    """The ModelTraining of a network trained on a sample stream: batches and validation from
    `open_stream`, train.json's config name and data specs from `manifest_of(root)` (a manifest
    with `samples` and `spec()`), plus `info`."""
    manifest = manifest_of(run.data)
    info = {"config": run.config.name, "data": manifest.spec(),
            "val_data": manifest_of(run.val_data).spec() if run.val_data else None, **(info or {})}
    return ModelTraining(title=f"{title} '{run.config.name}'", model=model, loss=loss,
                         batches=stream_batches(open_stream, run), samples_per_epoch=manifest.samples,
                         curve_terms=curve_terms, info=info, validate=stream_validation(open_stream, run, loss, val_extra))
