"""Every hyperparameter of EDRIAD in one dataclass.

Defaults are the paper's values (Vecerik et al., Approach / DDPG Details / Appendix). Each field
names the paper's symbol where there is one. Two presets: :func:`paper` (the defaults) and
:func:`fast` (small networks, few updates: quick runs and tests).

Note on the actor-critic ramp: the paper prints ``L_actor = max(S^2 / lambda_AC, 1) L_AC + ...``.
Read literally that weight is >= 1 from the first step and grows without bound, which contradicts
the paper's own text ("we apply a scaled down version of this gradient at the beginning of training
and increase it over time"). The default here is ``ac_ramp="quadratic"``:
``min((S / lambda_AC)^2, 1)``, which starts at 0 and reaches 1 at ``S = lambda_AC``. The literal
formula is available as ``ac_ramp="paper_literal"``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal, get_args

AcRamp = Literal["quadratic", "linear", "constant", "paper_literal"]
NoiseKind = Literal["gaussian", "ou", "none"]
Precision = Literal["float32", "bfloat16", "auto"]

#: Fields that may differ between a checkpoint and the config that resumes it (run length,
#: logging and output options). Every other field must match exactly.
RESUMABLE_FIELDS = frozenset(
    {
        "total_env_steps",
        "checkpoint_every_episodes",
        "policy_every_env_steps",
        "tensorboard",
        "progress_bar",
        "torch_threads",
        "tune_allocator",
    }
)


@dataclass
class EDRIADConfig:
    """EDRIAD hyperparameters (defaults = the paper's values)."""

    # --- Networks (Appendix, Network architectures) ---------------------------------------
    actor_hidden: tuple[int, ...] = (600, 400)
    """Actor hidden layer sizes, ReLU (paper: 600-400-act). Output: tanh, scaled to the Box."""
    critic_hidden: tuple[int, ...] = (800, 600, 60)
    """Critic hidden layer sizes, ReLU (paper: 800-600-60-60; the last 60 is ``num_atoms``)."""
    num_atoms: int = 60
    """Number of bins of the distributional critic (paper: 60)."""
    v_min: float = 0.0
    """Lowest bin value (paper: bins evenly spaced on [0, 1])."""
    v_max: float = 1.0
    """Highest bin value."""

    # --- Losses (Approach: Demonstration Critic Losses, Distributional Q, BC, Summary) ------
    discount: float = 0.95
    """gamma, the discount of the 1-step TD target."""
    lambda_c: float = 100.0
    """lambda_c, weight of the demonstration-classification loss L_c."""
    lambda_p: float = 1000.0
    """lambda_p, weight of the episode-progress loss L_p."""
    lambda_bc: float = 5.0
    """lambda_BC, weight of the behaviour-cloning loss L_BC."""
    lambda_e: float = 500.0
    """lambda_e: the demonstration losses are scaled by exp(-S / lambda_e), S = env steps."""
    demo_weight_floor: float = 0.0
    """Not in the paper (0 = the paper): the demonstration losses' weight never decays below
    this, so that L_BC keeps the actor near the demos (and L_c, L_p keep the heads trained)."""
    self_imitation: bool = False
    """Not in the paper: each of the agent's own episodes that got a reward joins the positive
    demonstrations in the replay (delta^e = delta^c = 1, chi = (t + 1) / T), so that L_BC, L_c and
    L_p hold the actor and the heads to what worked on the agent's own states too."""
    lambda_ac: float = 500.0
    """lambda_AC: the actor-critic loss is scaled by a ramp in S / lambda_AC (see ``ac_ramp``)."""
    ac_ramp: AcRamp = "quadratic"
    """Ramp of L_AC. ``quadratic``: min((S/lambda_AC)^2, 1) (default, starts at 0; the paper's
    printed max(S^2/lambda_AC, 1) is a misprint). ``linear``: min(S/lambda_AC, 1). ``constant``: 1.
    ``paper_literal``: max(S^2/lambda_AC, 1) exactly as printed."""

    # --- Optimisation (Appendix, Learning parameters) ---------------------------------------
    actor_lr: float = 1e-5
    """Adam learning rate of the actor."""
    critic_lr: float = 0.0024
    """Adam learning rate of the critic."""
    adam_beta1: float = 0.88
    """Adam beta_1 (both optimisers)."""
    adam_beta2: float = 0.92
    """Adam beta_2 (both optimisers)."""
    batch_size: int = 256
    """Mini-batch size of one learning update."""
    pretrain_updates: int = 1000
    """Learning updates on the demonstrations before any interaction."""
    updates_per_step: int = 40
    """Learning updates per environment step, run after each episode ends."""
    target_update_period: int = 10
    """Target actor and critic are copied from the online networks every this many updates."""
    bootstrap_truncated: bool = True
    """Gymnasium semantics (default): a truncated step (a time limit) still bootstraps the TD
    target from the next observation. False: a truncated step ends the return like a terminal
    one, so running out of time is worth 0; a pessimistic anchor for sparse-reward tasks where an
    episode that times out has failed (the paper does not say which it used). Applies to the
    demonstrations' truncated steps too."""

    clipped_double_q: bool = False
    """Not in the paper: TD3's clipped double Q (Fujimoto et al. 2018). Two critics, each trained
    on the TD target of whichever target critic expects the lower value for that transition
    (both also get the head losses); the actor follows the first. Counters the overestimation
    that builds up when the actor climbs the critic's errors; costs a second critic per update
    (and the autograd path instead of ``fused.py``)."""

    critic_layer_norm: bool = False
    """Not in the paper: normalise each of the critic's hidden pre-activations over its units
    (LayerNorm without a learned scale and shift) before the ReLU, as RLPD (Ball et al. 2023)
    does for learning fast from prior data. It bounds what the critic can extrapolate to
    actions far from its data, and no row can have all of a layer's units off."""

    policy_average_env_steps: int = 0
    """Not in the paper: the deployed (greedy) policy is an exponential moving average of the
    actor's weights with this horizon in env steps, restarted at the pretrained actor
    (``policy_average.py``); 0: the actor itself. Exploration and learning keep the online
    actor; evaluation, ``policies/`` and ``load_policy`` get the average."""
    explore_with_average: bool = False
    """Not in the paper: act in training with the averaged actor (plus the exploration noise)
    instead of the online actor; needs ``policy_average_env_steps``. Learning is unchanged (DDPG
    is off-policy); the episodes, and so the training success rate, come from the average."""

    # --- Exploration (not specified by the paper) -------------------------------------------
    noise: NoiseKind = "gaussian"
    """Exploration noise added to the actor's action while training: ``gaussian`` (i.i.d. per
    step), ``ou`` (Ornstein-Uhlenbeck, temporally correlated) or ``none``."""
    noise_std: float = 0.1
    """Noise standard deviation as a fraction of the action half-range (actions live in
    [-1, 1] inside the agent; the result is clipped to the Box)."""
    ou_theta: float = 0.15
    """Mean-reversion rate of the Ornstein-Uhlenbeck noise (per step)."""

    # --- Observation normalisation (DDPG Details) -------------------------------------------
    obs_groups: tuple[int, ...] | None = None
    """Sizes of the observation's input groups, in order (e.g. (7, 7, 7, 3, 8) for the insertion
    task). One scale per group. ``None``: one group per dimension."""
    obs_offset_groups: tuple[bool, ...] | None = None
    """Per group: subtract the demonstrations' per-dimension mean (the paper offsets positions
    only, e.g. (True, False, False, True, False)). ``None``: offset every group."""
    obs_clip: float | None = None
    """Not in the paper: clip the normalised observation to [-obs_clip, obs_clip] (as SB3's
    ``VecNormalize(clip_obs=...)``). The scales come from the demonstrations; an agent pressing
    on the socket feels contact torques tens to hundreds of those scales large, inputs that
    drive the critic's ReLU units dead. ``None``: no clipping (the paper's)."""

    # --- Variants and ablations (Experiments) -----------------------------------------------
    use_bc: bool = True
    """Behaviour-cloning loss L_BC on the actor."""
    use_classification: bool = True
    """Demonstration-classification head loss L_c on the critic."""
    use_progress: bool = True
    """Episode-progress head loss L_p on the critic."""
    use_negative_demos: bool = True
    """Load negative demonstrations into replay (else they are dropped at load)."""
    use_pretraining: bool = True
    """Run ``pretrain_updates`` updates before interaction."""
    distributional: bool = True
    """Distributional critic (KL to the projected target). False: scalar critic, squared TD."""
    bc_only: bool = False
    """Behaviour-cloning baseline: the actor is trained by L_BC alone (no decay), no critic."""

    # --- Run ----------------------------------------------------------------------------------
    total_env_steps: int = 6000
    """Environment steps of the run (S at the end); the paper's protocol is 6000."""
    seed: int = 0
    """Seed of networks, replay sampling, exploration noise and the env's first reset."""
    precision: Precision = "float32"
    """``float32``, or ``bfloat16``: the learning updates' matrix products in bfloat16 (several
    times faster on CPUs with AMX; weights, optimiser and losses stay float32), by the hand-written
    backward where it applies, else under CPU autocast. On a CPU without bfloat16 in hardware it
    is emulated, 18x slower than float32 (measured on an AVX2-only CPU; a warning says so);
    ``auto``: bfloat16 where the CPU has it in hardware (``runtime.native_bfloat16``), else
    float32."""
    torch_threads: int = 0
    """Intra-op threads of torch; 0 = ``OMP_NUM_THREADS`` if set (Ray sets it per trial), else the
    number of CPU cores available to the process."""
    fused_update: bool = True
    """Use the hand-written backward (``fused.py``) for distributional updates (either
    precision); False: autograd for every update. Same gradients up to float rounding."""
    tune_allocator: bool = True
    """Raise glibc's mmap threshold (process-wide, Linux only) so the update's large temporary
    buffers are reused from the heap instead of being mapped and page-faulted on every update."""
    checkpoint_every_episodes: int = 10
    """Write a checkpoint every this many episodes (and at the end); 0 = only at the end."""
    policy_every_env_steps: int = 1000
    """Also save the greedy policy alone (``policies/policy_<env steps>.pt``, the actor and the
    normaliser, which ``load_policy`` reads) at the first episode end past every this many env
    steps, so that the policy can be audited along the run; 0 = never."""
    tensorboard: bool = True
    """Also log to TensorBoard (CSV is always written)."""
    progress_bar: bool = True
    """Show a tqdm progress bar over environment steps."""

    def __post_init__(self) -> None:
        if self.precision not in get_args(Precision):
            raise ValueError(f"precision must be one of {get_args(Precision)}: {self.precision!r}")
        if self.num_atoms < 2:
            raise ValueError(f"num_atoms must be >= 2, got {self.num_atoms}")
        if not self.v_max > self.v_min:
            raise ValueError(f"v_max ({self.v_max}) must exceed v_min ({self.v_min})")
        if self.batch_size < 1 or self.updates_per_step < 0 or self.target_update_period < 1:
            raise ValueError("batch_size, target_update_period must be >= 1, updates >= 0")
        if self.policy_average_env_steps < 0:
            raise ValueError(
                f"policy_average_env_steps must be >= 0, got {self.policy_average_env_steps}"
            )
        if self.explore_with_average and self.policy_average_env_steps == 0:
            raise ValueError("explore_with_average needs policy_average_env_steps > 0")
        if not 0.0 <= self.demo_weight_floor <= 1.0:
            raise ValueError(f"demo_weight_floor must be in [0, 1], got {self.demo_weight_floor}")
        if self.obs_clip is not None and not self.obs_clip > 0.0:
            raise ValueError(f"obs_clip must be positive (or None), got {self.obs_clip}")
        if self.obs_groups is not None:
            self.obs_groups = tuple(int(g) for g in self.obs_groups)
            if any(g < 1 for g in self.obs_groups):
                raise ValueError(f"obs_groups must be positive sizes, got {self.obs_groups}")
        if self.obs_offset_groups is not None:
            self.obs_offset_groups = tuple(bool(b) for b in self.obs_offset_groups)
            if self.obs_groups is None or len(self.obs_offset_groups) != len(self.obs_groups):
                raise ValueError("obs_offset_groups needs obs_groups of the same length")
        self.actor_hidden = tuple(int(h) for h in self.actor_hidden)
        self.critic_hidden = tuple(int(h) for h in self.critic_hidden)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EDRIADConfig:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise ValueError(f"unknown config fields: {sorted(unknown)}")
        return cls(**data)

    def replace(self, **changes: Any) -> EDRIADConfig:
        return dataclasses.replace(self, **changes)

    def differences(self, other: EDRIADConfig) -> dict[str, tuple[Any, Any]]:
        """Fields (outside :data:`RESUMABLE_FIELDS`) whose values differ: name -> (self, other)."""
        a, b = self.to_dict(), other.to_dict()
        return {k: (a[k], b[k]) for k in a if k not in RESUMABLE_FIELDS and a[k] != b[k]}


def paper() -> EDRIADConfig:
    """The paper's hyperparameters."""
    return EDRIADConfig()


def fast() -> EDRIADConfig:
    """Small networks and few updates, for quick runs and tests (not the paper's values)."""
    return EDRIADConfig(
        actor_hidden=(64, 64),
        critic_hidden=(64, 64, 32),
        num_atoms=31,
        actor_lr=1e-3,
        critic_lr=1e-3,
        batch_size=64,
        pretrain_updates=200,
        updates_per_step=2,
        lambda_e=1000.0,
        lambda_ac=500.0,
        total_env_steps=2000,
        checkpoint_every_episodes=0,
        tensorboard=False,
        torch_threads=1,
    )


PRESETS = {"paper": paper, "fast": fast}

#: Named variants: the paper's full method, its baselines and each single ablation.
VARIANTS: dict[str, dict[str, Any]] = {
    "edriad": {},
    "bc_only": {"bc_only": True},
    "baseline": {
        "use_pretraining": False,
        "use_bc": False,
        "use_classification": False,
        "use_progress": False,
        "use_negative_demos": False,
    },
    "no_bc": {"use_bc": False},
    "no_classification": {"use_classification": False},
    "no_progress": {"use_progress": False},
    "no_negative_demos": {"use_negative_demos": False},
    "no_pretraining": {"use_pretraining": False},
    "plain_td": {"distributional": False},
}


def with_variant(config: EDRIADConfig, variant: str) -> EDRIADConfig:
    """``config`` with the switches of a named variant (see :data:`VARIANTS`) applied."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; choose one of {sorted(VARIANTS)}")
    return config.replace(**VARIANTS[variant])
