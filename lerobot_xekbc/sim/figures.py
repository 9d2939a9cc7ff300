"""Figures like the paper's Fig. 18 (rollout vs IMK end-effector path) and Fig. 20 (energy over time)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lerobot_xekbc.outputs import write_with  # noqa: E402
from lerobot_xekbc.viz.palette import method_color, mpl  # noqa: E402

SNAPSHOT_FRACTIONS = (0.125, 0.375, 0.625, 0.875)
SNAPSHOT_LABELS = ("(i)", "(ii)", "(iii)", "(iv)")
REFERENCE_COLOR = mpl(method_color("reference"))
ROLLOUT_COLOR = mpl(method_color("rollout"))


def snapshot_frames(frames: int) -> list[int]:
    """The frames (i)-(iv): the middles of the rollout's four quarters."""
    return [min(frames - 1, int(round(f * (frames - 1)))) for f in SNAPSHOT_FRACTIONS]


def _save(fig: plt.Figure, path: str | Path) -> Path:
    def write(tmp: Path) -> None:
        fig.savefig(tmp, dpi=120, format="png")

    try:
        return write_with(path, write)
    finally:
        plt.close(fig)


def plot_ee_paths(
    robot: str, rollout: np.ndarray, reference: np.ndarray, metrics: dict, path: str | Path
) -> Path:
    """Rollout and IMK end-effector paths in 3D (equal axes) with the snapshot points (i)-(iv)."""
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    ax.plot(*reference.T, color=REFERENCE_COLOR, lw=2.2, label="x_IMK (reference)")
    ax.plot(*rollout.T, color=ROLLOUT_COLOR, lw=1.4, ls="--", label="rollout")
    for frame, label in zip(snapshot_frames(len(rollout)), SNAPSHOT_LABELS, strict=True):
        ax.scatter(*rollout[frame], color=ROLLOUT_COLOR, s=18)
        ax.text(*rollout[frame], f" {label}", fontsize=9)
    stacked = np.concatenate((rollout, reference))
    centre, half = stacked.mean(axis=0), (stacked.max(axis=0) - stacked.min(axis=0)).max() / 2 + 1e-3
    ax.set(
        xlim=(centre[0] - half, centre[0] + half),
        ylim=(centre[1] - half, centre[1] + half),
        zlim=(centre[2] - half, centre[2] + half),
        xlabel="x (m)",
        ylabel="y (m)",
        zlabel="z (m)",
    )
    title = f"{robot}: EE RMSE {1000 * metrics['ee_rmse_m']:.1f} mm, shape error {metrics['shape_error']:.2f}"
    if "aligned_distance_m" in metrics:
        title += f"\naligned distance {1000 * metrics['aligned_distance_m']:.1f} mm ({metrics['aligned_distance_normalised']:.2f} of the path size)"
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_energy(
    robot: str, energy: np.ndarray, fps: float, path: str | Path, reference: np.ndarray | None = None
) -> Path:
    """The human embodiment model's energy of the rollout over time (lower = closer to the human)."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    time = np.arange(len(energy)) / fps
    ax.plot(time, energy, color=ROLLOUT_COLOR, lw=1.6, label=f"{robot} rollout")
    if reference is not None:
        ax.plot(
            np.arange(len(reference)) / fps,
            reference,
            color=REFERENCE_COLOR,
            lw=1.2,
            ls="--",
            label=f"{robot} IMK",
        )
    ax.set(xlabel="time (s)", ylabel="energy", title=f"Embodiment gap after imitation learning: {robot}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def save_snapshots(robot: str, images: list[np.ndarray], times: list[float], path: str | Path) -> Path:
    """Rendered snapshots (i)-(iv) side by side in one PNG."""
    fig, axes = plt.subplots(1, len(images), figsize=(3.2 * len(images), 2.8))
    for ax, image, label, time in zip(np.atleast_1d(axes), images, SNAPSHOT_LABELS, times, strict=True):
        ax.imshow(image)
        ax.set_title(f"{label}  t = {time:.1f} s", fontsize=10)
        ax.axis("off")
    fig.suptitle(f"{robot}: behaviour of the rollout", fontsize=11)
    fig.tight_layout()
    return _save(fig, path)
