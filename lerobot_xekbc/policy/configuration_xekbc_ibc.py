"""Configuration of the ``xekbc_ibc`` policy: everything a training run needs."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamConfig
from lerobot.utils.constants import ACTION, OBS_STATE

INFERENCE_METHODS = ("importance_sampling", "softmax_resampling")


@PreTrainedConfig.register_subclass("xekbc_ibc")
@dataclass
class XekbcIBCConfig(PreTrainedConfig):
    """Implicit behavioral cloning of joint motion (paper §3.4.2, eq. 31).

    State s_t = (q_t, q_t - q_(t-1)) from a two-frame observation window, action
    a_t = q_(t+1) - q_t from the dataset's absolute actions; the energy E(s, a) is an MLP with
    Leaky ReLU trained with InfoNCE against ``num_negatives`` uniform counter-examples inside the
    action bounds, which are learned from the training data (``bound_margin`` of their range added
    on each side) and saved with the checkpoint. ``local_negative_fraction`` of the counter-examples
    can instead be drawn around the demonstrated step (normal, ``local_negative_std`` in the
    normalised [-1, 1] action box): uniform counter-examples in a 5-7-D box lie far from the
    positive, which leaves the energy blunt near it. ``batch_negative_fraction`` of them are the
    demonstrated steps of other frames of the batch (moved by ``batch_negative_std``, normalised),
    so that telling a state's step from the others' takes the state; InfoNCE then subtracts the log
    of their proposal density from every logit, so the energy still models p(a|s) and its minimum
    is not pushed away from the common steps. ``state_noise_std`` (rad) perturbs
    q_t and q_(t-1) independently during training while the target stays the demonstrated q_(t+1),
    so the policy learns the step back toward the demonstration from off-path states and not to
    trust a velocity that disagrees with them; fed its own actions, it drifts away otherwise (the
    action bounds widen by three standard deviations to hold those steps). Inference minimises E by Algorithm 2
    (``importance_sampling``) or IBC's ``softmax_resampling``. Paper values: lr 1e-3, batch 256,
    128 negatives, sigma 0.3, k 0.4.

    The policy normalises internally with statistics of the training data, so LeRobot's
    processors pass states and actions through unchanged (IDENTITY).
    """

    n_obs_steps: int = 2
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {"STATE": NormalizationMode.IDENTITY, "ACTION": NormalizationMode.IDENTITY}
    )
    # Energy network.
    hidden_dim: int = 256
    num_layers: int = 4
    leaky_relu_slope: float = 0.01
    # InfoNCE.
    num_negatives: int = 128
    bound_margin: float = 0.05
    local_negative_fraction: float = 0.0
    local_negative_std: float = 0.1
    batch_negative_fraction: float = 0.0
    batch_negative_std: float = 0.05
    state_noise_std: float = 0.01
    # Inference (Algorithm 2).
    inference: str = "importance_sampling"
    inference_samples: int = 256
    inference_iterations: int = 3
    sigma: float = 0.3
    sigma_shrink: float = 0.4
    softmax_temperature: float = 1.0
    inference_seed: int | None = None
    clip_to_joint_limits: bool = True
    # Optimiser.
    optimizer_lr: float = 1e-3
    optimizer_weight_decay: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.n_obs_steps != 2:
            raise ValueError(f"xekbc_ibc uses a two-frame observation window (q_t, q_t - q_(t-1)); n_obs_steps={self.n_obs_steps}")
        if self.inference not in INFERENCE_METHODS:
            raise ValueError(f"inference must be one of {INFERENCE_METHODS}, got '{self.inference}'")
        if not 0.0 <= self.local_negative_fraction <= 1.0:
            raise ValueError(f"local_negative_fraction must be in [0, 1], got {self.local_negative_fraction}")
        if not 0.0 <= self.batch_negative_fraction <= 1.0:
            raise ValueError(f"batch_negative_fraction must be in [0, 1], got {self.batch_negative_fraction}")
        if self.batch_negative_fraction > 0 and self.local_negative_fraction > 0:
            raise ValueError("batch_negative_fraction and local_negative_fraction cannot both be set: the InfoNCE "
                             "correction covers uniform and batch counter-examples only")  # fmt: skip
        if self.batch_negative_fraction > 0 and self.batch_negative_std <= 0:
            raise ValueError(f"batch_negative_std must be positive, got {self.batch_negative_std}")
        if self.num_negatives < 1 or self.inference_samples < 2 or self.inference_iterations < 1:
            raise ValueError("num_negatives >= 1, inference_samples >= 2 and inference_iterations >= 1 are required")

    @property
    def observation_delta_indices(self) -> list[int]:
        return [-1, 0]

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(lr=self.optimizer_lr, weight_decay=self.optimizer_weight_decay)

    def get_scheduler_preset(self) -> None:
        return None

    def validate_features(self) -> None:
        """observation.state and action must be joint positions of one size."""
        state, action = self.input_features.get(OBS_STATE), self.output_features.get(ACTION)
        if state is None or action is None:
            raise ValueError(
                f"xekbc_ibc needs '{OBS_STATE}' among the inputs and '{ACTION}' among the outputs; got inputs "
                f"{sorted(self.input_features)} and outputs {sorted(self.output_features)}"
            )
        if tuple(state.shape) != tuple(action.shape) or len(state.shape) != 1:
            raise ValueError(
                f"xekbc_ibc needs '{OBS_STATE}' and '{ACTION}' to be joint positions of one size; got {state.shape} "
                f"and {action.shape}"
            )
