"""The road network: a small U-Net giving a per-pixel road probability.

Input ``N×3×H×W`` RGB in [0, 1] (panchromatic as three equal channels), H and W multiples of
16; output ``N×1×H×W`` road probability. The per-channel normalisation (mean, std of the
training pixels) and the final sigmoid are inside the model, so the exported ONNX file needs
nothing but the image scaled to [0, 1].
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

__all__ = ["MULTIPLE", "RoadUNet", "count_parameters"]

#: H and W of the input must be multiples of this (four 2× poolings).
MULTIPLE = 16


def _conv(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout),
                         nn.ReLU(inplace=True))


class _Block(nn.Sequential):
    def __init__(self, cin: int, cout: int) -> None:
        super().__init__(_conv(cin, cout), _conv(cout, cout))


class RoadUNet(nn.Module):
    """U-Net with four levels below the top: channels ``base × (1, 2, 4, 8, 8)``.

    Parameters
    ----------
    base_channels : int
        Channels at full resolution (16: 1.29 M parameters, 5.2 MB as float32).
    mean, std : sequence of 3 floats
        Per-channel normalisation of the [0, 1] input (stored in the model).
    """

    mean: torch.Tensor
    std: torch.Tensor

    def __init__(self, base_channels: int = 16, mean: Sequence[float] = (0.4, 0.4, 0.4),
                 std: Sequence[float] = (0.2, 0.2, 0.2)) -> None:
        super().__init__()
        c = [base_channels * m for m in (1, 2, 4, 8, 8)]
        self.base_channels = base_channels
        self.register_buffer("mean", torch.tensor(list(mean), dtype=torch.float32).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor(list(std), dtype=torch.float32).view(1, 3, 1, 1))
        self.enc = nn.ModuleList([_Block(3, c[0])] + [_Block(c[i - 1], c[i]) for i in range(1, 5)])
        self.pool = nn.MaxPool2d(2)
        self.up = nn.ModuleList([nn.ConvTranspose2d(c[i], c[i - 1], 2, stride=2) for i in range(4, 0, -1)])
        self.dec = nn.ModuleList([_Block(2 * c[i - 1], c[i - 1]) for i in range(4, 0, -1)])
        self.head = nn.Conv2d(c[0], 1, 1)
        assert self.head.bias is not None
        nn.init.constant_(self.head.bias, -2.0)  # start near the road share (~10 %)

    def logits(self, x: torch.Tensor) -> torch.Tensor:
        """Road logits ``N×1×H×W`` of an ``N×3×H×W`` image in [0, 1]."""
        x = (x - self.mean) / self.std
        skips = []
        for i, block in enumerate(self.enc):
            x = block(x if i == 0 else self.pool(x))
            skips.append(x)
        for up, dec, skip in zip(self.up, self.dec, reversed(skips[:-1]), strict=True):
            x = dec(torch.cat([up(x), skip], dim=1))
        return self.head(x)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Road probability ``N×1×H×W``."""
        return torch.sigmoid(self.logits(x))


def count_parameters(model: nn.Module) -> int:
    """Trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
