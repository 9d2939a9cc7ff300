"""``xekbc demo``: the main job, every stage of the pipeline on the bundled demonstration."""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.outputs import atomic_output, output_folder, safe_child, write_text, write_with

PAPER_ROBOTS = ("nao", "amir", "mh5", "lbr")
# The paper's four robots and the arm most LeRobot users own (LeRobot-native dataset: degrees, gripper).
DEMO_ROBOTS = (*PAPER_ROBOTS, "so101")
# The training template of a demo robot other than the demo's own: the SO-101's, the same options with
# three times the state noise over 1,200 steps (docs/simulation.md, "The SO-101's template").
DEMO_TEMPLATES = {"so101": "so101"}
# The paper's embodiment network (8 x 256) with a short CPU schedule; `xekbc gap` defaults to 500 epochs.
DEMO_EMBODIMENT_EPOCHS = 60
# Seeds of the embodiment model: the first trains for DEMO_EMBODIMENT_EPOCHS, the others for
# DEMO_EXTRA_SEED_EPOCHS (a shorter schedule keeps the main job under 10 minutes on 2 cores).
DEMO_EMBODIMENT_SEEDS = 3
DEMO_EXTRA_SEED_EPOCHS = 30


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="run the whole pipeline on the bundled demo",
        description="Run every stage on the bundled circle-drawing demo for the paper's four robots and "
        "the SO-101, and write the results under --out.",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("outputs/demo"), help="output folder (default: outputs/demo)"
    )
    parser.add_argument(
        "--robot",
        action="append",
        dest="robots",
        metavar="NAME",
        help=f"robot card (repeatable; default: {', '.join(DEMO_ROBOTS)})",
    )
    parser.set_defaults(run=run)


@contextmanager
def _stage(title: str) -> Iterator[None]:
    """Print a stage's heading, and how long it took when it ends."""
    print(f"\n== {title}", flush=True)
    start = time.perf_counter()
    yield
    print(f"-- {time.perf_counter() - start:.0f} s", flush=True)


def joint_matrix_stage(robots: list[str], out: Path) -> dict:
    """Each robot's K and its alignment to the human arm, printed and saved as JSON."""
    from lerobot_xekbc.cli.joint_matrix_cmd import describe, describe_alignment
    from lerobot_xekbc.kinematics import align, load_card

    human = load_card("human")
    report = {}
    print(f"{'robot':<6} {'DoF':>3}  {'K':<40} {'virtual rows':<13} G_joint")
    for name in robots:
        card = load_card(name)
        entry = describe(card.model, card.K)
        entry["alignment"] = describe_alignment(align(human.K, card.K), human.name, card.name)
        report[name] = entry
        rows = [r + 1 for r in entry["alignment"]["virtual_rows"]]
        print(
            f"{name:<6} {card.model.dof:>3}  {str(entry['K']):<40} {str(rows):<13} {entry['alignment']['G_joint']}"
        )
    write_text(out / "joint_matrices.json", json.dumps(report, indent=2))
    return report


def demonstration_stage(out: Path):  # noqa: ANN201
    """Read the bundled demo, fit the human arm, print the summary, save it and a recording."""
    from lerobot_xekbc.cli.demo_info_cmd import format_summary
    from lerobot_xekbc.demonstration import load_demonstration, summarize
    from lerobot_xekbc.demonstration.recording import record_demonstration
    from lerobot_xekbc.resources import bundled_demo

    demo = load_demonstration(bundled_demo())
    summary = summarize(demo)
    summary["rrd"] = str(write_with(out / "demonstration.rrd", lambda tmp: record_demonstration(demo, tmp)))
    write_text(out / "demonstration.json", json.dumps(summary, indent=2))
    print(format_summary(summary))
    return demo


def retargeting_stage(demo, robots: list[str], out: Path):  # noqa: ANN001, ANN201
    """Retarget the demo to every robot (IK, JAM, IMK), print the metrics, write figures and results."""
    from lerobot_xekbc.retarget.run import metrics_table, retarget_all

    run_ = retarget_all(demo, robots, out / "retarget")
    print(metrics_table(run_.results))
    print(f"figures: {', '.join(str(f) for f in run_.figures)}; recording: {run_.recording}")
    return run_.results


def datasets_stage(demo, results: list, out: Path) -> dict:  # noqa: ANN001
    """One LeRobotDataset per robot from the retargeting already done, under DIR/datasets/<repo id>."""
    from dataset_builders.build import BuildOptions, write_datasets
    from dataset_builders.episodes import from_results

    episode = from_results(demo, {result.robot: result for result in results})
    report = write_datasets([episode], [r.robot for r in results], out / "datasets", BuildOptions(force=True))
    for robot, root in report.datasets.items():
        print(f"{robot:<6} {report.repo_ids[robot]:<18} {report.frames[robot]} frames  {root}")
    return report.datasets


def policies_stage(datasets: dict, out: Path) -> dict:
    """Train one xekbc_ibc policy per robot with lerobot-train and the short CPU schedule
    (configs/train/xekbc_ibc_demo.json; the SO-101's own, the same options over twice the steps)."""
    import subprocess
    import sys

    from lerobot_xekbc.policy.schedule import template_path

    trainer = Path(sys.executable).with_name("lerobot-train")
    checkpoints = {}
    for robot, root in datasets.items():
        config = template_path(DEMO_TEMPLATES.get(robot, "demo"))
        run_dir = safe_child(out / "policies", robot, "robot card name", parts=1)
        with atomic_output(run_dir) as staging:  # a previous run's policy stays until the new one is trained
            command = [
                str(trainer),
                f"--config_path={config}",
                f"--dataset.repo_id=local/xekbc_{robot}",
                f"--dataset.root={root}",
                f"--output_dir={staging}",
                f"--job_name=xekbc_ibc_{robot}",
            ]
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                raise XekbcError(f"lerobot-train failed for {robot}:\n{result.stderr[-2000:]}")
        losses = [
            line.split("info_nce:")[1].split()[0]
            for line in (result.stdout + result.stderr).splitlines()
            if "info_nce:" in line
        ]
        checkpoints[robot] = run_dir / "checkpoints" / "last" / "pretrained_model"
        print(f"{robot:<6} InfoNCE {' -> '.join(losses)}  {checkpoints[robot]}")
    return checkpoints


def gap_stage(demo, results: list, out: Path):  # noqa: ANN001, ANN201
    """Train the human embodiment model, score every robot's IK, JAM and IMK motion, print the table."""
    from lerobot_xekbc.embodiment.config import EmbodimentConfig
    from lerobot_xekbc.embodiment.run import run_gap

    gap = run_gap(
        [demo],
        {demo.path: results},
        out / "gap",
        EmbodimentConfig(epochs=DEMO_EMBODIMENT_EPOCHS),
        seeds_count=DEMO_EMBODIMENT_SEEDS,
        extra_seed_epochs=DEMO_EXTRA_SEED_EPOCHS,
    )
    print((out / "gap" / "report.md").read_text().rstrip())
    print(f"figures and recording in {out / 'gap'}/; model in {gap.model_path}")
    return gap


def simulation_stage(policies: dict, datasets: dict, gap, out: Path) -> dict:  # noqa: ANN001
    """Roll every trained policy out in PyBullet against its IMK reference, energy included."""
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval

    metrics = {}
    for robot, checkpoint in policies.items():
        sim_out = safe_child(out / "sim", robot, "robot card name", parts=1)
        report = sim_eval(
            checkpoint, datasets[robot], sim_out, SimEvalOptions(embodiment_model=gap.model_path)
        )
        m = metrics[robot] = report.metrics
        print(
            f"{robot:<6} EE RMSE {1000 * m['ee_rmse_m']:6.1f} mm  aligned distance {1000 * m['aligned_distance_m']:5.1f} mm "
            f"({m['aligned_distance_normalised']:.2f} of the path size: {'follows' if m['follows'] else 'does not follow'})  "
            f"path distance {1000 * m['path_distance_m']:5.1f} mm  shape error {m['shape_error']:.3f}  joint RMSE "
            f"{m['joint_rmse']:.3f} rad  {'completed in ' + format(m['time_to_complete_s'], '.2f') + ' s' if m['completed'] else 'not completed'}"
            f" (pace {m['pace']:.2f} of the demonstration's)"
            f"  energy {m['energy_mean']:.2f} (IMK reference {m['reference_energy_mean']:.2f})"
        )
    return metrics


PAPER_GAP_RANK = {"nao": 1, "amir": 2, "mh5": 3, "lbr": 4}  # Fig. 14: NAO lowest energy, LBR highest


def results_table(results: list, gap, sim: dict) -> str:  # noqa: ANN001
    """One row per robot: retargeting, embodiment gap and rollout, with the paper's gap rank beside ours."""
    evaluation, spread = gap.evaluation, gap.spread
    human = evaluation.human_mean()
    selection = spread.selection()
    seeds = f" ({spread.count} seeds)" if spread.count > 1 else ""
    lines = [
        "| robot | shape error IK / JAM / IMK (similarity-invariant) | IMK peak speed / limit | gap IMK (energy - human) | IMK human percentile | gap rank (paper) | selected | "
        "rollout follows (aligned distance / path size, pace) | rollout EE RMSE (mm) | rollout path distance (mm) | rollout shape error | "
        "rollout joint RMSE (rad) | completed in | rollout energy - human |",
        "|---|---|---:|---:|---:|---|---|---|---:|---:|---:|---:|---|---:|",
    ]
    for result in results:
        robot, m = result.robot, result.metrics()
        shapes = " / ".join(f"{m[k]['similarity_shape_error']:.3f}" for k in ("ik", "jam", "imk"))
        paper = PAPER_GAP_RANK.get(robot, "-")
        row = [
            robot,
            shapes,
            f"{m['imk'].get('peak_speed_over_limit', float('nan')):.2f}",
            f"{spread.gap(robot, 'imk').mean:+.2f} ± {spread.gap(robot, 'imk').std:.2f}",
            f"{spread.percentile(robot, 'imk').text(0)}{seeds}",
            f"{spread.rank_of(robot, 'imk')} ({paper})",
            selection[robot].upper(),
        ]
        if robot in sim:
            r = sim[robot]
            row += [
                f"{'yes' if r['follows'] else 'no'} ({r['aligned_distance_normalised']:.2f}, {r['pace']:.2f})",
                f"{1000 * r['ee_rmse_m']:.1f}",
                f"{1000 * r['path_distance_m']:.1f}",
                f"{r['shape_error']:.3f}",
                f"{r['joint_rmse']:.3f}",
                f"{r['time_to_complete_s']:.2f} s" if r["completed"] else "no",
                f"{r['energy_mean'] - human:+.2f}",
            ]
        else:
            row += ["-"] * 7
        lines.append("| " + " | ".join(row) + " |")
    if spread.count > 1:
        lines.append(
            f"\nGap and human percentile: mean ± std over {spread.count} embodiment models (seeds "
            f"{', '.join(str(x) for x in spread.seeds)}; the first {DEMO_EMBODIMENT_EPOCHS} epochs, the others "
            f"{DEMO_EXTRA_SEED_EPOCHS}); gap rank by the mean gap, '=' a tie within the seed spread; IMK "
            f"ranking over seeds: {spread.ranking_text('imk')}."
        )
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    out: Path = output_folder(args.out)
    out.mkdir(parents=True, exist_ok=True)
    robots = args.robots or list(DEMO_ROBOTS)
    with _stage("Joint matrices (paper §3.3.2, eq. 33) against the human arm K = [[1,2,3],[1,0,2]]"):
        joint_matrix_stage(robots, out)
    with _stage("Demonstration (paper §3.2): the bundled circle drawing, human arm fitted"):
        demo = demonstration_stage(out)
    with _stage("Imitation kinematics (paper §3.3.3, Algorithm 1): IK, JAM and IMK per robot"):
        results = retargeting_stage(demo, robots, out)
    with _stage(
        "Datasets: one LeRobotDataset (v3.0) per robot, observation.state = q_IMK(t), action = q_IMK(t+1)"
    ):
        datasets = datasets_stage(demo, results, out)
    with _stage(
        "Policies: xekbc_ibc trained per robot by lerobot-train "
        "(configs/train/xekbc_ibc_demo.json; the SO-101's xekbc_ibc_so101.json)"
    ):
        policies = policies_stage(datasets, out)
    with _stage(
        f"Embodiment gap (paper §4.2): the human embodiment model, {DEMO_EMBODIMENT_EPOCHS} epochs, "
        f"{DEMO_EMBODIMENT_SEEDS} seeds, scores each reconstruction"
    ):
        gap = gap_stage(demo, results, out)
    with _stage(
        "Simulation (paper §4.3): each policy in PyBullet from the episode's first frame, closed loop"
    ):
        sim = simulation_stage(policies, datasets, gap, out)
    with _stage("Results (robots ordered as the paper; gap rank 1 = smallest embodiment gap)"):
        table = results_table(results, gap, sim)
        write_text(out / "results.md", table)
        print(table)
    print(f"\nresults in {out}/ ({(time.perf_counter() - start) / 60:.1f} min)")
    return 0
