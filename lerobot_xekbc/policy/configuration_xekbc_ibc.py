"""Configuration of the ``xekbc_ibc`` policy: everything a training run needs."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamConfig
from lerobot.utils.constants import ACTION, OBS_STATE

INFERENCE_METHODS = ("importance_sampling", "softmax_resampling")
ENERGY_FORMS = ("mlp", "quadratic")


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
    is not pushed away from the common steps. ``model_negative_fraction`` of them are drawn around
    the energy's current minimum for the state (normal, ``model_negative_std``, normalised), with
    the same correction: where the model puts its mass, so the loss does not saturate once the
    uniform ones all score far above the demonstrated step. ``state_noise_std`` (rad) perturbs
    q_t and q_(t-1) independently during training while the target stays the demonstrated q_(t+1),
    so the policy learns the step back toward the demonstration from off-path states and not to
    trust a velocity that disagrees with them; fed its own actions, it drifts away otherwise (the
    action bounds widen by three standard deviations to hold those steps). ``energy`` is the paper's
    ``"mlp"`` over (s, a) (eq. 32), or ``"quadratic"``: 1/2 sum_j exp(l_j) (a_j - mu_j(s))^2 with mu
    the same MLP over s alone and learned log-precisions l (initial value
    ``quadratic_log_precision``), whose minimum follows the state as a network output does, with one
    mode per state. Inference minimises E by Algorithm 2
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
    energy: str = "mlp"
    hidden_dim: int = 256
    num_layers: int = 4
    leaky_relu_slope: float = 0.01
    quadratic_log_precision: float = 3.0
    # InfoNCE.
    num_negatives: int = 128
    bound_margin: float = 0.05
    local_negative_fraction: float = 0.0
    local_negative_std: float = 0.1
    batch_negative_fraction: float = 0.0
    batch_negative_std: float = 0.05
    model_negative_fraction: float = 0.0
    model_negative_std: float = 0.15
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
            raise ValueError(
                f"xekbc_ibc uses a two-frame observation window (q_t, q_t - q_(t-1)); n_obs_steps={self.n_obs_steps}"
            )
        if self.inference not in INFERENCE_METHODS:
            raise ValueError(f"inference must be one of {INFERENCE_METHODS}, got '{self.inference}'")
        if self.energy not in ENERGY_FORMS:
            raise ValueError(f"energy must be one of {ENERGY_FORMS}, got '{self.energy}'")
        fractions = {
            "local_negative_fraction": self.local_negative_fraction,
            "batch_negative_fraction": self.batch_negative_fraction,
            "model_negative_fraction": self.model_negative_fraction,
        }
        for name, value in fractions.items():
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value}")
        chosen = [name for name, value in fractions.items() if value > 0]
        if len(chosen) > 1:
            raise ValueError(
                f"{' and '.join(chosen)} cannot both be set: each InfoNCE correction covers uniform "
                "counter-examples and one other kind"
            )
        if self.batch_negative_fraction > 0 and self.batch_negative_std <= 0:
            raise ValueError(f"batch_negative_std must be positive, got {self.batch_negative_std}")
        if self.model_negative_fraction > 0 and self.model_negative_std <= 0:
            raise ValueError(f"model_negative_std must be positive, got {self.model_negative_std}")
        if self.num_negatives < 1 or self.inference_samples < 2 or self.inference_iterations < 1:
            raise ValueError(
                "num_negatives >= 1, inference_samples >= 2 and inference_iterations >= 1 are required"
            )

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
