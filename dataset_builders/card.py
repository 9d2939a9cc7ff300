"""The dataset card: what the data is and how it was made, in words a Hub visitor reads."""

from __future__ import annotations

from pathlib import Path

PAPER = "X-EKBC: Cross-Embodiment Kinematic Behavioral Cloning, Machines 2025"
TAGS = ["lerobot_xekbc", "x-ekbc", "retargeting", "imitation-kinematics"]


def front_matter(robot: str) -> str:
    """The YAML header the Hub reads to list the folder as a LeRobot robotics dataset (the tags and
    data files LeRobot's own cards declare), so a dataset uploaded by any means is found as one."""
    tags = "\n".join(f"- {tag}" for tag in ["LeRobot", *TAGS, robot])
    return (
        "---\nlicense: apache-2.0\ntask_categories:\n- robotics\n"
        f"tags:\n{tags}\n"
        "configs:\n- config_name: default\n  data_files: data/*/*.parquet\n---\n\n"
    )


def dataset_description(meta: dict, frames: int, fps: int) -> str:
    """Markdown describing the dataset, from its ``meta/xekbc.json`` content."""
    robot = meta["robot"]
    demos = ", ".join(Path(e["demo"]).name for e in meta["episodes"])
    pairs = "\n".join(
        f"| `{joint}` | {source or 'none (free in imitation kinematics)'} |"
        for joint, source in meta["correspondence"]
    )
    return f"""Right-arm motion of a human demonstrator retargeted to **{robot["title"] or robot["name"]}**
by imitation kinematics ({PAPER}), written with `lerobot_xekbc` {meta["lerobot_xekbc_version"]}.

- {len(meta["episodes"])} demonstration(s) ({demos}), {frames} frames at {fps} fps; task: "{meta["task"]}".
{_state_text(meta)}
- Columns starting with `xekbc.` are not policy inputs: the joint target from the human angles
  (`q_target`, zero where the robot has no counterpart), the three reconstructions (`q_ik`, `q_jam`,
  `q_imk`) and their end-effector poses (`x_*`: position in metres in the robot base frame, quaternion
  x y z w), the scaled human pose (`x_target`), the robot's joint angle matrix (`jam_matrix`), and the
  human arm's angles (`human_q`) and wrist position relative to the shoulder (`human_ee`).
- Joint matrix K = {meta["joint_matrix"]}, motion scaled by d_r / d_h = {meta["scale"]:.3f}.

| robot joint | copies the human joint |
|---|---|
{pairs}

Provenance (source files, reader notes, retargeting parameters, per-episode metrics) is in
`meta/xekbc.json`.
"""


def _state_text(meta: dict) -> str:
    """What ``observation.state`` and ``action`` hold: URDF joints in radians, or LeRobot's motors."""
    robot, lerobot = meta["robot"], meta.get("lerobot")
    chain = f"{robot['urdf']}, chain `{robot['base_link']}` -> `{robot['tip_link']}`"
    if not lerobot:
        return f"""- `observation.state` is the joint position q_t and `action` the next joint position q_(t+1), in radians,
  joints named as in the robot's URDF ({chain}),
  from the **{meta["motion"].upper()}** reconstruction."""
    hands = {e.get("hand", "none") for e in meta["episodes"]}
    gripper = ""
    if lerobot["gripper"]:
        source = (
            "from the demonstrator's thumb-index aperture"
            if hands != {"none"}
            else f"held at {lerobot['gripper_rest']:g} (the capture has no hand keypoints)"
        )
        gripper = (
            f" `{lerobot['gripper']}.pos` is the gripper on {lerobot['gripper_closed']:g} (closed) .. "
            f"{lerobot['gripper_open']:g} (open), {source}."
        )
    return f"""- Robot: LeRobot's `{lerobot["robot_type"]}` (`robot_type` `{lerobot["robot_name"]}`), right arm.
  `observation.state` is the motor position at t and `action` at t+1, named `<motor>.pos` in LeRobot's
  order, arm motors in **{lerobot["units"]}** (from each motor's calibrated zero), from the
  **{meta["motion"].upper()}** reconstruction of the URDF chain ({chain}).{gripper}
  The same motion in radians, URDF joint names, is in `xekbc.q_{meta["motion"]}`."""


def write_card(root: Path, description: str, robot: str) -> Path:
    """Write ``README.md`` at the dataset root: the Hub's front matter, then the description."""
    path = root / "README.md"
    path.write_text(f"{front_matter(robot)}# {root.name}\n\n{description}")
    return path
