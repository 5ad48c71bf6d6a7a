"""The insertion classifier CNN of the paper's appendix ("Reward network").

Input RGB 128x128 in [0, 1] (NCHW float); three conv layers, kernel 5, stride 3, channels
16 / 32 / 16, ReLU; flatten; linear to 8 (the feature layer, no activation: these are the
features the agent sees); linear 32 + ReLU; linear 1 (the insertion logit). Not in the paper,
off by default: a linear head from the features to the plug's offset from the hole's axis
(``offset_outputs``), trained beside the logit so that the features keep the offset.

With no padding the spatial sizes are 128 -> 42 -> 13 -> 3, so the flattened size is 16*3*3 = 144.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class ArchitectureConfig:
    """Architecture of the classifier; the defaults are the paper's."""

    image_size: int = 128
    """Height and width of the square RGB input image."""
    channels: tuple[int, ...] = (16, 32, 16)
    """Output channels of the conv layers."""
    kernel_size: int = 5
    stride: int = 3
    feature_dim: int = 8
    """Size of the feature layer (the agent's visual features)."""
    hidden_dim: int = 32
    """Size of the ReLU layer between the features and the logit."""
    offset_outputs: int = 0
    """Outputs of the linear offset head on the features (2: the offset across the hole's
    axis); 0, the paper's network, has none."""

    def to_dict(self) -> dict:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ArchitectureConfig:
        d = dict(d)
        d["channels"] = tuple(d["channels"])
        return cls(**d)

    def conv_output_size(self) -> int:
        size = self.image_size
        for _ in self.channels:
            size = (size - self.kernel_size) // self.stride + 1
        if size < 1:
            n = len(self.channels)
            raise ValueError(f"image_size {self.image_size} too small for {n} convs")
        return size


class InsertionClassifier(nn.Module):
    """f (conv + feature layer) followed by g (32 ReLU + logit)."""

    def __init__(self, arch: ArchitectureConfig | None = None) -> None:
        super().__init__()
        self.arch = arch = arch or ArchitectureConfig()
        layers: list[nn.Module] = []
        c_in = 3
        for c_out in arch.channels:
            layers += [nn.Conv2d(c_in, c_out, arch.kernel_size, arch.stride), nn.ReLU()]
            c_in = c_out
        self.conv = nn.Sequential(*layers)
        flat = c_in * arch.conv_output_size() ** 2
        self.feature = nn.Linear(flat, arch.feature_dim)
        self.head = nn.Sequential(
            nn.Linear(arch.feature_dim, arch.hidden_dim), nn.ReLU(), nn.Linear(arch.hidden_dim, 1)
        )
        if arch.offset_outputs:
            self.offset = nn.Linear(arch.feature_dim, arch.offset_outputs)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """f(x): (B, 3, H, W) float in [0, 1] -> (B, feature_dim)."""
        return self.feature(torch.flatten(self.conv(x), 1))

    def logit_from_features(self, f: torch.Tensor) -> torch.Tensor:
        """g's logit from features: (B, feature_dim) -> (B,)."""
        return self.head(f).squeeze(-1)

    def offset_from_features(self, f: torch.Tensor) -> torch.Tensor:
        """The offset head's prediction: (B, feature_dim) -> (B, offset_outputs)."""
        if not self.arch.offset_outputs:
            raise ValueError("this classifier has no offset head (offset_outputs=0)")
        return self.offset(f)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Return (features (B, 8), logits (B,))."""
        f = self.features(x)
        return f, self.logit_from_features(f)


def images_to_tensor(images: torch.Tensor) -> torch.Tensor:
    """(B, H, W, 3) uint8 -> (B, 3, H, W) float32 in [0, 1] (channels-last memory)."""
    x = images.permute(0, 3, 1, 2).to(torch.float32).div_(255.0)
    return x.contiguous(memory_format=torch.channels_last)
