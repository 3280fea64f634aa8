"""Our own ResNet-18 (BasicBlocks, [2, 2, 2, 2]) with a PSP module and a small decoder.

No torchvision and no pretrained weights (docs/design.md §dependencies): everything is initialised here. As in
PSPNet (and SPD's PSPNet on ResNet-18), output strides below 32 dilate the last stages instead of
striding them. `PSPFeatures` maps (B, 3, S, S) crops to (B, C, S/f, S/f) per-pixel features.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def conv_bn_relu(c_in: int, c_out: int, kernel: int = 3, stride: int = 1, dilation: int = 1,
                 relu: bool = True) -> nn.Sequential:
    """Conv (no bias) + BatchNorm (+ ReLU), 'same' padding for odd kernels."""
    layers: list[nn.Module] = [nn.Conv2d(c_in, c_out, kernel, stride, padding=dilation * (kernel // 2),
                                         dilation=dilation, bias=False), nn.BatchNorm2d(c_out)]
    if relu:
        layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class BasicBlock(nn.Module):
    """Two 3x3 convs with an identity (or 1x1 projection) shortcut."""

    def __init__(self, c_in: int, c_out: int, stride: int = 1, dilation: int = 1):
        super().__init__()
        self.conv1 = conv_bn_relu(c_in, c_out, 3, stride, dilation)
        self.conv2 = conv_bn_relu(c_out, c_out, 3, 1, dilation, relu=False)
        self.shortcut = (nn.Identity() if stride == 1 and c_in == c_out
                         else conv_bn_relu(c_in, c_out, 1, stride, relu=False))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.conv2(self.conv1(x)) + self.shortcut(x))


class ResNet18(nn.Module):
    """ResNet-18 trunk: (B, 3, H, W) -> (B, 8w, H/s, W/s) with s = `output_stride` (8, 16, 32)."""

    def __init__(self, width: int = 64, output_stride: int = 32):
        super().__init__()
        if output_stride not in (8, 16, 32):
            raise ValueError(f"output_stride must be 8, 16 or 32, got {output_stride}")
        self.out_channels = 8 * width
        self.stem = nn.Sequential(conv_bn_relu(3, width, 7, 2), nn.MaxPool2d(3, 2, 1))
        stage_stride = {8: (1, 2, 1, 1), 16: (1, 2, 2, 1), 32: (1, 2, 2, 2)}[output_stride]
        stage_dilation = {8: (1, 1, 2, 4), 16: (1, 1, 1, 2), 32: (1, 1, 1, 1)}[output_stride]
        stages, c_in = [], width
        for i, (stride, dilation) in enumerate(zip(stage_stride, stage_dilation)):
            c_out = width * 2 ** i
            first_dilation = max(1, dilation // 2) if stride == 1 and dilation > 1 else dilation
            stages.append(nn.Sequential(BasicBlock(c_in, c_out, stride, first_dilation),
                                        BasicBlock(c_out, c_out, 1, dilation)))
            c_in = c_out
        self.stages = nn.Sequential(*stages)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
            elif isinstance(m, nn.BatchNorm2d):
                nn.init.ones_(m.weight)
                nn.init.zeros_(m.bias)
        for m in self.modules():  # zero-init the last BN of each residual branch (Goyal et al.)
            if isinstance(m, BasicBlock):
                nn.init.zeros_(m.conv2[1].weight)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.stages(self.stem(x))


class PyramidPooling(nn.Module):
    """PSP module: average-pool to b x b grids, 1x1 conv each, upsample, concat, bottleneck."""

    def __init__(self, c_in: int, c_out: int, bins: tuple[int, ...] = (1, 2, 3, 6)):
        super().__init__()
        self.bins = tuple(bins)
        branch = max(1, c_in // len(self.bins))
        self.branches = nn.ModuleList(conv_bn_relu(c_in, branch, 1) for _ in self.bins)
        self.bottleneck = conv_bn_relu(c_in + branch * len(self.bins), c_out, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        size = x.shape[-2:]
        pooled = [F.interpolate(conv(F.adaptive_avg_pool2d(x, b)), size=size, mode="bilinear",
                                align_corners=False) for b, conv in zip(self.bins, self.branches)]
        return self.bottleneck(torch.cat([x, *pooled], dim=1))


class PSPFeatures(nn.Module):
    """ResNet-18 + PSP + decoder: (B, 3, S, S) -> (B, C, S/feature_stride, S/feature_stride)."""

    def __init__(self, width: int = 64, backbone_stride: int = 8, bins: tuple[int, ...] = (1, 2, 3, 6),
                 psp_channels: int = 1024, decoder_channels: tuple[int, ...] = (256, 64),
                 feature_stride: int = 4, feature_channels: int = 32):
        super().__init__()
        if feature_stride > backbone_stride:
            raise ValueError(f"feature_stride {feature_stride} exceeds backbone_stride {backbone_stride}")
        self.feature_stride = feature_stride
        self.resnet = ResNet18(width, backbone_stride)
        self.psp = PyramidPooling(self.resnet.out_channels, psp_channels, bins)
        upsamplings = (backbone_stride // feature_stride).bit_length() - 1
        if len(decoder_channels) < upsamplings:
            raise ValueError(f"decoder needs >= {upsamplings} stages, got {len(decoder_channels)}")
        self.upsample = [i < upsamplings for i in range(len(decoder_channels))]
        stages, c_in = [], psp_channels
        for c_out in decoder_channels:
            stages.append(conv_bn_relu(c_in, c_out, 3))
            c_in = c_out
        self.decoder = nn.ModuleList(stages)
        self.project = nn.Conv2d(c_in, feature_channels, 1)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        if image.ndim != 4 or image.shape[1] != 3:
            raise ValueError(f"image must be (B, 3, H, W), got {tuple(image.shape)}")
        x = self.psp(self.resnet(image))
        for up, stage in zip(self.upsample, self.decoder):
            if up:
                x = F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)
            x = stage(x)
        return self.project(x)
