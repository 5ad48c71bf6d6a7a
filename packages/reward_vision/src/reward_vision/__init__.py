"""EDRIAD reward vision: the insertion classifier CNN, its losses and image noise, training, the
two-model ensemble and the Gymnasium ``VisualRewardWrapper`` (paper section "Visual Features and
Rewards", appendix "Reward network")."""

from .data import DataError, LabelledImages, load_data, load_folder, load_minari, split_episodes
from .ensemble import (
    FORMAT_VERSION,
    ImageInputError,
    ModelDirError,
    Prediction,
    RewardEnsemble,
)
from .evaluation import evaluate, linear_probe
from .hold import RewardHold, held_rewards
from .losses import LossWeights, total_loss
from .model import ArchitectureConfig, InsertionClassifier
from .noise import colour_gamma, image_noise, luminance_gamma, pixel_noise
from .training import TrainConfig, TrainReport, train_ensemble
from .wrapper import VisualRewardVectorWrapper, VisualRewardWrapper

__version__ = "0.1.0"

__all__ = [
    "FORMAT_VERSION",
    "ArchitectureConfig",
    "DataError",
    "ImageInputError",
    "InsertionClassifier",
    "LabelledImages",
    "LossWeights",
    "ModelDirError",
    "Prediction",
    "RewardEnsemble",
    "RewardHold",
    "TrainConfig",
    "TrainReport",
    "VisualRewardVectorWrapper",
    "VisualRewardWrapper",
    "colour_gamma",
    "evaluate",
    "held_rewards",
    "image_noise",
    "linear_probe",
    "load_data",
    "load_folder",
    "load_minari",
    "luminance_gamma",
    "pixel_noise",
    "split_episodes",
    "total_loss",
    "train_ensemble",
]
