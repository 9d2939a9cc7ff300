"""``xekbc train-config``: the paper's epochs as steps for a dataset of any length, in a file that
``lerobot-train --config_path`` runs as it is."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.cli.main import main
from lerobot_xekbc.policy.schedule import (
    DEMO_EPOCHS,
    PAPER_EPOCHS,
    TEMPLATE_EPOCHS,
    Schedule,
    steps_per_epoch,
    template_for,
    training_config,
)
from lerobot_xekbc.resources import bundled_demo, configs_dir

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def lbr_dataset(tmp_path_factory) -> Path:  # noqa: ANN001
    options = BuildOptions(progress=False, segments=((0.0, 2.0),))
    out = tmp_path_factory.mktemp("train_config")
    return build_datasets([bundled_demo()], ["lbr"], out, options).datasets["lbr"]


def test_an_epoch_counts_the_last_smaller_batch() -> None:
    assert (
        steps_per_epoch(299, 256) == 2 and steps_per_epoch(256, 256) == 1 and steps_per_epoch(1247, 256) == 5
    )
    assert Schedule(299, 256, PAPER_EPOCHS["nao"]).steps == 1000  # configs/train/xekbc_ibc_nao.json
    assert Schedule(1247, 256, PAPER_EPOCHS["lbr"]).steps == 3000


def test_each_robot_config_file_holds_its_template_epochs_over_the_bundled_demo() -> None:
    demo_frames = 299
    for robot in PAPER_EPOCHS:  # the SO-101's file holds its floor (the next test)
        config = json.loads((configs_dir() / "train" / f"xekbc_ibc_{robot}.json").read_text())
        epochs = TEMPLATE_EPOCHS[robot]
        assert config["steps"] == Schedule(demo_frames, config["batch_size"], epochs).steps, robot
    assert TEMPLATE_EPOCHS == PAPER_EPOCHS | {"amir": 500, "so101": DEMO_EPOCHS}  # the paper's, but AMIR's


def test_the_so101_template_is_the_demos_options_with_more_state_noise_over_twice_its_steps() -> None:
    read = lambda name: json.loads((configs_dir() / "train" / f"xekbc_ibc_{name}.json").read_text())  # noqa: E731
    demo, so101 = read("demo"), read("so101")
    assert so101["policy"] == demo["policy"] | {"state_noise_std": 3 * demo["policy"]["state_noise_std"]}
    assert so101["steps"] == 2 * demo["steps"] == so101["save_freq"]
    # the demo's epochs, and the file's steps as the floor: 1,200 on the bundled demo and on a take
    # of 479 frames, 300 epochs of a longer dataset
    for frames, steps in ((299, 1200), (479, 1200), (1247, 2700)):
        assert training_config("so101", "local/x", Path("."), frames)[1].steps == steps, frames
    assert template_for("so101") == "so101" and template_for("lbr") == "lbr" and template_for("ur5") == "demo"
    from lerobot_xekbc.cli.demo_cmd import DEMO_ROBOTS, DEMO_TEMPLATES  # make demo trains the SO-101 with it

    assert DEMO_TEMPLATES == {"so101": "so101"} and set(DEMO_TEMPLATES) <= set(DEMO_ROBOTS)


def test_a_short_dataset_gets_at_least_the_templates_steps() -> None:
    short, long = Schedule(99, 150, 300, min_steps=600), Schedule(1247, 150, 300, min_steps=600)
    assert (short.epoch_steps, short.steps) == (
        300,
        600,
    ) and "raised to the template's 600" in short.describe()
    assert (long.epoch_steps, long.steps) == (2700, 2700) and "raised" not in long.describe()


def test_the_config_takes_the_datasets_robot_and_length_and_lerobot_train_runs_it(
    lbr_dataset: Path, tmp_path: Path, capsys
) -> None:  # noqa: ANN001
    frames = json.loads((lbr_dataset / "meta" / "info.json").read_text())["total_frames"]
    paper = tmp_path / "lbr.json"
    assert main(["train-config", str(lbr_dataset), "--out", str(paper)]) == 0
    config = json.loads(paper.read_text())
    # two seconds of the demo are one batch: 600 epochs are 600 steps, raised to the template's 1,200
    template_steps = json.loads((configs_dir() / "train" / "xekbc_ibc_lbr.json").read_text())["steps"]
    assert PAPER_EPOCHS["lbr"] * steps_per_epoch(frames, 256) < template_steps
    assert config["steps"] == template_steps == config["save_freq"]
    assert config["dataset"] == {"repo_id": "local/xekbc_lbr", "root": str(lbr_dataset.resolve())}
    printed = capsys.readouterr().out
    assert config["policy"]["hidden_dim"] == 256 and "template lbr" in printed and "raised" in printed

    short = tmp_path / "short.json"
    assert (
        main(["train-config", str(lbr_dataset), "--out", str(short), "--epochs", "2", "--batch-size", "32"])
        == 0
    )
    assert json.loads(short.read_text())["steps"] == 2 * steps_per_epoch(frames, 32)
    out = tmp_path / "run"
    command = [str(Path(sys.executable).parent / "lerobot-train"), f"--config_path={short}"]
    command += ["--policy.hidden_dim=16", "--policy.num_layers=1", f"--output_dir={out}"]
    env = {"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"}
    result = subprocess.run(command, capture_output=True, text=True, env=env, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    saved = json.loads((out / "checkpoints" / "last" / "pretrained_model" / "train_config.json").read_text())
    assert saved["steps"] == 2 * steps_per_epoch(frames, 32) and saved["batch_size"] == 32


def test_a_bad_option_or_folder_is_refused_by_name(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    assert main(["train-config", str(tmp_path), "--out", str(tmp_path / "c.json")]) != 0
    assert "not a LeRobotDataset" in capsys.readouterr().err
    assert main(["train-config", str(tmp_path), "--out", str(tmp_path / "c.json"), "--epochs", "0"]) != 0
    assert "--epochs 0" in capsys.readouterr().err and not (tmp_path / "c.json").exists()
