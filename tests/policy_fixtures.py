"""A small joint-motion LeRobot dataset and the training recipe of the recorded xekbc_ibc checkpoints.

``tests/fixtures/xekbc_ibc_v0/`` holds checkpoints saved by the policy as it was when it normalised
with buffers of its own; ``make_xekbc_ibc_v0.py`` wrote them with these helpers, and the tests train
the same recipe again with today's code.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch

REPO_ID = "local/xekbc_three_joints"
JOINTS = ("shoulder", "elbow", "wrist")
LOWER = [-0.45, -1.0, -1.0]
UPPER = [0.45, 1.0, 1.0]
FRAMES_PER_EPISODE = 40
# The recorded checkpoints: small networks, each with another counter-example proposal.
RECIPES: dict[str, dict] = {
    "mlp_uniform": {},
    "mlp_local": {"local_negative_fraction": 0.5, "local_negative_std": 0.1},
    "mlp_batch": {"batch_negative_fraction": 0.5, "inference": "softmax_resampling"},
    "mlp_model": {"model_negative_fraction": 0.5},
    "quadratic_model": {"energy": "quadratic", "model_negative_fraction": 0.5},
}
COMMON = {
    "hidden_dim": 16,
    "num_layers": 2,
    "num_negatives": 16,
    "inference_samples": 32,
    "inference_seed": 0,
    "device": "cpu",
}
STEPS, BATCH_SIZE, SEED = 15, 16, 0


def joint_path(episode: int) -> np.ndarray:
    """(FRAMES_PER_EPISODE + 1, 3) joint positions of one episode."""
    t = np.arange(FRAMES_PER_EPISODE + 1, dtype=np.float64)
    return np.stack(
        (
            0.5 * np.sin(0.15 * t + episode),
            0.3 * np.cos(0.1 * t),
            0.2 + 0.1 * np.sin(0.2 * t + 0.5 * episode),
        ),
        axis=1,
    ).astype(np.float32)


def write_dataset(root: Path, fps: int = 30) -> Path:
    """Two episodes of three joints at ``fps`` (action = the next frame's state) and ``meta/xekbc.json``
    limits."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    vector = {"dtype": "float32", "shape": (len(JOINTS),), "names": list(JOINTS)}
    features = {"observation.state": vector, "action": dict(vector)}
    dataset = LeRobotDataset.create(REPO_ID, fps, features, root=root, use_videos=False)
    for episode in range(2):
        q = joint_path(episode)
        for t in range(FRAMES_PER_EPISODE):
            dataset.add_frame({"observation.state": q[t], "action": q[t + 1], "task": "reach"})
        dataset.save_episode()
    dataset.finalize()
    (root / "meta" / "xekbc.json").write_text(json.dumps({"joint_limits": {"lower": LOWER, "upper": UPPER}}))
    return root


def small_config(meta, **options):  # noqa: ANN001, ANN003, ANN201
    """A small xekbc_ibc configuration (16 x 1 on the CPU) for the state and action of the dataset of
    LeRobot's ``meta``, ``options`` over it."""
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_xekbc.policy import XekbcIBCConfig

    features = dataset_to_policy_features(meta.features)
    return XekbcIBCConfig(
        input_features={"observation.state": features["observation.state"]},
        output_features={"action": features["action"]},
        **({"device": "cpu", "hidden_dim": 16, "num_layers": 1} | options),
    )


def frames() -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """States, actions and episode indices of every frame of ``write_dataset``."""
    paths = [joint_path(e) for e in range(2)]
    states = torch.as_tensor(np.concatenate([p[:-1] for p in paths]))
    actions = torch.as_tensor(np.concatenate([p[1:] for p in paths]))
    episodes = torch.arange(2).repeat_interleave(FRAMES_PER_EPISODE)
    return states, actions, episodes


def training_batches(steps: int = STEPS, batch_size: int = BATCH_SIZE, seed: int = SEED) -> list[dict]:
    """``steps`` raw batches as LeRobot's loader gives them: two-frame windows (frame 0 of an episode
    padded with itself), shuffled every epoch, the last batch of an epoch smaller."""
    states, actions, episodes = frames()
    generator = torch.Generator().manual_seed(seed)
    batches: list[dict] = []
    while len(batches) < steps:
        for index in torch.randperm(len(states), generator=generator).split(batch_size):
            previous = torch.where(episodes[(index - 1).clamp_min(0)] == episodes[index], index - 1, index)
            batches.append(
                {
                    "observation.state": torch.stack((states[previous], states[index]), 1),
                    "action": actions[index],
                }
            )
            if len(batches) == steps:
                break
    return batches


def probe_windows() -> torch.Tensor:
    """(B, 2, 3) observation windows the recorded actions answer: data frames, some moved off the path."""
    states, _, _ = frames()
    index = torch.arange(1, len(states), 7)
    shift = torch.tensor([0.02, -0.03, 0.01]) * torch.linspace(-1, 1, len(index)).unsqueeze(1)
    return torch.stack((states[index - 1] + shift, states[index] + shift), 1)


def probe_sequence() -> torch.Tensor:
    """(T, 1, 3) single frames fed one by one (the policy keeps the previous one)."""
    states, _, _ = frames()
    return states[:12].unsqueeze(1)


# ``lerobot-train`` options of a small xekbc_ibc run on the CPU (16 x 1, batches of 16, offline).
SMALL_TRAIN_OPTIONS = (
    "--policy.type=xekbc_ibc",
    "--batch_size=16",
    "--policy.hidden_dim=16",
    "--policy.num_layers=1",
    "--policy.push_to_hub=false",
    "--policy.device=cpu",
    "--num_workers=0",
)


def lerobot_train(tmp_path: Path, name: str, *options: str) -> subprocess.CompletedProcess:
    """LeRobot's own ``lerobot-train`` with ``options`` for two steps, offline, its run in
    ``tmp_path / name`` (the checkpoint in ``checkpoints/last/pretrained_model``)."""
    return subprocess.run(
        [
            str(Path(sys.executable).parent / "lerobot-train"),
            *options,
            "--steps=2",
            "--save_freq=2",
            f"--output_dir={tmp_path / name}",
        ],
        capture_output=True,
        text=True,
        env={"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"},
        cwd=tmp_path,
    )


def small_lerobot_train(tmp_path: Path, name: str, *options: str) -> subprocess.CompletedProcess:
    """``lerobot_train`` of a small policy (``SMALL_TRAIN_OPTIONS``) on ``write_dataset``'s three
    joints, written under ``tmp_path / "data"``, with LeRobot's two-frame window."""
    root = write_dataset(tmp_path / "data")
    return lerobot_train(
        tmp_path,
        name,
        *SMALL_TRAIN_OPTIONS,
        f"--dataset.repo_id={REPO_ID}",
        f"--dataset.root={root}",
        "--policy.previous_state=window",
        *options,
    )
