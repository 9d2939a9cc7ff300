"""Training the embodiment model on the demonstrator's motion with InfoNCE (eqs. 26-30)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from tqdm.auto import tqdm

from lerobot_xekbc.ebm import info_nce_loss, uniform_counter_examples
from lerobot_xekbc.ebm.denormals import flush_denormals
from lerobot_xekbc.embodiment.config import EmbodimentConfig
from lerobot_xekbc.embodiment.features import POSITION_DIM, ROTATION_DIM, EmbodimentMotion, state_action
from lerobot_xekbc.embodiment.model import EmbodimentModel


@dataclass(frozen=True)
class TrainingLog:
    """Mean InfoNCE per epoch and the number of training pairs."""

    losses: list[float]
    samples: int
    seconds: float


def training_pairs(motions: list[EmbodimentMotion]) -> tuple[np.ndarray, np.ndarray]:
    """All (s_t, a_t) of the given motions, stacked."""
    pairs = [state_action(m) for m in motions]
    return np.concatenate([s for s, _ in pairs]), np.concatenate([a for _, a in pairs])


def counter_examples(
    model: EmbodimentModel, positives: torch.Tensor, generator: torch.Generator
) -> torch.Tensor:
    """N_neg uniform counter-examples per positive inside the action box. With ``group_negatives``
    each one redraws a single part of the action (the pose x_t for half of them, the angle step
    Q_(t+1) - Q_t for the other half) and keeps the rest of the positive, so the model must learn
    which pose and which step go with the joint angles, not only where human actions lie."""
    config = model.config
    batch = positives.shape[0]
    uniform = uniform_counter_examples(
        batch, config.num_negatives, model.action_low, model.action_high, generator
    )
    if not config.group_negatives:
        return uniform
    pose = POSITION_DIM + ROTATION_DIM
    mixed = positives.unsqueeze(1).expand_as(uniform).clone()
    half = config.num_negatives // 2
    mixed[:, :half, :pose] = uniform[:, :half, :pose]
    mixed[:, half:, pose:] = uniform[:, half:, pose:]
    local = int(round(config.local_negative_fraction * config.num_negatives))
    if local:
        # Every other local counter-example moves the pose, the rest the step, by N(0, std * half box).
        half_box = (model.action_high - model.action_low) / 2
        noise = (
            torch.randn((batch, local, positives.shape[-1]), generator=generator)
            * config.local_negative_std
            * half_box
        )
        noise[:, 0::2, pose:] = 0.0
        noise[:, 1::2, :pose] = 0.0
        mixed[:, :local] = positives.unsqueeze(1) + noise
    swapped = int(round(config.swapped_pose_fraction * config.num_negatives))
    if swapped and batch > 1:
        # The pose of another moment with this moment's joint angles: the pose must follow the angles.
        others = torch.randint(0, batch, (batch, swapped), generator=generator)
        mixed[:, -swapped:] = positives.unsqueeze(1)
        mixed[:, -swapped:, :pose] = positives[others, :pose]
    return mixed


def train_embodiment_model(
    motions: list[EmbodimentMotion], config: EmbodimentConfig = EmbodimentConfig(), progress: bool = True
) -> tuple[EmbodimentModel, TrainingLog]:
    """Fit E(s, a) so that the demonstrator's own (s_t, a_t) have lower energy than uniform
    counter-examples; deterministic for a given ``config.seed``."""
    with flush_denormals():
        return _train(motions, config, progress)


def _train(
    motions: list[EmbodimentMotion], config: EmbodimentConfig, progress: bool
) -> tuple[EmbodimentModel, TrainingLog]:
    import time

    torch.manual_seed(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    states_np, actions_np = training_pairs(motions)
    model = EmbodimentModel(config=asdict(config))
    model.fit_normalisation(states_np, actions_np)
    states = model.normalise_states(torch.as_tensor(states_np, dtype=torch.float32))
    actions = model.normalise_actions(torch.as_tensor(actions_np, dtype=torch.float32))
    optimiser = torch.optim.Adam(model.energy.parameters(), lr=config.lr)
    losses: list[float] = []
    start = time.perf_counter()
    model.train()
    bar = tqdm(range(config.epochs), desc="embodiment model", unit="epoch", disable=not progress, leave=False)
    for _ in bar:
        order = torch.randperm(len(states), generator=generator)
        total = 0.0
        for first in range(0, len(order), config.batch_size):
            index = order[first : first + config.batch_size]
            negatives = counter_examples(model, actions[index], generator)
            candidates = torch.cat((actions[index].unsqueeze(1), negatives), dim=1)
            energies = model(states[index], candidates)
            loss = info_nce_loss(energies[:, 0], energies[:, 1:])
            loss = loss + config.energy_regularisation * energies.pow(2).mean()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += float(loss.detach()) * len(index)
        losses.append(total / len(order))
        bar.set_postfix(info_nce=f"{losses[-1]:.3f}")
    model.eval()
    return model, TrainingLog(losses, len(states), time.perf_counter() - start)
