"""Compact checkpoint exports: fp16 storage (1/2 of fp32, outputs unchanged to ~1e-3) or int8
weights with per-output-channel scales (about 1/4 of fp32).

    python -m perception.training.export CHECKPOINT_DIR --format fp16|int8

rewrites CHECKPOINT_DIR/model.pt in place and records the format in its train.json ("stored").

The paper config has 19.4 M parameters (77.5 MB as fp32), over the 25 MB a committed checkpoint
may take (docs/design.md §checkpoints), and fp16 (39 MB) is still over. `pack_int8` stores every floating-point
tensor with >= 2 dims and >= `min_numel` elements (conv and linear weights) as int8
`round(w / scale)` with a symmetric fp32 scale per output channel (dim 0); the rest (biases,
batch-norm parameters and statistics, counters) stays as it is. `unpack_state_dict` turns such a
dict back into an ordinary fp32 state_dict and leaves any other state_dict unchanged, so
`perception.training.checkpoint.load_weights` (and every `load_model`) reads both kinds of
`model.pt`. Everything stays a plain dict of tensors: `torch.load(..., weights_only=True)` loads it.

    packed = pack_int8(model.state_dict())
    state = unpack_state_dict(packed)     # fp32; |w - w'| <= scale / 2 per element

`pack_fp16` stores every fp32 tensor as fp16; `unpack_state_dict` casts fp16 tensors back to fp32
(every network here computes in fp32, so an fp16 tensor in a shipped state_dict is storage only).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from common.atomic import atomic_write, atomic_write_text

MARKER = "__int8_export_v1__"
"""Key present (a 1-element tensor) in packed state dicts."""
SCALE_SUFFIX = ".__int8_scale__"
"""Suffix of the per-channel scale tensor of a packed weight."""


def should_quantize(tensor: torch.Tensor, min_numel: int = 256) -> bool:
    """True for floating-point tensors with >= 2 dims and >= `min_numel` elements (conv / linear weights)."""
    return tensor.is_floating_point() and tensor.dim() >= 2 and tensor.numel() >= min_numel


def quantize_per_channel(weight: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(int8 q, fp32 scale (C,)) with weight ~= q * scale along dim 0 (symmetric, range [-127, 127])."""
    w = weight.detach().float().cpu()
    peak = w.reshape(w.shape[0], -1).abs().amax(dim=1)
    scale = torch.where(peak > 0, peak / 127.0, torch.ones_like(peak))
    q = torch.round(w / scale.view(-1, *([1] * (w.dim() - 1)))).clamp_(-127, 127).to(torch.int8)
    return q, scale


def pack_int8(state: dict[str, torch.Tensor], min_numel: int = 256) -> dict[str, torch.Tensor]:
    """The state_dict with its large weights as int8 + per-channel scales (see the module docstring)."""
    if MARKER in state:
        raise ValueError("state dict is already packed")
    packed: dict[str, torch.Tensor] = {MARKER: torch.ones(1, dtype=torch.int8)}
    for name, tensor in state.items():
        if should_quantize(tensor, min_numel):
            packed[name], packed[name + SCALE_SUFFIX] = quantize_per_channel(tensor)
        else:
            packed[name] = tensor.detach().cpu().clone()
    return packed


def is_packed(state: dict[str, torch.Tensor]) -> bool:
    return MARKER in state


def pack_fp16(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The state_dict with every fp32 tensor stored as fp16 (integer tensors unchanged). ValueError
    for an int8-packed dict or a finite value beyond fp16's range (65504)."""
    if is_packed(state):
        raise ValueError("state dict is int8-packed; fp16 applies to an ordinary state_dict")
    out = {}
    for name, tensor in state.items():
        tensor = tensor.detach().cpu()
        if tensor.dtype == torch.float32:
            finite = tensor[torch.isfinite(tensor)]
            if finite.numel() and float(finite.abs().max()) > 65504.0:
                raise ValueError(f"{name} holds values beyond fp16's range")
            tensor = tensor.half()
        out[name] = tensor.clone()
    return out


def unpack_state_dict(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """An ordinary fp32 state_dict from a packed (int8) or fp16-stored one; an fp32 state_dict is
    returned unchanged."""
    if not is_packed(state):
        if not any(t.dtype == torch.float16 for t in state.values()):
            return state
        return {k: t.float() if t.dtype == torch.float16 else t for k, t in state.items()}
    out: dict[str, torch.Tensor] = {}
    for name, tensor in state.items():
        if name == MARKER or name.endswith(SCALE_SUFFIX):
            continue
        scale = state.get(name + SCALE_SUFFIX)
        if scale is None:
            out[name] = tensor
        else:
            out[name] = tensor.float() * scale.view(-1, *([1] * (tensor.dim() - 1)))
    return out


def state_bytes(state: dict[str, torch.Tensor]) -> int:
    """Bytes of the tensors' data (the saved file is this plus a small zip overhead)."""
    return sum(t.numel() * t.element_size() for t in state.values())


def export_checkpoint(directory: str | Path, fmt: str) -> tuple[int, int]:
    """Rewrite directory/model.pt as `fmt` ('fp16' or 'int8') and record it in train.json
    ("stored"); returns (bytes before, bytes after) of the tensors. ValueError for other formats."""
    packers = {"fp16": pack_fp16, "int8": pack_int8}
    if fmt not in packers:
        raise ValueError(f"unknown export format {fmt!r}; expected one of {', '.join(packers)}")
    directory = Path(directory)
    state = torch.load(directory / "model.pt", map_location="cpu", weights_only=True)
    if is_packed(state) or any(t.dtype == torch.float16 for t in state.values()):
        raise ValueError(f"{directory / 'model.pt'} is already exported")
    packed = packers[fmt](state)
    atomic_write(directory / "model.pt", lambda p: torch.save(packed, p))
    train = directory / "train.json"
    if train.is_file():
        info = json.loads(train.read_text())
        info["stored"] = {"fp16": "fp16 (perception.training.export; loaded back as fp32)",
                          "int8": "int8 per-channel (perception.training.export; loaded back as fp32)"}[fmt]
        atomic_write_text(train, json.dumps(info, indent=2))
    return state_bytes(state), state_bytes(packed)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m perception.training.export", description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", help="checkpoint directory holding model.pt")
    parser.add_argument("--format", choices=("fp16", "int8"), default="fp16")
    args = parser.parse_args(argv)
    try:
        before, after = export_checkpoint(args.checkpoint, args.format)
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}")
        return 2
    print(f"{args.checkpoint}/model.pt: {before / 1e6:.1f} MB -> {after / 1e6:.1f} MB ({args.format})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
