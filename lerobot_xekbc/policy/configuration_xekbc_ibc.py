"""Configuration of the ``xekbc_ibc`` policy: everything a training run needs."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamConfig
from lerobot.optim.schedulers import CosineDecayWithWarmupSchedulerConfig
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor

from lerobot_xekbc.datasets.reader import EMBODIMENT
from lerobot_xekbc.ebm.precision import warn_if_bfloat16_is_emulated
from lerobot_xekbc.kinematics.guard import DEFAULT_MARGIN_M
from lerobot_xekbc.policy.action_search import EXACT_MINIMUM, PRECISIONS, STARTS
from lerobot_xekbc.policy.counter_examples import CounterExampleConfig, UniformCounterExamples

INFERENCE_METHODS = ("importance_sampling", "softmax_resampling", EXACT_MINIMUM)
PREVIOUS_STATE_SOURCES = ("column", "window")
ENERGY_FORMS = ("mlp", "quadratic", "wells")
LR_SCHEDULES = ("constant", "cosine")
# Steps LeRobot's cosine schedule is stated over; it shrinks them to the run's own ``--steps``.
COSINE_DECAY_STEPS = 10**9
INFERENCE_DTYPES = tuple(PRECISIONS)
INFERENCE_STARTS = STARTS


@PreTrainedConfig.register_subclass("xekbc_ibc")
@dataclass
class XekbcIBCConfig(PreTrainedConfig):
    """Configuration of implicit behavioral cloning of joint motion (paper §3.4.2, eq. 31).

    State s_t = (q_t, (q_t - q_(t-n)) / n), n = ``velocity_frames`` (1: the paper's q_t - q_(t-1)),
    action the joint step a_t = q_(t+1) - q_t (the dataset's ``action`` is the absolute q_(t+1)); an energy E(s, a) is
    trained with InfoNCE against counter-examples and minimised over a at every control step.
    Paper values are the defaults: lr 1e-3, 128 negatives, sigma 0.3, k 0.4 (batch 256 is the
    trainer's ``--batch_size``).

    ``input_features`` must hold ``observation.state`` and ``output_features`` ``action``, both joint
    positions of one size in the dataset's units: URDF angles (rad), or LeRobot's motor values for a
    dataset built for a card with a ``[lerobot]`` table (the SO-101's degrees and 0..100 gripper).
    Trained on a cross-embodiment dataset (``xekbc build-dataset --merge``), they are the shared
    joint-matrix vector and the energy also takes ``observation.embodiment`` (which robot, its
    aligned joint matrix and limits), so that one model holds every robot's motion. The
    statistics that normalise them live in the pre/post-processors (``processor_xekbc_ibc``), fitted
    from the dataset's LeRobot statistics and units and saved with them.

    Args:
        n_obs_steps: Observation frames per sample; must be 2 (q_(t-1), q_t).
        previous_state: Where a training sample's q_(t-1) comes from: ``"column"``, the dataset's
            ``observation.xekbc_previous_state`` (written by ``xekbc build-dataset``; LeRobot then
            loads single frames, about 10x faster than a window), or ``"window"``, LeRobot's
            two-frame ``delta_timestamps`` window of ``observation.state``, for any LeRobot dataset
            (one recorded on the robot, say). At run time the policy keeps the previous state itself.
        velocity_frames: Frames n the velocity input spans, (q_t - q_(t-n)) / n: n > 1 averages the
            keypoint noise of a slow capture out of the velocity (its displacement grows n-fold over the
            same noise, the training noise's share shrinks n-fold) at the cost of n frames of lag. With
            ``previous_state="column"`` the dataset's column must hold q_(t-n) (``xekbc build-dataset
            --velocity-frames N``, stated in meta/xekbc.json); a window reaches n frames back itself.
            None (the default): the span of the dataset's column when the policy is made for a dataset
            (:meth:`follow_dataset`), 1 for a window or a dataset without one; saved resolved.
        clock_input: Whether the energy also takes the time since the episode's start, t / ``clock_seconds``
            clipped to [0, 1] and mapped onto [-1, 1]: while training each frame's ``timestamp``, at run
            time the calls since ``reset()`` at ``clock_fps``. It carries the motion's phase through a
            turn so slow that the velocity alone lets a rollout slow down with it and stop there
            (docs/policy.md, "A clock through slow turns"); ``xekbc train-config`` turns it on with
            the demo and so101 templates for a dataset whose velocity spans several frames.
        clock_seconds: The span of the clock input (s); None (the default): the dataset's longest
            episode, resolved where the processors are made and saved resolved.
        clock_fps: The rate (Hz) the policy is called at, which turns its calls into the clock's
            seconds; None (the default): the dataset's frame rate, resolved and saved as
            ``clock_seconds`` is.
        normalization_mapping: LeRobot's per-feature normalisation, IDENTITY for every type: the
            policy's own normaliser steps in the processors do the work.
        energy: ``"mlp"``, the paper's MLP over (s, a) with Leaky ReLU (eq. 32), or ``"quadratic"``,
            1/2 sum_j exp(l_j) (a_j - mu_j(s))^2 with mu the same MLP over s alone: its minimum follows
            the state as a network output does, with one mode per state; or ``"wells"``, ``energy_modes``
            such wells, placed and weighted by one MLP of the state (-log sum_k exp(w_k(s) - the k-th
            well's quadratic)): the quadratic energy's precision with several modes per state.
        energy_modes: Wells of the ``"wells"`` energy.
        hidden_dim: Width of every hidden layer of the energy's MLP.
        num_layers: Number of hidden layers of the energy's MLP.
        leaky_relu_slope: Negative slope of the Leaky ReLU activations.
        quadratic_log_precision: Initial log-precision l_j of every joint of the quadratic (and
            wells) energy.
        num_negatives: Counter-examples per training sample in InfoNCE (eqs. 26-28).
        bound_margin: Share of the demonstrated step range (and state range) added on each side of the
            normalised action box (and state range); IBC's uniform_boundary_buffer.
        counter_examples: Which proposal draws the counter-examples (``type``: ``uniform``, ``local``,
            ``batch`` or ``model``; see ``lerobot_xekbc.policy.counter_examples``), each with its own
            ``fraction`` and ``std``, and corrected by its own log-density where it applies.
        state_noise_std: Standard deviation (rad of the chain joints) of the noise the pre-processor
            adds to q_t and q_(t-1) of training samples, the target staying the demonstrated q_(t+1);
            the step range widens by three of it each side. Converted into the dataset's units per
            entry (degrees: x 180/pi; a gripper entry: that share of its closed..open range, 0.01 -> 1
            of 0..100). 0 turns it off.
        state_noise_fps: The rate ``state_noise_std`` holds at (default 30): at a dataset's rate f
            the noise is ``state_noise_std`` x ``state_noise_fps`` / f, the drift of one control step
            shrinking with the frame's step (0.003 rad at 100 fps, where it makes the line capture
            follow; docs/policy.md, "At other frame rates"). None keeps ``state_noise_std`` at every
            frame rate.
        inference: ``"importance_sampling"`` (the paper's Algorithm 2) or ``"softmax_resampling"``
            (IBC's derivative-free optimiser) to minimise E(s, .) at inference, or ``"minimum"``
            (quadratic and wells energies): the quadratic's closed-form argmin mu(s), or a wells
            energy's centre (the heaviest well's; with ``inference_start="previous_step"`` the well
            of the previous frame's step), kept in the box, with no sampling.
            A search over a cross-embodiment policy's shared vector (9 to 12 entries) ends well short
            of mu(s) (docs/simulation.md); on one robot's 5 to 7 joints it lands on it.
        inference_start: How the search's first candidates are drawn: ``"mean_step"``, uniform in the
            normalised box with the dataset's mean step among them (the paper's "candidates generated
            based on the mean action"), or ``"uniform"``, all uniform (IBC's). An MLP energy whose
            bottom is flat scores the mean step (near zero on a loop) lowest in the first round often
            enough that the search stays near it and the rollout lags; ``"uniform"`` avoids that.
            ``"previous_step"``: half of them around the step selected at the previous frame (that
            step among them), the others uniform; all uniform at an episode's first frame. A warm
            start: where the energy holds two minima equally low, the search stays with the one the
            motion is on instead of picking between them afresh every frame.
        inference_samples: Candidates per round of the inference search (N_sample).
        inference_iterations: Rounds of the inference search (N_iter).
        sigma: Initial standard deviation of the search's perturbations (normalised action units).
        sigma_shrink: Factor k applied to sigma after every round.
        softmax_temperature: Temperature of ``softmax_resampling``'s resampling weights.
        inference_seed: Seed of the search's random numbers, renewed by ``reset()``; None draws from
            torch's global generator.
        inference_dtype: ``"float32"``, or ``"bfloat16"`` to evaluate the search's energies under
            ``torch.autocast`` in bfloat16 (the candidates, the search and the returned step stay in
            float32); fast where the hardware has bfloat16 arithmetic (recent GPUs, CPUs with
            AVX512-BF16 or AMX), emulated and slower on others.
        clip_to_joint_limits: Whether the post-processor clips targets to the robot's joint limits
            (when the dataset states them in ``meta/xekbc.json``), converted into the dataset's units
            (and a gripper entry to its closed..open range).
        clip_to_speed_limits: Whether the post-processor clips each step to what the joint travels in
            one frame of the training data at its speed limit (when the dataset states them): the
            policy steps once per frame, so this holds the speed limits at the training frame rate.
        collision_guard: Whether the post-processor passes each target through the robot card's
            collision guard (``lerobot_xekbc.kinematics.guard``), when the dataset was built for one
            card with collision geometry: inside the joint limits and ``collision_margin`` from the
            floor and between the robot's own links, on a LeRobot follower as in the simulator.
        collision_margin: Clearance (m) the guarded targets keep; finite and >= 0.
        optimizer_lr: Adam's learning rate (the trainer's optimiser preset).
        optimizer_weight_decay: Adam's weight decay.
        lr_schedule: ``"constant"``: ``optimizer_lr`` throughout; ``"cosine"``: LeRobot's cosine
            decay from ``optimizer_lr`` to ``lr_decay_fraction`` of it over the run's steps, whatever
            their number, so that the last updates settle the energy instead of moving it by a
            full-size step (the trainer's scheduler preset).
        lr_decay_fraction: The learning rate at the end of a cosine schedule, as a fraction of
            ``optimizer_lr``; in [0, 1].
        ema_decay: With a value in (0, 1), the policy keeps an exponential moving average of the
            energy's weights, updated after every optimiser step with this decay (the policy's
            ``update``, which ``lerobot-train`` calls; after a short warm-up, ``weight_average``), and
            searches the average at inference: the last weights of a run at
            a constant learning rate are one draw from where the optimiser wanders, their average
            over the last 1 / (1 - decay) steps nearer the middle. None (the default): the last weights.
    """

    n_obs_steps: int = 2
    previous_state: str = "column"
    velocity_frames: int | None = None
    clock_input: bool = False
    clock_seconds: float | None = None
    clock_fps: float | None = None
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {"STATE": NormalizationMode.IDENTITY, "ACTION": NormalizationMode.IDENTITY}
    )
    # Energy network.
    energy: str = "mlp"
    hidden_dim: int = 256
    num_layers: int = 4
    leaky_relu_slope: float = 0.01
    quadratic_log_precision: float = 3.0
    energy_modes: int = 2
    # InfoNCE.
    num_negatives: int = 128
    bound_margin: float = 0.05
    counter_examples: CounterExampleConfig = field(default_factory=UniformCounterExamples)
    state_noise_std: float = 0.01
    state_noise_fps: float | None = 30.0
    # Inference (Algorithm 2).
    inference: str = "importance_sampling"
    inference_start: str = "mean_step"
    inference_samples: int = 256
    inference_iterations: int = 3
    sigma: float = 0.3
    sigma_shrink: float = 0.4
    softmax_temperature: float = 1.0
    inference_seed: int | None = None
    inference_dtype: str = "float32"
    clip_to_joint_limits: bool = True
    clip_to_speed_limits: bool = True
    collision_guard: bool = True
    collision_margin: float = DEFAULT_MARGIN_M
    # Optimiser.
    optimizer_lr: float = 1e-3
    optimizer_weight_decay: float = 0.0
    lr_schedule: str = "constant"
    lr_decay_fraction: float = 0.1
    ema_decay: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.n_obs_steps != 2:
            raise ValueError(
                f"xekbc_ibc uses a two-frame observation window (q_t, q_t - q_(t-1)); n_obs_steps={self.n_obs_steps}"
            )
        if self.previous_state not in PREVIOUS_STATE_SOURCES:
            raise ValueError(
                f"previous_state must be one of {PREVIOUS_STATE_SOURCES}, got '{self.previous_state}'"
            )
        if self.velocity_frames is not None and self.velocity_frames < 1:
            raise ValueError(f"velocity_frames must be >= 1, got {self.velocity_frames}")
        for name in ("clock_seconds", "clock_fps"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number or None, got {value}")
        if self.inference not in INFERENCE_METHODS:
            raise ValueError(f"inference must be one of {INFERENCE_METHODS}, got '{self.inference}'")
        if self.inference_start not in INFERENCE_STARTS:
            raise ValueError(
                f"inference_start must be one of {INFERENCE_STARTS}, got '{self.inference_start}'"
            )
        if self.inference_dtype not in INFERENCE_DTYPES:
            raise ValueError(
                f"inference_dtype must be one of {INFERENCE_DTYPES}, got '{self.inference_dtype}'"
            )
        if str(self.device).startswith("cpu"):
            if self.use_amp:
                warn_if_bfloat16_is_emulated("xekbc_ibc use_amp=true")
            if self.inference_dtype == "bfloat16":
                warn_if_bfloat16_is_emulated("xekbc_ibc inference_dtype=bfloat16")
        if self.energy not in ENERGY_FORMS:
            raise ValueError(f"energy must be one of {ENERGY_FORMS}, got '{self.energy}'")
        if self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"lr_schedule must be one of {LR_SCHEDULES}, got '{self.lr_schedule}'")
        if not 0.0 <= self.lr_decay_fraction <= 1.0:
            raise ValueError(f"lr_decay_fraction must be in [0, 1], got {self.lr_decay_fraction}")
        if self.ema_decay is not None and not 0.0 < self.ema_decay < 1.0:
            raise ValueError(f"ema_decay must be in (0, 1) or None, got {self.ema_decay}")
        if self.inference == EXACT_MINIMUM and self.energy == "mlp":
            raise ValueError(
                "inference 'minimum' is the quadratic or wells energy's own minimum (energy='quadratic' "
                "or 'wells')"
            )
        if self.energy_modes < 1:
            raise ValueError(f"energy_modes must be >= 1, got {self.energy_modes}")
        if isinstance(self.counter_examples, dict):  # as JSON spells it: {"type": ..., options}
            options = dict(self.counter_examples)
            kind = options.pop("type", "uniform")
            if kind not in CounterExampleConfig.get_known_choices():
                raise ValueError(
                    f"counter_examples type must be one of {sorted(CounterExampleConfig.get_known_choices())}, "
                    f"got '{kind}'"
                )
            self.counter_examples = CounterExampleConfig.get_choice_class(kind)(**options)
        if not isinstance(self.counter_examples, CounterExampleConfig):
            raise ValueError(
                f"counter_examples must be one of {sorted(CounterExampleConfig.get_known_choices())}"
            )
        if self.num_negatives < 1 or self.inference_samples < 2 or self.inference_iterations < 1:
            raise ValueError(
                "num_negatives >= 1, inference_samples >= 2 and inference_iterations >= 1 are required"
            )
        if self.state_noise_std < 0 or self.bound_margin < 0:
            raise ValueError("state_noise_std and bound_margin must be >= 0")
        if self.state_noise_fps is not None and not self.state_noise_fps > 0:
            raise ValueError(f"state_noise_fps must be > 0 or None, got {self.state_noise_fps}")
        if not (math.isfinite(self.collision_margin) and self.collision_margin >= 0):
            raise ValueError(
                f"collision_margin must be a finite number of metres >= 0, got {self.collision_margin}"
            )

    @property
    def embodiment_dim(self) -> int:
        """Size of ``observation.embodiment`` among the inputs (a cross-embodiment dataset's body of
        each frame, which the energy takes beside the state), 0 without it."""
        feature = (self.input_features or {}).get(EMBODIMENT)
        return int(feature.shape[0]) if feature is not None else 0

    def follow_dataset(
        self, column_frames: int | None, fps: float | None = None, longest_seconds: float | None = None
    ) -> None:
        """Resolve an unset ``velocity_frames``: the dataset column's span ``column_frames`` (the k of
        its q_(t-k), None without such a column) with ``previous_state="column"``, else 1. A set value is
        kept, and checked against the column where the processors are made. With ``clock_input``, an
        unset ``clock_fps`` and ``clock_seconds`` take the dataset's ``fps`` and ``longest_seconds``."""
        if self.velocity_frames is None:
            column = column_frames if self.previous_state == "column" else None
            self.velocity_frames = column or 1
        if self.clock_input:
            if self.clock_fps is None and fps:
                self.clock_fps = float(fps)
            if self.clock_seconds is None and longest_seconds:
                self.clock_seconds = float(longest_seconds)

    def frame_seconds(self, frames: Tensor) -> Tensor:
        """The time (s) of frame numbers ``frames`` since the episode's start, at ``clock_fps``."""
        if self.clock_fps is None:
            raise ValueError(
                "xekbc_ibc: clock_input needs clock_fps (the dataset's frame rate, resolved where the "
                "processors are made for a dataset); set --policy.clock_fps"
            )
        return frames.float() / self.clock_fps

    def clock(self, seconds: Tensor) -> Tensor:
        """The clock input (..., 1) for times ``seconds`` (...,) since the episode's start."""
        if self.clock_seconds is None:
            raise ValueError(
                "xekbc_ibc: clock_input needs clock_seconds (the dataset's longest episode, resolved "
                "where the processors are made for a dataset); set --policy.clock_seconds"
            )
        share = (seconds.float() / self.clock_seconds).clamp(0.0, 1.0)
        return (2.0 * share - 1.0).unsqueeze(-1)

    def state_noise_at(self, fps: float | None) -> float:
        """The training state noise std (rad) for a dataset at ``fps`` (``state_noise_std`` where the
        rate is unknown or ``state_noise_fps`` is None)."""
        if not fps or self.state_noise_fps is None:
            return self.state_noise_std
        return self.state_noise_std * (self.state_noise_fps / float(fps))

    @property
    def velocity_span(self) -> int:
        """The frames n the velocity spans: ``velocity_frames``, 1 until a dataset resolves it."""
        return self.velocity_frames or 1

    @property
    def observation_delta_indices(self) -> list[int] | None:
        return [-self.velocity_span, 0] if self.previous_state == "window" else None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(lr=self.optimizer_lr, weight_decay=self.optimizer_weight_decay)

    def get_scheduler_preset(self) -> CosineDecayWithWarmupSchedulerConfig | None:
        """None for a constant learning rate; for ``lr_schedule="cosine"`` LeRobot's cosine decay,
        stated over ``COSINE_DECAY_STEPS`` so that its ``build`` fits it to the run's steps."""
        if self.lr_schedule == "constant":
            return None
        return CosineDecayWithWarmupSchedulerConfig(
            num_warmup_steps=0,
            num_decay_steps=COSINE_DECAY_STEPS,
            peak_lr=self.optimizer_lr,
            decay_lr=self.optimizer_lr * self.lr_decay_fraction,
        )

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
