"""EDRIAD: DDPG from demonstrations (Vecerik et al.), for any Gymnasium env with Box spaces."""

from edriad_agent.actor import ExplorationNoise, Policy
from edriad_agent.checkpoint import load_checkpoint, save_checkpoint
from edriad_agent.config import PRESETS, VARIANTS, EDRIADConfig, fast, paper, with_variant
from edriad_agent.demos import DemoEpisode, load_minari_demos
from edriad_agent.evaluation import EvalResult, evaluate, load_policy
from edriad_agent.learning import METRIC_NAMES, Learner
from edriad_agent.losses import (
    actor_critic_loss,
    bc_loss,
    categorical_projection,
    classification_loss,
    distributional_td_loss,
    progress_loss,
    scalar_td_loss,
)
from edriad_agent.networks import Actor, Critic
from edriad_agent.normalization import ObservationNormalizer
from edriad_agent.replay import ReplayBuffer
from edriad_agent.training import Trainer, TrainResult, train

__version__ = "0.1.0"

__all__ = [
    "PRESETS",
    "VARIANTS",
    "METRIC_NAMES",
    "Actor",
    "Critic",
    "DemoEpisode",
    "EDRIADConfig",
    "EvalResult",
    "ExplorationNoise",
    "Learner",
    "ObservationNormalizer",
    "Policy",
    "ReplayBuffer",
    "TrainResult",
    "Trainer",
    "actor_critic_loss",
    "bc_loss",
    "categorical_projection",
    "classification_loss",
    "distributional_td_loss",
    "evaluate",
    "fast",
    "load_checkpoint",
    "load_minari_demos",
    "load_policy",
    "paper",
    "progress_loss",
    "save_checkpoint",
    "scalar_td_loss",
    "train",
    "with_variant",
]
