"""The gap evaluation as ``report.json`` and as a markdown table."""

from __future__ import annotations

import numpy as np

from lerobot_xekbc.embodiment.calibration import HUMAN_LIKE_PERCENTILE
from lerobot_xekbc.embodiment.config import ABLATIONS
from lerobot_xekbc.embodiment.evaluate import HUMAN, GapEvaluation


def _stats(values: np.ndarray) -> dict[str, float]:
    return {
        "mean": float(values.mean()),
        "std": float(values.std()),
        "max": float(values.max()),
        "p95": float(np.percentile(values, 95)),
    }


def report_dict(evaluation: GapEvaluation, model_info: dict) -> dict:
    """Per embodiment and method: mean and per-frame energy for the full model and each ablation,
    the gap to the human, the ranking and the selected reconstruction per robot."""
    embodiments: dict[str, dict] = {}
    for embodiment in evaluation.embodiments:
        methods: dict[str, dict] = {}
        for method in evaluation.methods(embodiment):
            entry: dict[str, dict] = {}
            for ablation in ABLATIONS:
                pooled = evaluation.pooled(embodiment, method, ablation)
                entry[ablation] = {
                    **_stats(pooled),
                    "gap_to_human": float(pooled.mean() - evaluation.human_mean(ablation)),
                    "still_frames": evaluation.still_count(embodiment, method),
                    "human_percentile": evaluation.human_percentile(embodiment, method, ablation),
                    "per_frame": {
                        t.demo: {
                            "first_frame": 1,
                            "fps": t.fps,
                            "energy": [float(v) for v in t.energy[ablation][1:-1]],
                            "still": [int(i) for i in np.flatnonzero(t.still)] if t.still is not None else [],
                            "counted": [int(i) for i in np.flatnonzero(t.kept(ablation))],
                        }
                        for t in evaluation.select(embodiment, method)
                    },
                }
            methods[method] = entry
        embodiments[embodiment] = methods
    selection = evaluation.selection()
    method_rankings = {
        method: evaluation.ranking(method)
        for method in dict.fromkeys(m for r in evaluation.robots() for m in evaluation.methods(r))
        if all(method in evaluation.methods(r) for r in evaluation.robots())
    }
    return {
        "model": model_info,
        "demos": list(dict.fromkeys(t.demo for t in evaluation.traces)),
        "human_energy_mean": evaluation.human_mean(),
        "human_like_percentile": HUMAN_LIKE_PERCENTILE,
        "embodiments": embodiments,
        "selection": {r: {"method": m, "energy_mean": evaluation.mean(r, m)} for r, m in selection.items()},
        "ranking": {"selected": evaluation.ranking(), **method_rankings},
    }


def report_markdown(evaluation: GapEvaluation) -> str:
    """Mean energy per embodiment and method, full model and ablations, gap to the human."""
    selection = evaluation.selection()
    header = (
        "| embodiment | method | energy | gap to human | human percentile | "
        + " | ".join(a.replace("_", " ") for a in ABLATIONS[1:])
        + " | selected |"
    )
    lines = [header, "|" + "---|" * (6 + len(ABLATIONS) - 1)]
    human = evaluation.human_mean()
    for embodiment in evaluation.embodiments:
        for method in evaluation.methods(embodiment):
            full = evaluation.mean(embodiment, method)
            ablations = " | ".join(f"{evaluation.mean(embodiment, method, a):.2f}" for a in ABLATIONS[1:])
            chosen = "yes" if selection.get(embodiment) == method else ""
            label = "demonstrator" if embodiment == HUMAN else method
            percentile = evaluation.human_percentile(embodiment, method)
            like = "human-like" if percentile <= HUMAN_LIKE_PERCENTILE else "not"
            lines.append(
                f"| {embodiment} | {label} | {full:.2f} | {full - human:+.2f} | {percentile:.0f} ({like}) | "
                f"{ablations} | {chosen} |"
            )
    lines.append("")
    lines.append(
        "Human percentile: the median rank of a motion's frame energies among the held-out human frames "
        f"(about 50 for human motion; human-like up to {HUMAN_LIKE_PERCENTILE:g}). Means and "
        "percentiles use the held-out frames only, for the human and every reconstruction of them."
    )
    still = {
        f"{e} {m}": evaluation.still_count(e, m)
        for e in evaluation.embodiments
        for m in evaluation.methods(e)
        if evaluation.still_count(e, m)
    }
    if still:
        lines.append(
            "Frames that do not move (held, frozen or padded; left out of the means): "
            + ", ".join(f"{k} {v}" for k, v in still.items())
        )
    lines.append(
        "Ranking (smallest gap first), selected reconstructions: " + " < ".join(evaluation.ranking())
    )
    if all("imk" in evaluation.methods(r) for r in evaluation.robots()):
        lines.append("Ranking, IMK reconstructions: " + " < ".join(evaluation.ranking("imk")))
    return "\n".join(lines) + "\n"
