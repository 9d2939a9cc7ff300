"""The xekbc_ibc policy through LeRobot's own factory, trainer and loading code."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.resources import bundled_demo, configs_dir

LEROBOT_BIN = Path(sys.executable).parent
ENV = {"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"}


@pytest.fixture(scope="module")
def nao_dataset(tmp_path_factory) -> Path:  # noqa: ANN001
    root = tmp_path_factory.mktemp("nao")
    return build_datasets([bundled_demo()], ["nao"], root, BuildOptions(progress=False)).datasets["nao"]


def test_lerobot_discovers_the_plugin_without_an_import() -> None:
    probe = (
        "from lerobot.utils.import_utils import register_third_party_plugins; register_third_party_plugins(); "
        "from lerobot.configs.policies import PreTrainedConfig; "
        "from lerobot.policies.factory import get_policy_class, _get_policy_cls_from_policy_name; "
        "print('xekbc_ibc' in PreTrainedConfig.get_known_choices(), get_policy_class('xekbc_ibc').__name__)"
    )
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=ENV, cwd="/")
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.split()[-2:] == ["True", "XekbcIBCPolicy"]


def test_lerobot_train_trains_checkpoints_resumes_and_reloads(nao_dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "train"
    common = ["--policy.push_to_hub=false", "--policy.device=cpu", "--num_workers=0", "--log_freq=5"]
    first = subprocess.run(
        [
            str(LEROBOT_BIN / "lerobot-train"),
            "--policy.type=xekbc_ibc",
            "--dataset.repo_id=local/xekbc_nao",
            f"--dataset.root={nao_dataset}",
            "--steps=6",
            "--save_freq=3",
            "--batch_size=64",
            "--policy.hidden_dim=64",
            "--policy.num_layers=2",
            f"--output_dir={out}",
            *common,
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=tmp_path,
    )
    assert first.returncode == 0, first.stderr[-3000:]
    assert "info_nce" in first.stdout + first.stderr
    assert {p.name for p in (out / "checkpoints").iterdir()} == {"000003", "000006", "last"}
    resumed = subprocess.run(
        [
            str(LEROBOT_BIN / "lerobot-train"),
            "--resume=true",
            f"--config_path={out / 'checkpoints' / 'last' / 'pretrained_model' / 'train_config.json'}",
            "--steps=9",
            *common,
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=tmp_path,
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert (out / "checkpoints" / "000009").is_dir()
    step = json.loads((out / "checkpoints" / "last" / "training_state" / "training_step.json").read_text())
    assert step["step"] == 9

    # LeRobot's own loading code, in a fresh interpreter.
    probe = f"""
import json, torch
from lerobot.utils.import_utils import register_third_party_plugins
register_third_party_plugins()
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.factory import get_policy_class, make_pre_post_processors
from lerobot.datasets.lerobot_dataset import LeRobotDataset
path = "{out / "checkpoints" / "last" / "pretrained_model"}"
cfg = PreTrainedConfig.from_pretrained(path)
policy = get_policy_class(cfg.type).from_pretrained(path)
pre, post = make_pre_post_processors(policy.config, pretrained_path=path)
dataset = LeRobotDataset("local/xekbc_nao", root="{nao_dataset}")
policy.reset()
actions = []
for i in range(0, 60, 3):
    frame = {{"observation.state": dataset[i]["observation.state"]}}
    actions.append(post(policy.select_action(pre(frame))).squeeze(0).tolist())
meta = json.load(open("{nao_dataset / "meta" / "xekbc.json"}"))
step = next(s for s in pre.steps if type(s).__name__ == "JointNormalizerStep")
print(json.dumps({{"type": cfg.type, "actions": actions, "lower": meta["joint_limits"]["lower"],
                  "upper": meta["joint_limits"]["upper"], "bounds": step.statistics.step_high.tolist()}}))
"""
    loaded = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=ENV, cwd="/")
    assert loaded.returncode == 0, loaded.stderr[-3000:]
    report = json.loads(loaded.stdout.strip().splitlines()[-1])
    actions = np.array(report["actions"])
    assert report["type"] == "xekbc_ibc" and actions.shape == (20, 5) and np.isfinite(actions).all()
    assert (actions >= np.array(report["lower"]) - 1e-6).all() and (
        actions <= np.array(report["upper"]) + 1e-6
    ).all()
    assert (
        np.abs(np.array(report["bounds"])).max() > 0
    )  # bounds learned from the data travelled in the checkpoint's processor files


def _train(dataset: Path, out: Path, *options: str, steps: int = 4) -> subprocess.CompletedProcess:
    """A small xekbc_ibc run of ``lerobot-train`` on ``dataset`` into ``out``, logging every step."""
    return subprocess.run(
        [
            str(LEROBOT_BIN / "lerobot-train"),
            "--policy.type=xekbc_ibc",
            f"--dataset.repo_id=local/{dataset.name}",
            f"--dataset.root={dataset}",
            f"--steps={steps}",
            "--log_freq=1",
            "--batch_size=32",
            "--policy.hidden_dim=32",
            "--policy.num_layers=2",
            "--policy.push_to_hub=false",
            "--policy.device=cpu",
            "--num_workers=0",
            f"--output_dir={out}",
            *options,
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=out.parent,
    )


def test_previous_state_column_and_lerobots_window_train_the_same(nao_dataset: Path, tmp_path: Path) -> None:
    runs = {
        source: _train(nao_dataset, tmp_path / source, f"--policy.previous_state={source}")
        for source in ("column", "window")
    }
    losses = {}
    for source, run in runs.items():
        assert run.returncode == 0, run.stderr[-3000:]
        losses[source] = [
            line.split("info_nce:")[1].split()[0]
            for line in (run.stdout + run.stderr).splitlines()
            if "info_nce:" in line
        ]
    assert (
        len(losses["column"]) == 4 and losses["column"] == losses["window"]
    )  # the same samples, step for step


def _recorded_dataset(root: Path) -> Path:
    """Two joints moving smoothly, as a robot records them: observation.state and action only."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    vector = {"dtype": "float32", "shape": (2,), "names": ["shoulder", "elbow"]}
    dataset = LeRobotDataset.create(
        "local/recorded", 30, {"observation.state": vector, "action": vector}, root=root, use_videos=False
    )
    for episode in range(2):
        q = 0.5 * np.sin(np.linspace(0, 3, 61)[:, None] + [episode, 2 * episode]).astype(np.float32)
        for t in range(60):
            dataset.add_frame({"observation.state": q[t], "action": q[t + 1], "task": "reach"})
        dataset.save_episode()
    dataset.finalize()
    return root


def test_a_dataset_without_the_previous_state_column_is_refused_by_name(tmp_path: Path) -> None:
    toy = _recorded_dataset(tmp_path / "recorded")
    refused = _train(toy, tmp_path / "column")
    assert refused.returncode != 0
    assert (
        "observation.xekbc_previous_state" in refused.stderr
        and "--policy.previous_state=window" in refused.stderr
    )
    assert _train(toy, tmp_path / "window", "--policy.previous_state=window").returncode == 0


def test_every_training_config_parses_with_lerobot(tmp_path: Path, nao_dataset: Path) -> None:
    configs = sorted((configs_dir() / "train").glob("xekbc_ibc_*.json"))
    assert {p.stem for p in configs} == {
        "xekbc_ibc_nao",
        "xekbc_ibc_amir",
        "xekbc_ibc_mh5",
        "xekbc_ibc_lbr",
        "xekbc_ibc_demo",
        "xekbc_ibc_so101",  # the demo's policy options, more state noise (tests/test_train_config.py)
        "xekbc_ibc_merged",  # trained by lerobot-train in tests/test_merged_dataset.py
    }
    for path in configs:
        spec = json.loads(path.read_text())
        assert spec["policy"]["type"] == "xekbc_ibc" and spec["policy"]["optimizer_lr"] == 1e-3
    demo = configs_dir() / "train" / "xekbc_ibc_demo.json"
    result = subprocess.run(
        [
            str(LEROBOT_BIN / "lerobot-train"),
            f"--config_path={demo}",
            f"--dataset.root={nao_dataset}",
            "--steps=2",
            "--save_freq=2",
            f"--output_dir={tmp_path / 'run'}",
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    saved = json.loads(
        (tmp_path / "run" / "checkpoints" / "last" / "pretrained_model" / "config.json").read_text()
    )
    assert saved["hidden_dim"] == 128 and saved["num_negatives"] == 128
    assert saved["energy"] == "quadratic"
    assert saved["counter_examples"] == {"type": "model", "fraction": 0.5, "std": 0.15}


def _toy_dataset(root: Path) -> Path:
    """One joint; from every state the demonstrated next state is 0.3 rad above or below it."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    rng = np.random.default_rng(0)
    features = {
        "observation.state": {"dtype": "float32", "shape": (1,), "names": ["j"]},
        "action": {"dtype": "float32", "shape": (1,), "names": ["j"]},
    }
    dataset = LeRobotDataset.create("local/toy", 30, features, root=root, use_videos=False)
    for _ in range(4):
        for q in rng.uniform(-1, 1, 100).astype(np.float32):
            step = np.float32(0.3 if rng.random() < 0.5 else -0.3)
            dataset.add_frame(
                {"observation.state": np.array([q]), "action": np.array([q + step]), "task": "toy"}
            )
        dataset.save_episode()
    dataset.finalize()
    return root


def _batches(dataset, steps: int, size: int, seed: int = 0):  # noqa: ANN001, ANN202
    columns = dataset.hf_dataset.with_format("numpy")
    states = torch.as_tensor(np.stack(columns["observation.state"])).reshape(len(columns), -1)
    actions = torch.as_tensor(np.stack(columns["action"])).reshape(len(columns), -1)
    generator = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        index = torch.randint(0, len(states), (size,), generator=generator)
        yield {"observation.state": torch.stack((states[index], states[index]), 1), "action": actions[index]}


def _three_joint_policy(meta, **options):  # noqa: ANN001, ANN003, ANN202
    """A small policy with its processors on ``policy_fixtures``' dataset."""
    from policy_fixtures import small_config

    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    return PolicyWithProcessors.for_dataset(small_config(meta, **options), meta)


@pytest.mark.parametrize("counter_examples", ["uniform", "batch"])
def test_ibc_lands_on_the_modes_where_an_mse_regressor_averages(
    tmp_path: Path, counter_examples: str
) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_xekbc.ebm import EnergyMLP
    from lerobot_xekbc.policy import XekbcIBCConfig
    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    root = _toy_dataset(tmp_path / "toy")
    meta = LeRobotDatasetMetadata("local/toy", root=root)
    dataset = LeRobotDataset("local/toy", root=root)
    features = dataset_to_policy_features(meta.features)
    torch.manual_seed(0)
    config = XekbcIBCConfig(
        input_features={"observation.state": features["observation.state"]},
        output_features={"action": features["action"]},
        device="cpu",
        hidden_dim=64,
        num_layers=2,
        num_negatives=64,
        inference_seed=0,
        counter_examples={"type": counter_examples},
    )
    policy = PolicyWithProcessors.for_dataset(config, meta)
    optimiser = torch.optim.Adam(policy.parameters(), lr=1e-3)
    for batch in _batches(dataset, 400, 128):
        loss, _ = policy.forward(batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    # The same MLP body, trained with MSE on the joint step.
    regressor = EnergyMLP(2, 0, 64, 2)
    optimiser = torch.optim.Adam(regressor.parameters(), lr=1e-3)
    for batch in _batches(dataset, 400, 128, seed=1):
        q = batch["observation.state"][:, -1]
        prediction = regressor.net(torch.cat((q, torch.zeros_like(q)), dim=1))
        loss = torch.nn.functional.mse_loss(prediction, batch["action"] - q)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    q = torch.linspace(-0.9, 0.9, 50).unsqueeze(1)
    policy.eval()
    policy.reset()
    ibc_steps = (policy.select_action({"observation.state": torch.stack((q, q), 1)}) - q).squeeze(1)
    with torch.no_grad():
        mse_steps = regressor.net(torch.cat((q, torch.zeros_like(q)), dim=1)).squeeze(1)
    on_a_mode = (torch.abs(ibc_steps.abs() - 0.3) < 0.06).float().mean()
    assert on_a_mode > 0.9, ibc_steps
    assert (mse_steps.abs() < 0.1).float().mean() > 0.9, mse_steps  # between the modes
    assert 0.2 < (ibc_steps > 0).float().mean() < 0.8  # both modes are used


def test_counter_example_options_that_cannot_work_are_refused() -> None:
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_xekbc.policy import XekbcIBCConfig
    from lerobot_xekbc.policy.counter_examples import BatchCounterExamples, ModelCounterExamples

    features = {
        "input_features": {"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(3,))},
        "output_features": {"action": PolicyFeature(type=FeatureType.ACTION, shape=(3,))},
    }
    with pytest.raises(ValueError, match=r"counter_examples \(batch\): fraction must be in \(0, 1\]"):
        BatchCounterExamples(fraction=1.5)
    with pytest.raises(ValueError, match=r"counter_examples \(model\): fraction must be in"):
        ModelCounterExamples(fraction=0.0)
    with pytest.raises(ValueError, match=r"counter_examples \(batch\): std must be positive"):
        XekbcIBCConfig(**features, counter_examples={"type": "batch", "std": 0.0})
    with pytest.raises(ValueError, match="counter_examples type must be one of"):
        XekbcIBCConfig(**features, counter_examples={"type": "gaussian"})
    with pytest.raises(ValueError, match="energy must be one of"):
        XekbcIBCConfig(**features, energy="gaussian")
    chosen = XekbcIBCConfig(**features, counter_examples={"type": "model", "fraction": 0.25})
    assert chosen.counter_examples == ModelCounterExamples(fraction=0.25, std=0.15)


@pytest.mark.parametrize("energy", ["mlp", "quadratic"])
def test_model_counter_examples_lie_around_the_energys_minimum(energy: str) -> None:
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_xekbc.policy import XekbcIBCConfig, XekbcIBCPolicy
    from lerobot_xekbc.policy.action_search import energy_minimum
    from lerobot_xekbc.policy.processor_steps import MEAN_STEP, OBS_VELOCITY

    features = {
        "input_features": {"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(3,))},
        "output_features": {"action": PolicyFeature(type=FeatureType.ACTION, shape=(3,))},
    }
    torch.manual_seed(0)
    config = XekbcIBCConfig(
        **features,
        device="cpu",
        energy=energy,
        counter_examples={"type": "model"},
        hidden_dim=16,
        num_layers=2,
    )
    policy = XekbcIBCPolicy(config)
    state, mean_step = torch.rand(64, 6) * 2 - 1, torch.tensor([0.1, -0.2, 0.0])
    centre = energy_minimum(policy.energy, state, mean_step, config.sigma, config.sigma_shrink)
    assert centre.shape == (64, 3) and (centre.abs() <= 1).all()
    if energy == "quadratic":
        assert torch.allclose(centre, policy.energy.minimum(state).clamp(-1, 1))
    # Lower than where the search starts (the mean step) and than uniform draws, for every state.
    start = mean_step.expand(64, 1, 3)
    with torch.no_grad():
        at_centre = policy.energy(state, centre.unsqueeze(1))[:, 0]
        assert (at_centre <= policy.energy(state, start)[:, 0] + 1e-6).all()
        uniform = policy.energy(state, torch.rand(64, 32, 3) * 2 - 1).min(dim=1).values
        assert (at_centre <= uniform + 1e-6).float().mean() > 0.9
    policy.train()
    batch = {
        "observation.state": state[:, :3],
        OBS_VELOCITY: state[:, 3:],
        "action": torch.rand(64, 3) * 2 - 1,
        MEAN_STEP: mean_step,
    }
    loss, _ = policy.forward(batch)
    loss.backward()
    assert torch.isfinite(loss) and all(
        p.grad is not None and torch.isfinite(p.grad).all() for p in policy.parameters()
    )


def test_state_noise_perturbs_training_states_only(tmp_path: Path) -> None:
    """The pre-processor perturbs q_t and q_(t-1) of windows that carry an action (training batches),
    by the configured standard deviation, and leaves observations without an action alone."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from policy_fixtures import REPO_ID, write_dataset

    from lerobot_xekbc.policy.processor_steps import OBS_VELOCITY

    meta = LeRobotDatasetMetadata(REPO_ID, root=write_dataset(tmp_path / "data"))
    noisy = _three_joint_policy(meta, state_noise_std=0.05)
    window = torch.tensor([[0.1, 0.2, 0.3], [0.12, 0.19, 0.3]]).expand(4096, 2, 3)
    batch = {"observation.state": window, "action": window[:, 1] + 0.01}
    torch.manual_seed(1)
    perturbed = noisy.pre(batch)
    normaliser = noisy.pre.steps[-1].normaliser(window)
    q, q_previous = window[:, 1], window[:, 0]
    half_range = (normaliser.statistics.state_high - normaliser.statistics.state_low) / 2
    measured = (perturbed["observation.state"] - normaliser.position(q)).std(dim=0) * half_range
    assert torch.allclose(measured, torch.full((3,), 0.05), rtol=0.05), measured
    assert not torch.allclose(perturbed[OBS_VELOCITY], normaliser.velocity(q, q_previous))
    assert not torch.allclose(perturbed["action"], normaliser.step(batch["action"] - q))  # from the noisy q_t
    observed = noisy.pre({"observation.state": window})
    assert torch.equal(observed["observation.state"], normaliser.position(q))
    assert torch.equal(observed[OBS_VELOCITY], normaliser.velocity(q, q_previous))


def test_push_to_hub_uploads_a_checkpoint_that_loads_back(
    nao_dataset: Path, tmp_path: Path, monkeypatch
) -> None:  # noqa: ANN001
    """LeRobot's own push path (PreTrainedPolicy.push_model_to_hub) with the Hub replaced by a folder."""
    import shutil

    import lerobot.policies.pretrained as pretrained
    from lerobot.configs.train import TrainPipelineConfig
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    from lerobot.policies.factory import get_policy_class

    out = tmp_path / "train"
    result = _train(nao_dataset, out, "--save_freq=2", steps=2)
    assert result.returncode == 0, result.stderr[-3000:]
    checkpoint = out / "checkpoints" / "last" / "pretrained_model"
    hub = tmp_path / "hub"

    class FolderHub:
        def create_repo(self, repo_id: str, **kwargs):  # noqa: ANN003, ANN201
            return type("Repo", (), {"repo_id": repo_id})()

        def upload_folder(self, repo_id: str, folder_path, **kwargs):  # noqa: ANN001, ANN003, ANN201
            shutil.copytree(folder_path, hub / repo_id)
            url = f"file://{hub / repo_id}"
            return type("Commit", (), {"commit_url": url, "repo_url": type("Url", (), {"url": url})()})()

    monkeypatch.setattr(pretrained, "HfApi", FolderHub)
    monkeypatch.setattr(
        pretrained.ModelCard, "validate", lambda self, *a, **k: None
    )  # the Hub's YAML check is online
    cfg = TrainPipelineConfig.from_pretrained(checkpoint)
    policy = get_policy_class("xekbc_ibc").from_pretrained(checkpoint)
    policy.config.repo_id = "someone/xekbc_ibc_nao"
    policy.push_model_to_hub(cfg)
    uploaded = hub / "someone" / "xekbc_ibc_nao"
    assert {"config.json", "model.safetensors", "train_config.json", "README.md"} <= {
        p.name for p in uploaded.iterdir()
    }
    card = (uploaded / "README.md").read_text()
    assert (
        "pip install lerobot_policy_xekbc" in card
        and "`observation.state` | (5,) | joint positions, rad" in card
    )
    reloaded = get_policy_class("xekbc_ibc").from_pretrained(uploaded)
    for name, tensor in policy.state_dict().items():
        assert torch.equal(tensor, reloaded.state_dict()[name]), name


def test_nao_policy_fed_its_own_actions_follows_the_demonstration(nao_dataset: Path) -> None:
    """The demo schedule (configs/train/xekbc_ibc_demo.json), trained in-process for three seeds:
    rolled out from the first state with no simulator, the joint RMSE to the demonstration is
    under half that of holding the first pose (median over seeds), and no seed does worse than holding."""
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_xekbc.datasets import read_info
    from lerobot_xekbc.policy import XekbcIBCConfig
    from lerobot_xekbc.policy.offline_metrics import compare_with_hold, own_action_rollout
    from lerobot_xekbc.policy.training import dataset_tensors, train_in_process
    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    spec = json.loads((configs_dir() / "train" / "xekbc_ibc_demo.json").read_text())
    options = {k: v for k, v in spec["policy"].items() if k not in ("type", "device", "push_to_hub")}
    info = read_info(nao_dataset, "local/xekbc_nao")
    meta = info.meta
    states, actions = dataset_tensors(info)
    features = dataset_to_policy_features(meta.features)
    ratios = []
    for seed in (1000, 1, 2):
        torch.manual_seed(seed)
        config = XekbcIBCConfig(
            input_features={"observation.state": features["observation.state"]},
            output_features={"action": features["action"]},
            device="cpu",
            inference_seed=0,
            **options,
        )
        policy = PolicyWithProcessors.for_dataset(config, meta)
        train_in_process(policy, states, actions, spec["steps"], spec["batch_size"], seed)
        rollout = own_action_rollout(policy, states).numpy()
        assert np.isfinite(rollout).all()
        ratios.append(compare_with_hold(rollout, states.numpy()).ratio)
    print("rollout / hold per seed:", ratios)
    assert float(np.median(ratios)) < 0.5, ratios
    assert max(ratios) < 1.0, ratios


def test_a_joint_the_data_never_moves_stays_bounded_under_state_noise(tmp_path: Path) -> None:
    """A joint held still in every frame gets room for the training noise in its normalisation and
    its step bounds, instead of a near-zero range that would turn the noise into huge inputs."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_xekbc.policy import JointStepNormaliser, XekbcIBCConfig
    from lerobot_xekbc.policy.processor_xekbc_ibc import statistics_for

    features = {
        "observation.state": {"dtype": "float32", "shape": (2,), "names": ["moving", "still"]},
        "action": {"dtype": "float32", "shape": (2,), "names": ["moving", "still"]},
    }
    dataset = LeRobotDataset.create("local/still", 30, features, root=tmp_path / "still", use_videos=False)
    q = np.sin(np.linspace(0, 6, 61)).astype(np.float32)
    for t in range(60):
        dataset.add_frame(
            {
                "observation.state": np.array([q[t], 0.5], np.float32),
                "action": np.array([q[t + 1], 0.5], np.float32),
                "task": "still",
            }
        )
    dataset.save_episode()
    dataset.finalize()
    meta = LeRobotDatasetMetadata("local/still", root=tmp_path / "still")
    policy_features = dataset_to_policy_features(meta.features)
    config = XekbcIBCConfig(
        input_features={"observation.state": policy_features["observation.state"]},
        output_features={"action": policy_features["action"]},
        device="cpu",
        state_noise_std=0.01,
        hidden_dim=16,
        num_layers=1,
    )
    statistics = statistics_for(config, meta.stats, meta)
    torch.manual_seed(0)
    noisy = torch.tensor([[0.0, 0.5]]) + 0.01 * torch.randn(256, 2)
    previous = torch.tensor([[0.0, 0.5]]) + 0.01 * torch.randn(256, 2)
    state = JointStepNormaliser(statistics).state(noisy, previous)
    assert state.abs().max() < 10, state.abs().max()
    assert float(statistics.step_high[1] - statistics.step_low[1]) >= 6 * 0.01 - 1e-6
    assert float(statistics.state_high[1] - statistics.state_low[1]) >= 6 * 0.01 - 1e-6


def test_teacher_forced_error_is_zero_for_the_demonstration_and_one_for_holding_still() -> None:
    from lerobot_xekbc.policy.offline_metrics import teacher_forced_error

    time = torch.linspace(0, 3, 40)
    states = torch.stack((torch.sin(time), torch.cos(time)), dim=1)
    actions = torch.cat((states[1:], states[-1:] + (states[-1:] - states[-2:-1])))

    class Replay:  # returns the demonstrated next frame of each window's last state
        def eval(self) -> None: ...
        def reset(self) -> None: ...
        def select_action(self, batch: dict) -> torch.Tensor:
            last = batch["observation.state"][:, -1]
            return actions[[int(torch.argmin((states - q).norm(dim=1))) for q in last]]

    class Hold(Replay):
        def select_action(self, batch: dict) -> torch.Tensor:
            return batch["observation.state"][:, -1].clone()

    assert teacher_forced_error(Replay(), states, actions) == pytest.approx(0.0, abs=1e-6)
    assert teacher_forced_error(Hold(), states, actions) == pytest.approx(1.0)


def test_step_shares_split_a_pick_along_and_across_the_demonstrated_step() -> None:
    from lerobot_xekbc.policy.offline_metrics import step_shares

    time = torch.linspace(0, 3, 40)
    states = torch.stack((torch.sin(time), torch.cos(time)), dim=1)
    actions = torch.cat((states[1:], states[-1:] + (states[-1:] - states[-2:-1])))
    steps = actions - states
    turn = torch.stack((-steps[:, 1], steps[:, 0]), dim=1)  # each step turned by 90 degrees

    class Picks:  # each frame's step as a share of the demonstrated one plus a share of its normal
        def __init__(self, along: float, across: float) -> None:
            self.along, self.across = along, across

        def eval(self) -> None: ...
        def reset(self) -> None: ...
        def select_action(self, batch: dict) -> torch.Tensor:
            window = batch["observation.state"]
            assert torch.equal(window[:, 1], states[1:]) and torch.equal(window[:, 0], states[:-1])
            return states[1:] + self.along * steps[1:] + self.across * turn[1:]

    for along, across in ((1.0, 0.0), (0.5, 0.0), (0.8, 0.3), (-1.0, 0.0)):
        shares = step_shares(Picks(along, across), states, actions)
        assert len(shares.along) == len(states) - 1
        assert shares.median_along == pytest.approx(along, abs=1e-5)
        assert shares.median_across == pytest.approx(across, abs=1e-5)


def test_step_shares_take_the_previous_state_column_and_leave_frames_at_rest_out() -> None:
    from lerobot_xekbc.policy.offline_metrics import step_shares

    states = torch.tensor([[0.0, 0.0], [0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.0, 0.0], [0.0, 0.1]])
    previous = torch.tensor([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.1, 0.0], [0.0, 0.0], [0.0, 0.0]])
    actions = torch.tensor([[0.0, -0.1], [0.1, 0.0], [0.2, 0.0], [0.3, 0.0], [0.0, 0.1], [0.0, 0.2]])

    class HalfStep:  # half the window's own velocity: zero at rest
        def eval(self) -> None: ...
        def reset(self) -> None: ...
        def select_action(self, batch: dict) -> torch.Tensor:
            window = batch["observation.state"]
            assert torch.equal(window[:, 0], previous) and torch.equal(window[:, 1], states)
            return window[:, 1] + 0.5 * (actions - states)

    shares = step_shares(HalfStep(), states, actions, previous=previous)
    assert len(shares.along) == 6  # every frame moves towards its action
    assert np.allclose(shares.along, 0.5, atol=1e-6) and np.allclose(shares.across, 0.0, atol=1e-6)
    still = actions.clone()
    still[0] = states[0]  # frame 0 at rest
    assert len(step_shares(HalfStep(), states, still, previous=previous).along) == 5


def test_correction_gain_is_one_for_stepping_back_to_the_demonstration_and_zero_for_ignoring_it() -> None:
    from lerobot_xekbc.policy.offline_metrics import correction_gain

    time = torch.linspace(0, 3, 40)
    states = torch.stack((torch.sin(time), torch.cos(time)), dim=1)
    actions = torch.cat((states[1:], states[-1:] + (states[-1:] - states[-2:-1])))

    class BackToThePath:  # the demonstrated next frame of the nearest demonstrated state
        def eval(self) -> None: ...
        def reset(self) -> None: ...
        def select_action(self, batch: dict) -> torch.Tensor:
            last = batch["observation.state"][:, -1]
            return actions[[int(torch.argmin((states - q).norm(dim=1))) for q in last]]

    class KeepsGoing(BackToThePath):  # the demonstrated step, from wherever it is
        def select_action(self, batch: dict) -> torch.Tensor:
            window = batch["observation.state"]
            return window[:, -1] + (window[:, -1] - window[:, 0])

    assert correction_gain(BackToThePath(), states, offset=0.02) == pytest.approx(1.0, abs=0.02)
    assert correction_gain(KeepsGoing(), states, offset=0.02) == pytest.approx(0.0, abs=1e-6)
