"""SGPA-style network (Chen & Dou, ICCV 2021): SPD's network whose category prior is adapted to
the observed instance before the deformation and assignment heads.

    net = SGPANet(get_sgpa_config("cpu").model)
    out = net(rgb, uv, points, category)          # inputs exactly as SPDNet's (spd_model)
    out["nocs"]              # (B, n, 3) = softmax(A) (P + D), as SPD
    out["prior_features"]    # (B, N, L) the prior's local features after adaptation
    out["structure"]         # (B, K, 3) structure points (normalised point units), if K > 0

Prior adaptation (`prior_adaptor`): the observed points' local features (B, n, 2L) (geometry +
colour, SPD's instance branch) are summarised into K structure points and features (or, with
K = 0, used as they are); the prior's local features (B, N, L) attend to them (queries from the
prior points, keys and values from the observation) in a residual attention + MLP block. The
prior's global feature is pooled from the adapted local features, and both feed SPD's heads:
deformation [adapted prior local, prior global, instance global], assignment [instance local,
instance global, prior global]. Everything else (backbone, instance branch, priors) is SPD's.
"""
from __future__ import annotations

import torch

from perception.baselines.sgpa.prior_adaptor import PriorAdaptor, StructurePoints
from perception.baselines.sgpa.config import SGPAModelConfig
from perception.baselines.spd.model import SPDNet


class SGPANet(SPDNet):
    """See the module docstring; forward(rgb (B, 3, S, S), uv (B, n, 2), points (B, n, 3),
    category (B,)) -> SPDNet's outputs plus 'prior_features' and (K > 0) 'structure'."""

    def __init__(self, config: SGPAModelConfig):
        if config.structure_points < 0:
            raise ValueError(f"structure_points must be >= 0, got {config.structure_points}")
        super().__init__(config)
        c = config
        self.structure = StructurePoints(2 * c.local_dim, c.structure_points) if c.structure_points else None
        self.adaptor = PriorAdaptor(c.local_dim, 2 * c.local_dim, c.attention_dim, c.attention_heads,
                                    c.adaptor_hidden)

    def encode_prior(self, prior: torch.Tensor, local: torch.Tensor,
                     points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """(adapted prior local (B, N, L), prior global (B, G), {'prior_features', ['structure']})
        from the prior (B, N, 3) and the observed local features (B, n, 2L) and points (B, n, 3)."""
        extra: dict[str, torch.Tensor] = {}
        observed = local
        if self.structure is not None:
            extra["structure"], observed = self.structure(local, points)
        adapted = self.adaptor(self.prior.local(prior), observed)
        extra["prior_features"] = adapted
        return adapted, self.prior.global_(adapted).mean(dim=1), extra
