"""SGPA's structure-guided prior adaptation (Chen & Dou, ICCV 2021), written from the paper's
description: the category prior's point features attend to the observed instance and are
adapted to it before SPD's deformation and assignment heads.

- `StructurePoints`: the n observed points (B, n, 3) and their features (B, n, D) summarised into
  K structure points and features, each a softmax-weighted mean over the n points.
- `CrossAttention`: multi-head scaled dot-product attention, queries (B, N, Dq) over keys and
  values from (B, K, Dk), -> (B, N, E).
- `PriorAdaptor`: prior features (B, N, L) + observation features (B, K, D) -> adapted (B, N, L),
  a pre-norm transformer block (attention + residual, MLP + residual).

Neither depends on the order of the observed points (softmax over them, weighted sums): permuting
them changes nothing downstream of the instance branch's per-point features.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from perception.stereopose.layers import mlp


class StructurePoints(nn.Module):
    """features (B, n, D), points (B, n, 3) -> structure points (B, K, 3), structure features (B, K, D).

    A linear projection of each point's features gives K scores per point; a softmax over the n
    points turns each of the K columns into weights, and structure point k is the weighted mean of
    the points (its feature the weighted mean of the features).
    """

    def __init__(self, feature_dim: int, n_structure: int):
        super().__init__()
        if n_structure < 1:
            raise ValueError(f"n_structure must be >= 1, got {n_structure}")
        self.project = nn.Linear(feature_dim, n_structure)

    def forward(self, features: torch.Tensor, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if features.ndim != 3 or points.shape != (*features.shape[:2], 3):
            raise ValueError(f"features (B, n, D) and points (B, n, 3) expected, got {tuple(features.shape)}, "
                             f"{tuple(points.shape)}")
        weights = self.project(features).softmax(dim=1).transpose(1, 2)   # (B, K, n), rows sum to 1
        return weights @ points, weights @ features


class CrossAttention(nn.Module):
    """Multi-head attention: queries (B, N, Dq), keys/values from (B, K, Dk) -> (B, N, E).

    Per head h of width d = E / heads: softmax_k(q_i . k_k / sqrt(d)) weighted sum of the v_k.
    """

    def __init__(self, query_dim: int, key_dim: int, embed_dim: int, heads: int):
        super().__init__()
        if heads < 1 or embed_dim % heads:
            raise ValueError(f"attention heads ({heads}) must divide the embedding width ({embed_dim})")
        self.heads, self.embed_dim = heads, embed_dim
        self.query = nn.Linear(query_dim, embed_dim)
        self.key = nn.Linear(key_dim, embed_dim)
        self.value = nn.Linear(key_dim, embed_dim)

    def split(self, x: torch.Tensor) -> torch.Tensor:
        """(B, P, E) -> (B, heads, P, E / heads)."""
        b, p, _ = x.shape
        return x.view(b, p, self.heads, self.embed_dim // self.heads).transpose(1, 2)

    def forward(self, queries: torch.Tensor, keys: torch.Tensor) -> torch.Tensor:
        if queries.ndim != 3 or keys.ndim != 3 or queries.shape[0] != keys.shape[0]:
            raise ValueError(f"queries (B, N, Dq) and keys (B, K, Dk) expected, got {tuple(queries.shape)}, "
                             f"{tuple(keys.shape)}")
        q, k, v = self.split(self.query(queries)), self.split(self.key(keys)), self.split(self.value(keys))
        attended = F.scaled_dot_product_attention(q, k, v)                  # (B, heads, N, d)
        b, _, n, _ = attended.shape
        return attended.transpose(1, 2).reshape(b, n, self.embed_dim)


class PriorAdaptor(nn.Module):
    """prior (B, N, L), observed (B, K, D) -> adapted prior features (B, N, L).

    x = prior + W_o attention(LN(prior), LN(observed)); adapted = x + MLP(LN(x)) (MLP L-h-L).
    """

    def __init__(self, prior_dim: int, observed_dim: int, embed_dim: int, heads: int, hidden: int):
        super().__init__()
        self.prior_norm, self.observed_norm = nn.LayerNorm(prior_dim), nn.LayerNorm(observed_dim)
        self.attention = CrossAttention(prior_dim, observed_dim, embed_dim, heads)
        self.out = nn.Linear(embed_dim, prior_dim)
        self.mlp_norm = nn.LayerNorm(prior_dim)
        self.mlp = mlp([prior_dim, hidden, prior_dim], last_relu=False)

    def forward(self, prior: torch.Tensor, observed: torch.Tensor) -> torch.Tensor:
        x = prior + self.out(self.attention(self.prior_norm(prior), self.observed_norm(observed)))
        return x + self.mlp(self.mlp_norm(x))
