"""Figures like the paper's Fig. 12 (end-effector paths) and Fig. 13 (joint angles), as PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lerobot_xekbc.retarget.result import RetargetResult  # noqa: E402
from lerobot_xekbc.viz.palette import method_color, mpl  # noqa: E402

COLORS = {name: mpl(method_color(name)) for name in ("target", "placed", "ik", "jam", "imk")}
LABELS = {
    "target": "human (scaled)",
    "placed": "human, placed for IMK",
    "ik": "x_IK",
    "jam": "x_JAM",
    "imk": "x_IMK",
}


def _grid(count: int) -> tuple[int, int]:
    cols = min(count, 2)
    return (count + cols - 1) // cols, cols


def plot_trajectories(results: list[RetargetResult], path: str | Path) -> Path:
    """End-effector paths of the scaled human, IK, JAM and IMK per robot (3D, equal axes)."""
    rows, cols = _grid(len(results))
    fig = plt.figure(figsize=(6 * cols, 5 * rows))
    for i, result in enumerate(results):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        paths = {"target": result.target_positions}
        placed = result.placed_target()
        if np.abs(placed - result.target_positions).max() > 1e-3:
            paths["placed"] = placed
        paths |= {m: result.method(m).positions for m in ("ik", "jam", "imk")}
        for name, points in paths.items():
            ax.plot(
                *points.T,
                color=COLORS[name],
                label=LABELS[name],
                lw=2.2 if name == "imk" else 1.4,
                ls={"target": "--", "placed": ":"}.get(name, "-"),
            )
        stacked = np.concatenate(list(paths.values()))
        centre, half = stacked.mean(axis=0), (stacked.max(axis=0) - stacked.min(axis=0)).max() / 2 + 1e-3
        ax.set(
            xlim=(centre[0] - half, centre[0] + half),
            ylim=(centre[1] - half, centre[1] + half),
            zlim=(centre[2] - half, centre[2] + half),
            xlabel="x (m)",
            ylabel="y (m)",
            zlabel="z (m)",
        )
        metrics = result.metrics()
        shape = {m: metrics[m]["similarity_shape_error"] for m in ("ik", "jam", "imk")}
        ax.set_title(
            f"{result.robot}: shape error IK {shape['ik']:.2f}, JAM {shape['jam']:.2f}, IMK {shape['imk']:.2f}",
            fontsize=10,
        )
        ax.legend(fontsize=8, loc="upper left")
    fig.suptitle("End-effector trajectories (robot base frame)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_joint_angles(results: list[RetargetResult], path: str | Path) -> Path:
    """Each robot's q_IMK (solid) with the human angle it corresponds to (dashed), in degrees."""
    rows, cols = _grid(len(results))
    fig, axes = plt.subplots(rows, cols, figsize=(7 * cols, 3.6 * rows), squeeze=False)
    for ax, result in zip(axes.ravel()[: len(results)], results, strict=True):
        t = np.arange(result.num_frames) / result.fps
        for j, (name, source) in enumerate(result.correspondence):
            line = ax.plot(t, np.degrees(result.imk.q[:, j]), lw=1.6, label=f"{name}")[0]
            if source is not None:
                ax.plot(
                    t,
                    np.degrees(result.q_target[:, j]),
                    ls="--",
                    lw=1.0,
                    color=line.get_color(),
                    label=f"human {source}",
                )
        ax.set(
            title=f"{result.robot}: q_IMK (solid) and the human angles they copy (dashed)",
            xlabel="time (s)",
            ylabel="angle (deg)",
        )
        ax.legend(fontsize=7, ncol=2)
    for ax in axes.ravel()[len(results) :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
