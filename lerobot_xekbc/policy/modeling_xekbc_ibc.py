"""The ``xekbc_ibc`` policy: an energy over (state, joint step) minimised at every control step."""

from __future__ import annotations

import json
import logging
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor

from lerobot_xekbc.ebm import (
    EnergyMLP,
    QuadraticEnergy,
    SamplerConfig,
    importance_sampling,
    info_nce_loss,
    softmax_resampling,
)
from lerobot_xekbc.ebm.denormals import flush_denormals
from lerobot_xekbc.ebm.loss import (
    batch_counter_examples,
    centred_counter_examples,
    centred_proposal_log_density,
    proposal_log_density,
    uniform_counter_examples,
)
from lerobot_xekbc.policy.configuration_xekbc_ibc import XekbcIBCConfig

logger = logging.getLogger(__name__)
PROVENANCE_FILE = "meta/xekbc.json"
NOISE_BOUND_SIGMAS = 3.0
# Algorithm 2 as it finds the centre of the model counter-examples of an MLP energy during training.
MODEL_SEARCH = SamplerConfig(samples=64, iterations=2)


def _episode_arrays(root: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """observation.state, action and episode_index of every frame of a local dataset, or None."""
    import pyarrow.parquet as pq

    files = sorted((root / "data").glob("*/*.parquet"))
    if not files:
        return None
    states, actions, episodes = [], [], []
    for file in files:
        table = pq.read_table(file, columns=[OBS_STATE, ACTION, "episode_index"])
        states.append(np.stack(table.column(OBS_STATE).to_numpy(zero_copy_only=False)))
        actions.append(np.stack(table.column(ACTION).to_numpy(zero_copy_only=False)))
        episodes.append(table.column("episode_index").to_numpy())
    return np.concatenate(states), np.concatenate(actions), np.concatenate(episodes)


class XekbcIBCPolicy(PreTrainedPolicy):
    """Implicit behavioral cloning on joint positions (paper §3.4.2)."""

    config_class = XekbcIBCConfig
    name = "xekbc_ibc"

    def __init__(
        self, config: XekbcIBCConfig, dataset_stats: dict | None = None, dataset_meta=None, **kwargs
    ) -> None:  # noqa: ANN001
        super().__init__(config)
        config.validate_features()
        self.config = config
        dof = config.robot_state_feature.shape[0]
        if config.energy == "quadratic":
            self.energy = QuadraticEnergy(
                2 * dof,
                dof,
                config.hidden_dim,
                config.num_layers,
                config.leaky_relu_slope,
                config.quadratic_log_precision,
            )
        else:
            self.energy = EnergyMLP(
                2 * dof, dof, config.hidden_dim, config.num_layers, config.leaky_relu_slope
            )
        # Statistics of the training data (saved with the checkpoint).
        self.register_buffer("state_low", -torch.ones(dof))
        self.register_buffer("state_high", torch.ones(dof))
        self.register_buffer("velocity_scale", torch.ones(dof))
        self.register_buffer("action_low", -torch.ones(dof))
        self.register_buffer("action_high", torch.ones(dof))
        self.register_buffer("action_mean", torch.zeros(dof))
        self.register_buffer("joint_lower", torch.full((dof,), -torch.inf))
        self.register_buffer("joint_upper", torch.full((dof,), torch.inf))
        self._previous_state: Tensor | None = None
        self._generator: torch.Generator | None = None
        if dataset_meta is not None or dataset_stats is not None:
            self._fit_statistics(dataset_meta, dataset_stats)

    # statistics ---------------------------------------------------------------------------------
    def _fit_statistics(self, dataset_meta, dataset_stats: dict | None) -> None:  # noqa: ANN001
        """Bounds of q, of q_t - q_(t-1) and of the joint steps a_t, from the training data."""
        root = (
            Path(dataset_meta.root)
            if dataset_meta is not None and getattr(dataset_meta, "root", None)
            else None
        )
        arrays = _episode_arrays(root) if root is not None and root.is_dir() else None
        margin = self.config.bound_margin
        if arrays is not None:
            state, action, episode = arrays
            step = action - state
            same_episode = episode[1:] == episode[:-1]
            velocity = (state[1:] - state[:-1])[same_episode]
            low, high = state.min(axis=0), state.max(axis=0)
            step_low, step_high = step.min(axis=0), step.max(axis=0)
            velocity_scale = np.abs(velocity).max(axis=0) if len(velocity) else np.abs(step).max(axis=0)
            self.action_mean.copy_(torch.as_tensor(step.mean(axis=0), dtype=torch.float32))
        elif dataset_stats is not None and OBS_STATE in dataset_stats:
            logger.warning(
                "xekbc_ibc: dataset frames not readable; joint-step bounds estimated from the state range"
            )
            low = np.asarray(dataset_stats[OBS_STATE]["min"], dtype=np.float64)
            high = np.asarray(dataset_stats[OBS_STATE]["max"], dtype=np.float64)
            step_high = 0.1 * (high - low)
            step_low, velocity_scale = -step_high, step_high
        else:
            return
        # Perturbed states and the steps back from them lie up to NOISE_BOUND_SIGMAS x state_noise_std
        # further out; a joint the data never moves still gets that much room (and a velocity scale of
        # one standard deviation), so that the noise does not blow up its normalised value.
        sigma = self.config.state_noise_std
        reach = NOISE_BOUND_SIGMAS * sigma
        span = np.maximum(high - low, max(2 * reach, 1e-6))
        step_span = np.maximum(step_high - step_low, 1e-6)
        middle = (high + low) / 2
        self.state_low.copy_(torch.as_tensor(middle - (0.5 + margin) * span, dtype=torch.float32))
        self.state_high.copy_(torch.as_tensor(middle + (0.5 + margin) * span, dtype=torch.float32))
        self.velocity_scale.copy_(
            torch.as_tensor(np.maximum(velocity_scale, max(sigma, 1e-6)), dtype=torch.float32)
        )
        self.action_low.copy_(torch.as_tensor(step_low - margin * step_span - reach, dtype=torch.float32))
        self.action_high.copy_(torch.as_tensor(step_high + margin * step_span + reach, dtype=torch.float32))
        limits = self._joint_limits(root)
        if limits is not None:
            self.joint_lower.copy_(torch.as_tensor(limits[0], dtype=torch.float32))
            self.joint_upper.copy_(torch.as_tensor(limits[1], dtype=torch.float32))

    def _joint_limits(self, root: Path | None) -> tuple[list[float], list[float]] | None:
        """The robot's joint limits when the dataset states them (``meta/xekbc.json``)."""
        if root is None or not (root / PROVENANCE_FILE).is_file():
            return None
        meta = json.loads((root / PROVENANCE_FILE).read_text())
        limits = meta.get("joint_limits", {})
        names = self.config.robot_state_feature
        lower, upper = limits.get("lower"), limits.get("upper")
        if lower is None or upper is None or len(lower) != names.shape[0]:
            return None
        return [v if v is not None else -np.inf for v in lower], [
            v if v is not None else np.inf for v in upper
        ]

    @property
    def knows_joint_limits(self) -> bool:
        return bool(torch.isfinite(self.joint_lower).any() or torch.isfinite(self.joint_upper).any())

    # normalisation ------------------------------------------------------------------------------
    def _state(self, q: Tensor, q_previous: Tensor) -> Tensor:
        q_n = 2 * (q - self.state_low) / (self.state_high - self.state_low) - 1
        return torch.cat((q_n, (q - q_previous) / self.velocity_scale), dim=-1)

    def _normalise_step(self, step: Tensor) -> Tensor:
        return 2 * (step - self.action_low) / (self.action_high - self.action_low) - 1

    def _denormalise_step(self, step_n: Tensor) -> Tensor:
        return self.action_low + (step_n + 1) * (self.action_high - self.action_low) / 2

    @staticmethod
    def _window(state: Tensor) -> tuple[Tensor, Tensor]:
        if state.ndim == 3:
            return state[:, -1], state[:, 0]
        return state, state

    # training -----------------------------------------------------------------------------------
    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """InfoNCE of the demonstrated joint step against counter-examples (eq. 28)."""
        if self.training:
            # The trainer runs backward outside this call, so a training process flushes subnormals
            # for good (see lerobot_xekbc.ebm.denormals); evaluation and inference leave it as found.
            torch.set_flush_denormal(True)
        q, q_previous = self._window(batch[OBS_STATE])
        action = batch[ACTION]
        if action.ndim == 3:
            action = action[:, 0]
        if self.training and self.config.state_noise_std > 0:
            # Both frames are perturbed independently and the target stays q_(t+1): the step back to
            # the demonstration is learned from an off-path q_t, and from a velocity that disagrees.
            sigma = self.config.state_noise_std
            q, q_previous = q + sigma * torch.randn_like(q), q_previous + sigma * torch.randn_like(q_previous)
        state = self._state(q, q_previous)
        positive = self._normalise_step(action - q).unsqueeze(1)
        ones = torch.ones_like(positive[0, 0])
        c = self.config
        local = int(round(c.local_negative_fraction * c.num_negatives))
        from_batch = int(round(c.batch_negative_fraction * c.num_negatives))
        from_model = int(round(c.model_negative_fraction * c.num_negatives))
        negatives = [
            uniform_counter_examples(
                q.shape[0], c.num_negatives - local - from_batch - from_model, -ones, ones
            )
        ]
        if local:
            negatives.append(
                centred_counter_examples(positive[:, 0], local, c.local_negative_std, -ones, ones)
            )
        if from_batch:
            sources = positive[:, 0]
            negatives.append(
                batch_counter_examples(sources, q.shape[0], from_batch, c.batch_negative_std, -ones, ones)
            )
        if from_model:
            centre = self._energy_minimum(state, ones)
            negatives.append(centred_counter_examples(centre, from_model, c.model_negative_std, -ones, ones))
        candidates = torch.cat((positive, *negatives), dim=1)
        energies = self.energy(state, candidates)
        log_proposal = None
        if from_batch:
            with torch.no_grad():
                log_proposal = proposal_log_density(
                    candidates, sources, from_batch / c.num_negatives, c.batch_negative_std, -ones, ones
                )
        elif from_model:
            log_proposal = centred_proposal_log_density(
                candidates, centre, from_model / c.num_negatives, c.model_negative_std, -ones, ones
            )
        loss = info_nce_loss(energies[:, 0], energies[:, 1:], reduction=reduction, log_proposal=log_proposal)
        value = loss.mean() if reduction == "none" else loss
        return loss, {"info_nce": float(value.detach())}

    @torch.no_grad()
    def _energy_minimum(self, state: Tensor, ones: Tensor) -> Tensor:
        """Where E(s, .) is lowest now (B, A), normalised: mu(s) of the quadratic energy, or a short
        Algorithm 2 (``MODEL_SEARCH``) over the MLP energy from the mean step and uniform candidates."""
        if isinstance(self.energy, QuadraticEnergy):
            return torch.maximum(torch.minimum(self.energy.minimum(state), ones), -ones)
        start = self._first_population(state.shape[0], MODEL_SEARCH.samples, ones)
        search = replace(MODEL_SEARCH, sigma=self.config.sigma, shrink=self.config.sigma_shrink)
        return importance_sampling(self.energy, state, start, -ones, ones, search)

    def _first_population(
        self, batch: int, count: int, ones: Tensor, generator: torch.Generator | None = None
    ) -> Tensor:
        """Algorithm 2's starting candidates (batch, count, A): the mean demonstrated step, then uniform ones."""
        candidates = uniform_counter_examples(batch, count, -ones, ones, generator)
        candidates[:, 0] = self._normalise_step(self.action_mean)
        return candidates

    # inference ----------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the previous state (new episode)."""
        self._previous_state = None
        if self.config.inference_seed is not None:
            self._generator = torch.Generator(device=self.state_low.device).manual_seed(
                self.config.inference_seed
            )

    def _sampler(self) -> SamplerConfig:
        c = self.config
        return SamplerConfig(
            c.inference_samples, c.inference_iterations, c.sigma, c.sigma_shrink, c.softmax_temperature
        )

    @torch.no_grad()
    @flush_denormals()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:  # noqa: ANN003
        """The next absolute joint target (B, A): q_t + argmin_a E(s_t, a), clipped to the joint
        limits when the training data stated them."""
        state = batch[OBS_STATE]
        if state.ndim == 3:
            q, q_previous = self._window(state)
        else:
            q = state
            previous = self._previous_state
            q_previous = previous if previous is not None and previous.shape == q.shape else q
        self._previous_state = q.clone()
        if self._generator is None and self.config.inference_seed is not None:
            self.reset()
            self._previous_state = q.clone()
        s = self._state(q, q_previous)
        ones = torch.ones(q.shape[-1], device=q.device, dtype=q.dtype)
        candidates = self._first_population(q.shape[0], self.config.inference_samples, ones, self._generator)
        minimise = (
            importance_sampling if self.config.inference == "importance_sampling" else softmax_resampling
        )
        step_n = minimise(self.energy, s, candidates, -ones, ones, self._sampler(), self._generator)
        target = q + self._denormalise_step(step_n)
        if self.config.clip_to_joint_limits and self.knows_joint_limits:
            target = torch.maximum(torch.minimum(target, self.joint_upper), self.joint_lower)
        return target

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:  # noqa: ANN003
        """A one-step chunk (B, 1, A)."""
        return self.select_action(batch, **kwargs).unsqueeze(1)

    def get_optim_params(self):  # noqa: ANN201
        return self.parameters()
