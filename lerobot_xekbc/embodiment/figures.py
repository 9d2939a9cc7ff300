"""Energy plots like the paper's Figs. 14-17, and the candidates of phase d, as PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lerobot_xekbc.embodiment.config import ABLATIONS  # noqa: E402
from lerobot_xekbc.embodiment.evaluate import HUMAN, GapEvaluation  # noqa: E402
from lerobot_xekbc.viz.palette import embodiment_color, method_color, mpl  # noqa: E402

# The paper's colours (red human, purple NAO, green AMIR, blue MH5, orange LBR), from the palette.
EMBODIMENT_COLORS = {name: mpl(embodiment_color(name)) for name in (HUMAN, "nao", "amir", "mh5", "lbr")}
TITLES = {
    "full": "Embodiment gap: energy of each reconstruction (cf. Fig. 14)",
    "no_joint_angles": "Joint angles removed (cf. Fig. 15)",
    "no_ee_pose": "End-effector pose removed (cf. Fig. 16)",
    "no_joint_velocities": "Joint angle steps removed (cf. Fig. 17)",
}
FIGURE_FILES = {a: f"energy_{a}.png" for a in ABLATIONS}


def color(embodiment: str, index: int) -> tuple[float, float, float]:
    """The palette's colour of ``embodiment`` (``index`` is unused: every robot keeps its colour)."""
    return mpl(embodiment_color(embodiment))


def plot_energy(evaluation: GapEvaluation, method: str, ablation: str, path: str | Path) -> Path:
    """Energy over time of the human and each robot's ``method`` motion (first demo)."""
    fig, ax = plt.subplots(figsize=(9, 4.2))
    demo = evaluation.traces[0].demo
    for i, embodiment in enumerate(evaluation.embodiments):
        name = HUMAN if embodiment == HUMAN else method
        traces = [t for t in evaluation.select(embodiment, name) if t.demo == demo]
        if not traces:
            continue
        trace = traces[0]
        t = np.arange(len(trace.energy[ablation])) / trace.fps
        mean = evaluation.mean(embodiment, name, ablation)
        label = (
            f"{embodiment} (mean {mean:.1f})"
            if embodiment == HUMAN
            else f"{embodiment} {name.upper()} (mean {mean:.1f})"
        )
        ax.plot(
            t,
            trace.energy[ablation],
            color=color(embodiment, i),
            lw=1.8 if embodiment == HUMAN else 1.3,
            label=label,
        )
    ax.set(xlabel="time (s)", ylabel="energy", title=f"{TITLES[ablation]}; robots: q_{method.upper()}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_candidates(evaluation: GapEvaluation, path: str | Path) -> Path:
    """Mean energy of every robot's IK, JAM and IMK motion under the full model and each ablation,
    with the human's as a line; the selected reconstruction is marked."""
    robots = evaluation.robots()
    fig, axes = plt.subplots(
        1, len(ABLATIONS), figsize=(4.2 * len(ABLATIONS), 3.8), sharey=False, squeeze=False
    )
    selection = evaluation.selection()
    for ax, ablation in zip(axes[0], ABLATIONS, strict=True):
        methods = list(dict.fromkeys(m for r in robots for m in evaluation.methods(r)))
        width = 0.8 / max(len(methods), 1)
        for k, method in enumerate(methods):
            values = [
                evaluation.mean(r, method, ablation) if method in evaluation.methods(r) else np.nan
                for r in robots
            ]
            bars = ax.bar(
                np.arange(len(robots)) + (k - (len(methods) - 1) / 2) * width,
                values,
                width,
                label=method.upper(),
                color=mpl(method_color(method)) if method.lower() in ("ik", "jam", "imk") else None,
            )
            for bar, robot in zip(bars, robots, strict=True):
                if ablation == "full" and selection[robot] == method:
                    bar.set_edgecolor("black")
                    bar.set_linewidth(2)
        ax.axhline(
            evaluation.human_mean(ablation), color=EMBODIMENT_COLORS[HUMAN], ls="--", lw=1.2, label="human"
        )
        ax.set_xticks(np.arange(len(robots)), robots)
        ax.set_title(ablation.replace("_", " "), fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("mean energy")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("Phase d: mean energy per reconstruction (outlined: selected)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_balance(sweeps: list, path: str | Path) -> Path:
    """Phase d over the retargeting balance (cf. Figs. 13-14): per robot, the human percentile and
    the mean energy of the trajectory IMK against its joint weight, IK at the pose-only end, JAM at
    the joint-angle end, the default IMK and the chosen candidate marked."""
    fig, axes = plt.subplots(1, len(sweeps), figsize=(4.6 * len(sweeps), 3.9), squeeze=False)
    for ax, sweep in zip(axes[0], sweeps, strict=True):
        swept = sweep.swept()
        weights = np.array([c.joint_weight for c in swept])
        left, right = weights.min() / 4, weights.max() * 4  # where IK (weight 0) and JAM (weight inf) sit
        colour = mpl(embodiment_color(sweep.robot))
        pct = np.array([c.score.percentile for c in swept])
        ax.errorbar(
            weights,
            pct,
            yerr=[c.score.percentile_std for c in swept],
            color=colour,
            marker="o",
            ms=4,
            lw=1.4,
            capsize=2,
            label="IMK, joint weight w",
        )
        energy_ax = ax.twinx()
        energy_ax.plot(weights, [c.score.energy for c in swept], color=colour, ls=":", lw=1.2)
        energy_ax.set_ylabel("mean energy (dotted)", fontsize=8)
        for label, x, marker in (("IK", left, "s"), ("JAM", right, "D")):
            c = sweep.labelled(label)
            ax.errorbar(
                [x],
                [c.score.percentile],
                yerr=[c.score.percentile_std],
                marker=marker,
                ls="none",
                color=mpl(method_color(label.lower())),
                label=label,
                capsize=2,
            )
            energy_ax.plot(
                [x], [c.score.energy], marker=marker, mfc="none", color=mpl(method_color(label.lower()))
            )
        default = sweep.labelled("IMK")
        ax.plot(
            [default.joint_weight],
            [default.score.percentile],
            marker="*",
            ms=12,
            ls="none",
            color=mpl(method_color("imk")),
            label="IMK (default)",
        )
        choice = sweep.choice
        x = {"IK": left, "JAM": right}.get(choice.label, choice.joint_weight)
        ax.plot(
            [x],
            [choice.score.percentile],
            marker="o",
            ms=14,
            mfc="none",
            mec="black",
            mew=2,
            ls="none",
            label=f"chosen: {choice.label}",
        )
        ax.set_xscale("log")
        ax.set_xlim(left / 2, right * 2)
        ax.set_ylim(-2, 102)
        ax.axhline(90.0, color="grey", ls="--", lw=0.8)
        ax.set(xlabel="joint weight (log; IK left, JAM right)", title=sweep.robot)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[0][0].set_ylabel("human percentile (human-like <= 90)")
    fig.suptitle("Phase d over the balance: most human-like candidate per robot")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
