"""The ``xekbc_ibc`` policy: an energy over (state, joint step) minimised at every control step.

It works in the normalised units its pre-processor produces (``processor_xekbc_ibc``): the batch holds
the normalised q_t, the normalised velocity (or, frame by frame, q_t in velocity units, whose
difference to the previous call's is the velocity), the normalised joint step as the action, and the
normalised mean step. ``select_action`` returns a normalised joint step; the post-processor turns it
into the absolute joint target q_t + a*, clipped to the joint limits.
"""

from __future__ import annotations

from pathlib import Path

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor

from lerobot_xekbc.datasets.reader import EMBODIMENT, TIMESTAMP
from lerobot_xekbc.ebm import EnergyMLP, QuadraticEnergy, SamplerConfig, WellsEnergy, info_nce_loss
from lerobot_xekbc.ebm.denormals import flush_denormals
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.outputs import write_text
from lerobot_xekbc.policy.action_search import energy_minimum, search
from lerobot_xekbc.policy.configuration_xekbc_ibc import XekbcIBCConfig
from lerobot_xekbc.policy.model_card import model_card
from lerobot_xekbc.policy.processor_steps import MEAN_STEP, OBS_PREVIOUS_STATE, OBS_SCALED_STATE, OBS_VELOCITY
from lerobot_xekbc.policy.weight_average import WeightAverage

LEGACY_BUFFERS = ("state_low", "state_high", "velocity_scale", "action_low", "action_high", "action_mean")


class UnprocessedBatchError(XekbcError, KeyError):
    """A batch reached the policy without passing through its pre-processor."""

    def __str__(self) -> str:
        return str(self.args[0])


class LegacyCheckpointError(XekbcError, ValueError):
    """A checkpoint from before the statistics moved into the processors."""


def make_energy(config: XekbcIBCConfig, dof: int) -> EnergyMLP | QuadraticEnergy | WellsEnergy:
    """The energy network the configuration names, over states of 2 x ``dof`` (and the clock and the
    embodiment vector, when it takes them) and steps of ``dof``."""
    state_dim = 2 * dof + int(config.clock_input) + config.embodiment_dim
    if config.energy == "wells":
        return WellsEnergy(
            state_dim,
            dof,
            config.energy_modes,
            config.hidden_dim,
            config.num_layers,
            config.leaky_relu_slope,
            config.quadratic_log_precision,
        )
    if config.energy == "quadratic":
        return QuadraticEnergy(
            state_dim,
            dof,
            config.hidden_dim,
            config.num_layers,
            config.leaky_relu_slope,
            config.quadratic_log_precision,
        )
    return EnergyMLP(state_dim, dof, config.hidden_dim, config.num_layers, config.leaky_relu_slope)


def _require(batch: dict[str, Tensor], key: str) -> Tensor:
    if key not in batch:
        raise UnprocessedBatchError(
            f"xekbc_ibc: the batch has no '{key}'; pass it through the policy's pre-processor "
            "(make_pre_post_processors)"
        )
    return batch[key]


class XekbcIBCPolicy(PreTrainedPolicy):
    """Implicit behavioral cloning on joint positions (paper §3.4.2)."""

    config_class = XekbcIBCConfig
    name = "xekbc_ibc"

    def __init__(
        self, config: XekbcIBCConfig, dataset_stats: dict | None = None, dataset_meta=None, **kwargs
    ) -> None:  # noqa: ANN001
        """The energy network only: LeRobot's ``dataset_stats`` and ``dataset_meta`` are accepted and
        unused, since the statistics belong to the processors (which also resolve an unset velocity
        span from the dataset: ``XekbcIBCConfig.follow_dataset``)."""
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.energy = make_energy(config, config.robot_state_feature.shape[0])
        # With ``ema_decay``, the average of the energy's weights that inference searches.
        self.weight_average = (
            None if config.ema_decay is None else WeightAverage(self.energy, config.ema_decay)
        )
        self._scaled_history: list[Tensor] = []
        self._previous_step: Tensor | None = None
        self._calls = 0
        self._generator: torch.Generator | None = None

    # training -----------------------------------------------------------------------------------
    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """InfoNCE of the demonstrated joint step against the configured counter-examples (eq. 28)."""
        if self.training:
            # The trainer runs backward outside this call, so a training process flushes subnormals
            # for good (see lerobot_xekbc.ebm.denormals); evaluation and inference leave it as found.
            torch.set_flush_denormal(True)
        mean_step = _require(batch, MEAN_STEP)
        position = _require(batch, OBS_STATE)
        if OBS_VELOCITY not in batch:
            raise UnprocessedBatchError(
                "xekbc_ibc: the training batch has no previous state q_(t-1): the dataset has no "
                f"'{OBS_PREVIOUS_STATE}' column (datasets written by `xekbc build-dataset` have it); for "
                "another LeRobot dataset pass --policy.previous_state=window"
                if self.config.previous_state == "column"
                else "xekbc_ibc: the training batch has no previous state q_(t-1); with "
                "--policy.previous_state=window, observation.state must come as a two-frame window"
            )
        state = self._state(batch, position, batch[OBS_VELOCITY] / self.config.velocity_span)
        positive = batch[ACTION]
        if positive.ndim == 3:
            positive = positive[:, 0]
        ones = torch.ones_like(positive[0])
        c = self.config
        proposal = c.counter_examples.proposal(
            c.num_negatives,
            positive,
            -ones,
            ones,
            lambda: energy_minimum(self.energy, state, mean_step, c.sigma, c.sigma_shrink),
        )
        negatives = proposal.sample(positive.shape[0], c.num_negatives)
        candidates = torch.cat((positive.unsqueeze(1), negatives), dim=1)
        energies = self.energy(state, candidates)
        log_proposal = proposal.log_density(candidates, c.num_negatives) if proposal.corrected else None
        loss = info_nce_loss(energies[:, 0], energies[:, 1:], reduction=reduction, log_proposal=log_proposal)
        value = loss.mean() if reduction == "none" else loss
        return loss, {"info_nce": float(value.detach())}

    def update(self) -> None:
        """After an optimiser step (``lerobot-train`` calls it after every one): with ``ema_decay``,
        the weight average takes in the weights that step left."""
        if self.weight_average is not None:
            self.weight_average.update(self.energy)

    def _state(
        self, batch: dict[str, Tensor], position: Tensor, velocity: Tensor, seconds: Tensor | None = None
    ) -> Tensor:
        """The energy's state: normalised q_t and velocity, then the clock at ``seconds`` (B,) and the
        embodiment vector if it takes them."""
        parts = [position, velocity]
        if self.config.clock_input:
            if seconds is None:
                seconds = _require(batch, TIMESTAMP)
            parts.append(self.config.clock(seconds.reshape(-1)).to(position.dtype))
        if self.config.embodiment_dim:
            body = _require(batch, EMBODIMENT).to(position.dtype)
            if body.ndim == 3:  # a two-frame window: the body is the same in both
                body = body[:, -1]
            parts.append(body)
        return torch.cat(parts, dim=-1)

    # inference ----------------------------------------------------------------------------------
    @property
    def inference_energy(self) -> torch.nn.Module:
        """The energy ``select_action`` minimises: the weights' average with ``ema_decay``, else the
        trained weights themselves."""
        return self.energy if self.weight_average is None else self.weight_average.average

    def reset(self) -> None:
        """Forget the previous frame and step (new episode) and renew the search's seed."""
        self._scaled_history = []
        self._previous_step = None
        self._calls = 0
        if self.config.inference_seed is not None:
            device = next(self.energy.parameters()).device
            self._generator = torch.Generator(device=device).manual_seed(self.config.inference_seed)

    def _sampler(self) -> SamplerConfig:
        c = self.config
        return SamplerConfig(
            c.inference_samples, c.inference_iterations, c.sigma, c.sigma_shrink, c.softmax_temperature
        )

    def _remembered_velocity(self, scaled: Tensor) -> Tensor:
        """Records q_t (in velocity units) and returns (q_t - q_(t-k)) / k from the frames of the
        previous calls, the episode's first frame standing in for the frames before it (as LeRobot
        pads a window)."""
        history = self._scaled_history
        if history and history[-1].shape != scaled.shape:
            history.clear()
        history.append(scaled.clone())
        frames = self.config.velocity_span
        del history[: max(len(history) - frames - 1, 0)]
        return (scaled - history[0]) / frames

    @torch.no_grad()
    @flush_denormals()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:  # noqa: ANN003
        """The normalised joint step argmin_a E(s_t, a) (B, A); with a single frame per call, the
        velocity is taken from the frame ``velocity_frames`` calls before, and the clock (with
        ``clock_input``) from the calls since ``reset()``, unless the batch holds each row's
        ``timestamp`` (frames of a dataset)."""
        mean_step = _require(batch, MEAN_STEP)
        position = _require(batch, OBS_STATE)
        scaled = _require(batch, OBS_SCALED_STATE)
        if self._generator is None and self.config.inference_seed is not None:
            self.reset()
        remembered = self._remembered_velocity(scaled)
        velocity = batch.get(OBS_VELOCITY)
        velocity = remembered if velocity is None else velocity / self.config.velocity_span
        seconds = None
        if self.config.clock_input and TIMESTAMP not in batch:  # frame by frame: the calls since reset()
            seconds = self.config.frame_seconds(
                torch.full((position.shape[0],), self._calls, device=position.device)
            )
        self._calls += 1
        state = self._state(batch, position, velocity, seconds)
        previous_step = self._previous_step
        if previous_step is not None and previous_step.shape[0] != state.shape[0]:
            previous_step = None
        step = search(
            self.config.inference,
            self.inference_energy,
            state,
            mean_step,
            self._sampler(),
            self._generator,
            self.config.inference_dtype,
            self.config.inference_start,
            previous_step,
        )
        if self.config.inference_start == "previous_step":
            self._previous_step = step.clone()
        return step

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:  # noqa: ANN003
        """A one-step chunk (B, 1, A)."""
        return self.select_action(batch, **kwargs).unsqueeze(1)

    def get_optim_params(self):  # noqa: ANN201
        return self.parameters()

    # checkpoints --------------------------------------------------------------------------------
    @classmethod
    def _load_as_safetensor(cls, model, model_file: str, map_location: str, strict: bool):  # noqa: ANN001, ANN206
        """LeRobot's loading, refusing a checkpoint whose statistics are buffers of the model."""
        from safetensors import safe_open

        with safe_open(model_file, framework="pt") as stored:
            legacy = [key for key in stored.keys() if key in LEGACY_BUFFERS]  # noqa: SIM118
        if legacy:
            folder = Path(model_file).parent
            raise LegacyCheckpointError(
                f"{model_file}: an xekbc_ibc checkpoint that keeps its statistics in the model; convert it "
                f"with `python -m lerobot_xekbc.policy.migration {folder} NEW_FOLDER`"
            )
        return super()._load_as_safetensor(model, model_file, map_location, strict)

    def _save_pretrained(self, save_directory: Path, state_dict: dict[str, Tensor] | None = None) -> None:
        """LeRobot's files, and the policy's model card as ``README.md`` (what ``push_to_hub`` uploads)."""
        super()._save_pretrained(save_directory, state_dict=state_dict)
        card = model_card(self.config, None, self.config.license, self.config.tags)
        write_text(Path(save_directory) / "README.md", str(card))

    def generate_model_card(self, dataset_repo_id: str, model_type: str, license: str | None, tags, **kwargs):  # noqa: ANN001, ANN003, ANN201, A002
        """The policy's own Hub card: how to install the plugin and what the policy expects."""
        return model_card(
            self.config, dataset_repo_id, license, tags, kwargs.get("cfg"), kwargs.get("dataset_meta")
        )
