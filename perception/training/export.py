"""A compact checkpoint export: int8 weights with per-output-channel scales (about 1/4 of fp32).

The paper config has 19.4 M parameters (77.5 MB as fp32), over the 25 MB a committed checkpoint
may take (DESIGN §10), and fp16 (39 MB) is still over. `pack_int8` stores every floating-point
tensor with >= 2 dims and >= `min_numel` elements (conv and linear weights) as int8
`round(w / scale)` with a symmetric fp32 scale per output channel (dim 0); the rest (biases,
batch-norm parameters and statistics, counters) stays as it is. `unpack_state_dict` turns such a
dict back into an ordinary fp32 state_dict and leaves any other state_dict unchanged, so
`perception.training.checkpoint.load_weights` (and every `load_model`) reads both kinds of
`model.pt`. Everything stays a plain dict of tensors: `torch.load(..., weights_only=True)` loads it.

    packed = pack_int8(model.state_dict())
    state = unpack_state_dict(packed)     # fp32; |w - w'| <= scale / 2 per element
"""
from __future__ import annotations

import torch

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


def unpack_state_dict(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """An ordinary fp32 state_dict from a packed one; any other state_dict is returned unchanged."""
    if not is_packed(state):
        return state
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
