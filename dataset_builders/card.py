"""The dataset card: what the data is and how it was made, in words a Hub visitor reads."""

from __future__ import annotations

from pathlib import Path

PAPER = "X-EKBC: Cross-Embodiment Kinematic Behavioral Cloning, Machines 2025"
TAGS = ["lerobot_xekbc", "x-ekbc", "retargeting", "imitation-kinematics"]


def front_matter(robot: str, tags: list[str] | None = None) -> str:
    """The YAML header the Hub reads to list the folder as a LeRobot robotics dataset (the tags and
    data files LeRobot's own cards declare), so a dataset uploaded by any means is found as one."""
    tags = "\n".join(f"- {tag}" for tag in ["LeRobot", *TAGS, robot, *(tags or [])])
    return (
        "---\nlicense: apache-2.0\ntask_categories:\n- robotics\n"
        f"tags:\n{tags}\n"
        "configs:\n- config_name: default\n  data_files: data/*/*.parquet\n---\n\n"
    )


def _previous_text(meta: dict) -> str:
    """Which frame ``observation.xekbc_previous_state`` holds: the one before, or k before."""
    frames = int(meta.get("velocity_frames") or 1)
    return "of the frame before" if frames == 1 else f"{frames} frames before (`velocity_frames`)"


def dataset_description(meta: dict, frames: int, fps: int) -> str:
    """Markdown describing the dataset, from its ``meta/xekbc.json`` content."""
    demos = ", ".join(Path(e["demo"]).name for e in meta["episodes"])
    pairs = "\n".join(
        f"| `{joint}` | {source or 'none (free in imitation kinematics)'} |"
        for joint, source in meta["correspondence"]
    )
    return f"""{_motion_text(meta)} of a human demonstrator retargeted to **{_robot_text(meta)}**
by imitation kinematics ({PAPER}), written with `lerobot_xekbc` {meta["lerobot_xekbc_version"]}.

- {len(meta["episodes"])} demonstration(s) ({demos}), {frames} frames at {fps} fps; task: "{meta["task"]}".
{_state_text(meta)}
- `observation.xekbc_previous_state` is the state {_previous_text(meta)} (an episode's first frame
  standing in before it), which the `xekbc_ibc` policy reads as its velocity input while training;
  other policies ignore it.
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


def _arm(meta: dict) -> str:
    return meta.get("demonstration_options", {}).get("arm", "right")


def _motion_text(meta: dict) -> str:
    """The demonstrator's arm the data is of: right, left (fitted on the mirrored body) or both."""
    arm = _arm(meta)
    if arm == "both":
        return "Two-arm motion (left and right, the left fitted as the right arm of the mirrored body)"
    if arm == "left":
        return "Left-arm motion (fitted as the right arm of the body mirrored across its sagittal plane)"
    return "Right-arm motion"


def _robot_text(meta: dict) -> str:
    robot = meta["robot"]
    name = robot["title"] or robot["name"]
    return f"{name}, two of them (left and right)" if _arm(meta) == "both" else name


def _state_text(meta: dict) -> str:
    """What ``observation.state`` and ``action`` hold: URDF joints in radians, or LeRobot's motors."""
    robot, lerobot = meta["robot"], meta.get("lerobot")
    chain = f"{robot['urdf']}, chain `{robot['base_link']}` -> `{robot['tip_link']}`"
    if _arm(meta) == "both":
        return _pair_text(meta, chain)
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
    return f"""- Robot: LeRobot's `{lerobot["robot_type"]}` (`robot_type` `{lerobot["robot_name"]}`), {_arm(meta)} arm.
  `observation.state` is the motor position at t and `action` at t+1, named `<motor>.pos` in LeRobot's
  order, arm motors in **{lerobot["units"]}** (from each motor's calibrated zero), from the
  **{meta["motion"].upper()}** reconstruction of the URDF chain ({chain}).{gripper}
  The same motion in radians, URDF joint names, is in `xekbc.q_{meta["motion"]}`."""


def _pair_text(meta: dict, chain: str) -> str:
    """What ``observation.state`` and ``action`` hold for a pair of arms."""
    lerobot, pair = meta.get("lerobot"), meta["bimanual"]
    motion = meta["motion"]
    names = f"`{pair['names'][0]}` .. `{pair['names'][-1]}`"
    if lerobot:
        units = f"each arm's motors as LeRobot's `{lerobot['robot_type']}` names them, arm motors in **{lerobot['units']}**"
    else:
        units = "each arm's joints named as in the robot's URDF, in radians"
    gripper = ""
    if lerobot and lerobot["gripper"]:
        hands = {arm: {e["arms"][arm].get("hand", "none") for e in meta["episodes"]} for arm in pair["arms"]}
        sources = ", ".join(
            f"`{arm}_{lerobot['gripper']}.pos` "
            + (
                "from that hand's thumb-index aperture"
                if hand != {"none"}
                else f"held at {lerobot['gripper_rest']:g}"
            )
            for arm, hand in hands.items()
        )
        gripper = f"\n  Grippers on {lerobot['gripper_closed']:g} (closed) .. {lerobot['gripper_open']:g} (open): {sources}."
    return f"""- Robot: a pair of the card's arms (`robot_type` `{pair["robot_type"]}`), left then right.
  `observation.state` is the position at t and `action` at t+1 of every left-arm entry, then every
  right-arm one, each prefixed with its arm ({names}), {units}, from the **{motion.upper()}**
  reconstruction of the URDF chain ({chain}). The left arm is the card's arm driven by the
  demonstrator's left arm mirrored into a right arm. Each arm's radians and retargeting columns are
  under `xekbc.left_*` and `xekbc.right_*` (`xekbc.left_q_{motion}`, ...).{gripper}"""


def merged_description(meta: dict, frames: int, fps: int) -> str:
    """Markdown describing a cross-embodiment dataset (several robots in one shared joint layout)."""
    merged = meta["cross_embodiment"]
    demos = ", ".join(Path(e["demo"]).name for e in meta["episodes"])
    rows = "\n".join(
        f"| {r['index']} | `{name}` | {r['robot']['title'] or name} | {len(r['joint_names'])} | "
        f"{', '.join(f'`{j}`' for j in r['joint_names'])} | {r['indices']} | {len(r['episodes'])} |"
        for name, r in merged["robots"].items()
    )
    size = len(merged["names"])
    return f"""A **cross-embodiment dataset**: right-arm motion of a human demonstrator retargeted by imitation
kinematics ({PAPER}) to {len(merged["robots"])} robots ({", ".join(merged["robots"])}), every robot's
episodes in one LeRobotDataset, written with `lerobot_xekbc` {meta["lerobot_xekbc_version"]}.

- {len(meta["episodes"])} demonstration(s) ({demos}) per robot, {frames} frames at {fps} fps; task: "{meta["task"]}".
- `observation.state` (q_t) and `action` (q_(t+1)) have {size} entries for every robot: the joint angle
  matrix Q(q) (units x roll, pitch, yaw) of the robot's joint matrix, aligned with virtual units to the
  {merged["units"]} units of `{merged["reference_robot"]}`, in radians, from the **{meta["motion"].upper()}**
  reconstruction. A robot's joints are the entries `indices` below (in its chain order); its other entries are 0.
- `observation.embodiment` is the robot of the frame: a one-hot robot id, then its aligned joint matrix and
  its lower and upper joint limits per entry; `xekbc.robot_id` is the id.
- `stats.json` pools the robots; each robot's own statistics, joint names, slots, mask, card and metrics
  are in `meta/xekbc.json` (`cross_embodiment.robots`).

| id | robot | card | joints | names | indices | episodes |
|---|---|---|---|---|---|---|
{rows}
"""


def write_card(root: Path, description: str, robot: str, tags: list[str] | None = None) -> Path:
    """Write ``README.md`` at the dataset root: the Hub's front matter, then the description."""
    path = root / "README.md"
    path.write_text(f"{front_matter(robot, tags)}# {root.name}\n\n{description}")
    return path
