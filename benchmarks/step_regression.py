"""What a mean-squared-error regressor learns from the data xekbc_ibc trains on: the same input
(q_t, q_t - q_(t-1)), normalisation, state noise, network size, batch and steps, but the joint step
fitted by least squares instead of an energy. Prints, per training seed, the teacher-forced step
error, the correction gain (policy.offline_metrics.correction_gain), the gain per joint (+-0.01 rad on that
joint alone, both frames) and the own-action ratio, beside the same figures for xekbc_ibc; with
``--sim`` also the closed-loop PyBullet measures of benchmarks/policy_rollout.py. Run:

    .venv/bin/python benchmarks/step_regression.py [--robot nao] [--steps 600] [--batch-size 150] \
        [--seeds 1000 1 2] [--noise 0.01] [--set energy=mlp ...] [--imk joint_weight=0.02 ...] [--imk-solver paper] [--sim]

xekbc_ibc is trained with the demo's options (configs/train/xekbc_ibc_demo.json; ``--set`` changes
one), the regressor with the same network, steps and batches.

A conditional-mean policy is the yardstick for how much correction the noise-augmented data holds:
where the regressor corrects and the energy does not, the energy's minimum is the limit; where
neither corrects, the data is.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import torch
from lerobot.utils.constants import OBS_STATE
from policy_rollout import DEMO, demo_dataset, demo_options, overrides, simulated_follow, untrained_policy
from torch import Tensor, nn

from lerobot_xekbc.cli.retarget_cmd import add_imk_arguments, retarget_params
from lerobot_xekbc.policy.offline_metrics import (
    compare_with_hold,
    correction_gain,
    own_action_rollout,
    teacher_forced_error,
)
from lerobot_xekbc.policy.training import epoch_batches, train_in_process
from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

PER_JOINT_OFFSET = 0.01


class StepRegressor(nn.Module):
    """The next joint target q_t + f(s_t), f an MLP fitted to the demonstrated step; it borrows the
    policy's input and step normalisation so that only the learning rule differs."""

    def __init__(self, policy: PolicyWithProcessors) -> None:
        super().__init__()
        dof = policy.config.robot_state_feature.shape[0]
        c = policy.config
        layers: list[nn.Module] = []
        width = 2 * dof
        for _ in range(c.num_layers):
            layers += [nn.Linear(width, c.hidden_dim), nn.LeakyReLU(c.leaky_relu_slope)]
            width = c.hidden_dim
        self.net = nn.Sequential(*layers, nn.Linear(width, dof))
        self.normaliser = policy.normaliser
        self.config = c
        self._previous: Tensor | None = None

    def loss(self, window: Tensor, action: Tensor) -> Tensor:
        """Squared error of the normalised step under the policy's state noise (both frames, target q_(t+1))."""
        q, q_previous = window[:, -1], window[:, 0]
        sigma = self.config.state_noise_std
        q, q_previous = q + sigma * torch.randn_like(q), q_previous + sigma * torch.randn_like(q_previous)
        target = self.normaliser.step(action - q)
        return ((self.net(self.normaliser.state(q, q_previous)) - target) ** 2).mean()

    def reset(self) -> None:
        self._previous = None

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor]) -> Tensor:
        state = batch[OBS_STATE]
        if state.ndim == 3:
            q, q_previous = state[:, -1], state[:, 0]
        else:
            q, q_previous = state, self._previous if self._previous is not None else state
            self._previous = q.clone()
        return q + self.normaliser.unstep(self.net(self.normaliser.state(q, q_previous)))


def train_regressor(
    regressor: StepRegressor, states: Tensor, actions: Tensor, steps: int, batch_size: int, seed: int
) -> None:
    """``steps`` Adam updates on the two-frame windows, drawn as train_in_process draws them."""
    optimiser = torch.optim.Adam(regressor.net.parameters(), lr=regressor.config.optimizer_lr)
    batches = epoch_batches(len(states), batch_size, seed)
    regressor.train()
    for _ in range(steps):
        index = next(batches)
        loss = regressor.loss(
            torch.stack((states[(index - 1).clamp_min(0)], states[index]), 1), actions[index]
        )
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    regressor.eval()


@torch.no_grad()
def per_joint_gain(controller, states: Tensor, offset: float = PER_JOINT_OFFSET) -> list[float]:  # noqa: ANN001
    """For each joint: the share of a +-offset on that joint alone (both frames) that the next step undoes."""
    q, q_previous = states[1:], states[:-1]
    gains = []
    for joint in range(states.shape[1]):
        shift = torch.zeros(states.shape[1])
        shift[joint] = offset
        steps = []
        for sign in (1.0, -1.0):
            controller.reset()
            window = torch.stack((q_previous + sign * shift, q + sign * shift), 1)
            steps.append(
                controller.select_action({OBS_STATE: window})[:, joint] - (q[:, joint] + sign * offset)
            )
        gains.append(float(-(steps[0] - steps[1]).mean() / (2 * offset)))
    return gains


def measure(controller, states: Tensor, actions: Tensor, root: Path | None) -> dict:  # noqa: ANN001
    """The figures printed per seed; ``root`` (the dataset) also runs the closed loop in PyBullet."""
    return {
        "step error": teacher_forced_error(controller, states, actions),
        "gain": correction_gain(controller, states),
        "per joint": per_joint_gain(controller, states),
        "own / hold": compare_with_hold(own_action_rollout(controller, states).numpy(), states.numpy()).ratio,
        "sim": simulated_follow(controller, root) if root is not None else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="nao")
    parser.add_argument("--steps", type=int, default=DEMO["steps"])
    parser.add_argument("--batch-size", type=int, default=DEMO["batch_size"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1000, 1, 2])
    parser.add_argument("--noise", type=float, default=0.01, help="state_noise_std (rad; the demo's 0.01)")
    add_imk_arguments(parser)
    parser.add_argument("--sim", action="store_true", help="also roll both out closed loop in PyBullet")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="xekbc_ibc option over the demo's (repeatable)",
    )
    args = parser.parse_args()
    options = overrides(args.set, demo_options() | {"state_noise_std": args.noise})
    with tempfile.TemporaryDirectory() as tmp:
        root = demo_dataset(args.robot, Path(tmp), retarget_params(args))
        rows = {"xekbc_ibc": [], "regressor": []}
        for seed in args.seeds:
            policy, states, actions = untrained_policy(root, f"local/xekbc_{args.robot}", seed, options)
            train_in_process(policy, states, actions, args.steps, batch_size=args.batch_size, seed=seed)
            sim_root = root if args.sim else None
            rows["xekbc_ibc"].append(measure(policy, states, actions, sim_root))
            torch.manual_seed(seed)
            regressor = StepRegressor(policy)
            train_regressor(regressor, states, actions, args.steps, args.batch_size, seed)
            rows["regressor"].append(measure(regressor, states, actions, sim_root))
    print(
        f"{args.robot}, {args.steps} steps of {args.batch_size}, state noise {args.noise:g} rad, seeds {args.seeds}, imk {args.imk_solver} {args.imk or 'default'}:"
    )
    for name, results in rows.items():
        joints = np.mean([r["per joint"] for r in results], axis=0)
        print(
            f"{args.robot} {name:<10} step error "
            + " / ".join(f"{r['step error']:.2f}" for r in results)
            + "; correction gain "
            + " / ".join(f"{r['gain']:.3f}" for r in results)
            + "; per-joint gain (mean over seeds) "
            + " ".join(f"{g:.2f}" for g in joints)
            + "; own / hold "
            + " / ".join(f"{r['own / hold']:.2f}" for r in results)
        )
        if args.sim:
            follows = [r["sim"] for r in results]
            print(
                f"{args.robot} {name:<10} closed loop: aligned distance / path size "
                + " / ".join(f"{f.aligned:.2f}" for f in follows)
                + "; RMS radius / reference's "
                + " / ".join(f"{f.radius:.2f}" for f in follows)
                + "; path length / reference's "
                + " / ".join(f"{f.length:.2f}" for f in follows)
            )


if __name__ == "__main__":
    main()
