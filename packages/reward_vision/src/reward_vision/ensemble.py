"""The two-model reward ensemble: one batched forward for both models, save / load, checksums.

Model directory layout (``FORMAT_VERSION`` 1)::

    model_dir/config.json          architecture, image size, thresholds, training settings, seeds,
                                   held-out episodes, sha256 of each weights file, format version
    model_dir/model_0.safetensors  model 1 of the paper (its features are the agent's)
    model_dir/model_1.safetensors  model 2 of the paper

The reward is 1 only when every model's logit exceeds ``threshold_logit`` (2.0, i.e. p > 0.8808,
the paper's "88%"); features come from model 0 only.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from safetensors.torch import load_file, save_file
from torch import nn

from .model import ArchitectureConfig, InsertionClassifier

FORMAT_VERSION = 1
CONFIG_NAME = "config.json"
DEFAULT_THRESHOLD_LOGIT = 2.0


class ModelDirError(ValueError):
    """A model directory is missing, incomplete, corrupted or of another format."""


class ImageInputError(ValueError):
    """Images of the wrong shape or dtype were given to the ensemble."""


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def weights_name(i: int) -> str:
    return f"model_{i}.safetensors"


class FusedEnsemble(nn.Module):
    """M classifiers of one architecture evaluated as one network.

    The first conv's kernels are concatenated (the input is shared), later convs are grouped
    convolutions (groups = M), the linear layers batched matrix products. Outputs equal the
    individual models' outputs up to float rounding.
    """

    def __init__(self, models: list[InsertionClassifier]) -> None:
        super().__init__()
        arch = models[0].arch
        self.m = len(models)
        self.arch = arch
        convs = [[mod for mod in model.conv if isinstance(mod, nn.Conv2d)] for model in models]
        self.conv_weights = nn.ParameterList()
        self.conv_biases = nn.ParameterList()
        for layer in range(len(arch.channels)):
            self.conv_weights.append(
                nn.Parameter(torch.cat([c[layer].weight for c in convs]).detach().clone())
            )
            self.conv_biases.append(
                nn.Parameter(torch.cat([c[layer].bias for c in convs]).detach().clone())
            )

        def stack(get):
            return nn.Parameter(torch.stack([get(model) for model in models]).detach().clone())

        self.w_feat = stack(lambda mo: mo.feature.weight)  # (M, 8, flat)
        self.b_feat = stack(lambda mo: mo.feature.bias)
        self.w_hid = stack(lambda mo: mo.head[0].weight)  # (M, 32, 8)
        self.b_hid = stack(lambda mo: mo.head[0].bias)
        self.w_out = stack(lambda mo: mo.head[2].weight)  # (M, 1, 32)
        self.b_out = stack(lambda mo: mo.head[2].bias)
        self.requires_grad_(False)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x (B, 3, H, W) in [0, 1] -> features (B, M, 8), logits (B, M)."""
        s = self.arch.stride
        for i, (w, b) in enumerate(zip(self.conv_weights, self.conv_biases, strict=True)):
            x = F.relu(F.conv2d(x, w, b, stride=s, groups=1 if i == 0 else self.m))
        x = x.reshape(x.shape[0], self.m, -1)
        f = torch.einsum("bmi,moi->bmo", x, self.w_feat) + self.b_feat
        h = F.relu(torch.einsum("bmi,moi->bmo", f, self.w_hid) + self.b_hid)
        logits = (torch.einsum("bmi,moi->bmo", h, self.w_out) + self.b_out).squeeze(-1)
        return f, logits


@dataclass
class Prediction:
    """One batched evaluation: features of model 0, every model's logit, the reward."""

    features: np.ndarray  # (B, 8) float32
    logits: np.ndarray  # (B, M) float32
    reward: np.ndarray  # (B,) float32, 1.0 only when all logits > threshold

    @property
    def probabilities(self) -> np.ndarray:
        return (1.0 / (1.0 + np.exp(-self.logits))).astype(np.float32)


class RewardEnsemble:
    """Frozen classifiers that turn (B, H, W, 3) uint8 images into features and a reward."""

    def __init__(
        self,
        models: list[InsertionClassifier],
        threshold_logit: float = DEFAULT_THRESHOLD_LOGIT,
        config: dict[str, Any] | None = None,
        device: str | torch.device = "cpu",
        num_threads: int | None = 1,
    ) -> None:
        if not models:
            raise ValueError("need at least one model")
        archs = {json.dumps(m.arch.to_dict(), sort_keys=True) for m in models}
        if len(archs) != 1:
            raise ValueError("all models of an ensemble must share one architecture")
        self.models = [m.eval() for m in models]
        self.arch: ArchitectureConfig = models[0].arch
        self.threshold_logit = float(threshold_logit)
        self.config = dict(config or {})
        self.device = torch.device(device)
        self.num_threads = num_threads
        self.fused = FusedEnsemble(self.models).to(self.device).eval()

    # ------------------------------------------------------------------ inference
    @property
    def num_models(self) -> int:
        return len(self.models)

    @property
    def feature_dim(self) -> int:
        return self.arch.feature_dim

    @property
    def threshold_probability(self) -> float:
        return 1.0 / (1.0 + math.exp(-self.threshold_logit))

    def check_images(self, images: np.ndarray) -> np.ndarray:
        """Raise ``ImageInputError`` unless images is (B, S, S, 3) uint8 with S the model's size."""
        s = self.arch.image_size
        if not isinstance(images, np.ndarray):
            raise ImageInputError(f"images must be a numpy array, got {type(images).__name__}")
        if images.dtype != np.uint8:
            raise ImageInputError(
                f"images must be uint8 in [0, 255], got dtype {images.dtype} "
                "(convert with (x * 255).round().astype(np.uint8) if they are floats in [0, 1])"
            )
        if images.ndim != 4 or images.shape[1:] != (s, s, 3):
            raise ImageInputError(
                f"images must have shape (B, {s}, {s}, 3) (RGB, channels last), "
                f"got {images.shape}; resize with cv2.resize(img, ({s}, {s})) first"
            )
        return images

    def predict(self, images: np.ndarray) -> Prediction:
        """One batched forward of all models.

        Runs with ``num_threads`` torch threads (1 by default, restored afterwards): this network
        is small, and on a busy 2-core CPU one thread was ~50x faster for one image (0.6 ms against
        47 ms with 2 threads contending with other processes). ``None`` keeps torch's setting.
        """
        images = self.check_images(images)
        n, prev = self.num_threads, torch.get_num_threads()
        if n is None or n == prev:
            return self._predict(images)
        torch.set_num_threads(n)
        try:
            return self._predict(images)
        finally:
            torch.set_num_threads(prev)

    def _predict(self, images: np.ndarray) -> Prediction:
        with torch.inference_mode():
            x = torch.from_numpy(np.ascontiguousarray(images)).to(self.device)
            x = x.permute(0, 3, 1, 2).float().div_(255.0)
            f, logits = self.fused(x)
            reward = (logits > self.threshold_logit).all(dim=1).to(torch.float32)
            return Prediction(
                f[:, 0].cpu().numpy().astype(np.float32),
                logits.cpu().numpy().astype(np.float32),
                reward.cpu().numpy(),
            )

    def logits(self, images: np.ndarray) -> np.ndarray:
        """(B, M) float32 logits."""
        return self.predict(images).logits

    def probabilities(self, images: np.ndarray) -> np.ndarray:
        """(B, M) float32 insertion probabilities."""
        return self.predict(images).probabilities

    def features(self, images: np.ndarray) -> np.ndarray:
        """(B, 8) float32 features of model 0 (the paper's model 1)."""
        return self.predict(images).features

    def reward(self, images: np.ndarray) -> np.ndarray:
        """(B,) float32: 1.0 where every model's p > threshold, else 0.0."""
        return self.predict(images).reward

    def features_and_reward(self, images: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Features (B, 8) and reward (B,) from one forward pass."""
        p = self.predict(images)
        return p.features, p.reward

    # ------------------------------------------------------------------ persistence
    def save(self, model_dir: str | Path, extra_config: dict[str, Any] | None = None) -> Path:
        """Write weights and config.json (with sha256 checksums); return the directory."""
        model_dir = Path(model_dir)
        model_dir.mkdir(parents=True, exist_ok=True)
        files = {}
        for i, model in enumerate(self.models):
            path = model_dir / weights_name(i)
            state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
            save_file(state, str(path), metadata={"format_version": str(FORMAT_VERSION)})
            files[path.name] = {"sha256": sha256_file(path)}
        config = {**self.config, **(extra_config or {})}
        config.update(
            format_version=FORMAT_VERSION,
            architecture=self.arch.to_dict(),
            image_size=self.arch.image_size,
            num_models=self.num_models,
            feature_model=0,
            threshold_logit=self.threshold_logit,
            threshold_probability=self.threshold_probability,
            files=files,
        )
        (model_dir / CONFIG_NAME).write_text(json.dumps(config, indent=2, sort_keys=True) + "\n")
        self.config = config
        return model_dir

    @classmethod
    def load(
        cls,
        model_dir: str | Path,
        device: str | torch.device = "cpu",
        num_threads: int | None = 1,
    ) -> RewardEnsemble:
        """Load a model directory, verifying format version, files and checksums."""
        model_dir = Path(model_dir)
        cfg_path = model_dir / CONFIG_NAME
        if not model_dir.is_dir():
            raise ModelDirError(f"model directory {model_dir} does not exist")
        if not cfg_path.is_file():
            raise ModelDirError(f"{cfg_path} not found: not a reward_vision model directory")
        try:
            config = json.loads(cfg_path.read_text())
        except json.JSONDecodeError as e:
            raise ModelDirError(f"{cfg_path} is not valid JSON: {e}") from e
        version = config.get("format_version")
        if version != FORMAT_VERSION:
            raise ModelDirError(
                f"{cfg_path}: format_version {version!r}, this reward_vision reads {FORMAT_VERSION}"
            )
        try:
            arch = ArchitectureConfig.from_dict(config["architecture"])
            n = int(config["num_models"])
            files = config["files"]
        except (KeyError, TypeError, ValueError) as e:
            raise ModelDirError(f"{cfg_path}: missing or malformed entry {e}") from e
        models = []
        for i in range(n):
            name = weights_name(i)
            path = model_dir / name
            if not path.is_file():
                raise ModelDirError(f"weights file {path} is missing")
            expected = files.get(name, {}).get("sha256")
            if expected is None:
                raise ModelDirError(f"{cfg_path} records no checksum of {name}")
            actual = sha256_file(path)
            if expected != actual:
                raise ModelDirError(
                    f"checksum mismatch for {path}: config.json says {expected}, file is {actual}"
                )
            try:
                model = InsertionClassifier(arch)
            except ValueError as e:
                raise ModelDirError(f"{cfg_path}: its architecture cannot be built: {e}") from e
            state = load_file(str(path))
            try:
                model.load_state_dict(state)
            except RuntimeError as e:
                raise ModelDirError(f"{path} does not match the architecture in config: {e}") from e
            models.append(model)
        threshold = float(config.get("threshold_logit", DEFAULT_THRESHOLD_LOGIT))
        return cls(models, threshold, config, device, num_threads)
