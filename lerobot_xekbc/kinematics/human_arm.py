"""The demonstrator's right arm as a URDF chain with its segment lengths as parameters.

Base frame: the torso frame with its origin at the right shoulder (x forward, y left, z up).
Zero pose: the arm straight forward, palm down, elbow flexing toward the body's midline.

    shoulder_roll  (x)  rotation about the torso's forward axis
    shoulder_pitch (y)  + lowers the arm (the arm hangs at +pi/2)
    shoulder_yaw   (z)  + swings the arm toward the midline
    elbow_roll     (x)  rotation of the upper arm about its own length (humeral rotation)
    elbow_yaw      (z)  elbow flexion, 0 = straight
    wrist_pitch    (y)  wrist flexion / extension            (7-DoF model)
    wrist_yaw      (z)  radial / ulnar deviation             (7-DoF model)

Its derived joint matrix is the paper's K_human: [[1,2,3],[1,0,2]] (5 DoF), plus [0,1,2] (7 DoF).
Shoulder roll and elbow roll both twist the upper arm when it points forward: body keypoints fix
only their combination, so the keypoint fit holds shoulder roll at its rest value (0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.kinematics.robot_model import RobotModel

HUMAN_JOINTS_5DOF = ("shoulder_roll", "shoulder_pitch", "shoulder_yaw", "elbow_roll", "elbow_yaw")
HUMAN_JOINTS_7DOF = HUMAN_JOINTS_5DOF + ("wrist_pitch", "wrist_yaw")

# Joint ranges (rad) in the convention above, from typical adult ranges of motion: shoulder
# flexion -60..180 deg, abduction -30..180 deg, humeral rotation about 90 deg each way, elbow
# flexion 0..150 deg, wrist flexion/extension +-70 deg, deviation -30..20 deg.
HUMAN_JOINT_LIMITS: dict[str, tuple[float, float]] = {
    "shoulder_roll": (-1.5708, 1.5708),
    "shoulder_pitch": (-1.7453, 2.6180),
    "shoulder_yaw": (-2.0944, 0.8727),
    "elbow_roll": (-0.5236, 2.7925),
    "elbow_yaw": (0.0, 2.6180),
    "wrist_pitch": (-1.2217, 1.2217),
    "wrist_yaw": (-0.5236, 0.3491),
}
# Peak joint speeds of fast voluntary arm motion (rad/s) and nominal torques (N m); the arm is a
# demonstrator, these only bound simulation and plausibility checks.
HUMAN_VELOCITY_LIMIT = 12.0
HUMAN_EFFORT_LIMIT = 60.0
_AXES = {"roll": "1 0 0", "pitch": "0 1 0", "yaw": "0 0 1"}


@dataclass(frozen=True)
class HumanArmSpec:
    """Segment lengths (m) and degrees of freedom of a demonstrator's arm.

    Defaults: a 1.70 m adult (upper arm 0.186 H, forearm 0.146 H; hand to the middle-finger
    knuckle 0.049 H, after Winter's segment-length ratios).
    """

    upper_arm: float = 0.316
    forearm: float = 0.248
    hand: float = 0.083
    dof: int = 5

    def __post_init__(self) -> None:
        if self.dof not in (5, 7):
            raise ValueError(f"the human arm model has 5 or 7 degrees of freedom, not {self.dof}")
        for name in ("upper_arm", "forearm", "hand"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(
                    f"human arm segment '{name}' must be a positive length in metres, got {value}"
                )

    @property
    def joint_names(self) -> tuple[str, ...]:
        return HUMAN_JOINTS_5DOF if self.dof == 5 else HUMAN_JOINTS_7DOF

    @property
    def tip_link(self) -> str:
        return "wrist" if self.dof == 5 else "hand"


def _link(name: str, length: float = 0.0, radius: float = 0.0, mass: float = 0.05) -> str:
    inertia = max(mass * (3 * radius**2 + length**2) / 12.0, 1e-6)
    body = ""
    if length > 0:
        body = f"""
    <visual><origin xyz="{length / 2:.6f} 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="{radius}" length="{length:.6f}"/></geometry></visual>
    <collision><origin xyz="{length / 2:.6f} 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="{radius}" length="{length:.6f}"/></geometry></collision>"""
    return f"""  <link name="{name}">
    <inertial><origin xyz="{length / 2:.6f} 0 0"/><mass value="{mass}"/><inertia ixx="{max(mass * radius**2 / 2, 1e-6):.3e}" ixy="0" ixz="0" iyy="{inertia:.3e}" iyz="0" izz="{inertia:.3e}"/></inertial>{body}
  </link>
"""


def _joint(name: str, parent: str, child: str, axis: str, x: float) -> str:
    lower, upper = HUMAN_JOINT_LIMITS[name]
    return f"""  <joint name="{name}" type="revolute">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{x:.12g} 0 0" rpy="0 0 0"/><axis xyz="{_AXES[axis]}"/>
    <limit lower="{lower}" upper="{upper}" velocity="{HUMAN_VELOCITY_LIMIT}" effort="{HUMAN_EFFORT_LIMIT}"/>
  </joint>
"""


def human_arm_urdf(spec: HumanArmSpec = HumanArmSpec()) -> str:
    """URDF text of the demonstrator's right arm for the given segment lengths."""
    parts = [
        f'<?xml version="1.0"?>\n<!-- Demonstrator right arm, {spec.dof} DoF: upper arm {spec.upper_arm} m, '
        f"forearm {spec.forearm} m, hand {spec.hand} m. Written by lerobot_xekbc.kinematics.human_arm. -->\n",
        f'<robot name="human_arm_{spec.dof}dof">\n',
        _link("torso", mass=1.0),
        _link("shoulder_roll_link"),
        _link("shoulder_pitch_link"),
        _link("upper_arm", spec.upper_arm, 0.045, 2.0),
        _link("elbow_roll_link"),
        _link("forearm", spec.forearm, 0.035, 1.2),
        _joint("shoulder_roll", "torso", "shoulder_roll_link", "roll", 0.0),
        _joint("shoulder_pitch", "shoulder_roll_link", "shoulder_pitch_link", "pitch", 0.0),
        _joint("shoulder_yaw", "shoulder_pitch_link", "upper_arm", "yaw", 0.0),
        _joint("elbow_roll", "upper_arm", "elbow_roll_link", "roll", spec.upper_arm),
        _joint("elbow_yaw", "elbow_roll_link", "forearm", "yaw", 0.0),
    ]
    if spec.dof == 5:
        parts += [
            _link("wrist", mass=0.01),
            '  <joint name="wrist_fixed" type="fixed"><parent link="forearm"/><child link="wrist"/>'
            f'<origin xyz="{spec.forearm:.12g} 0 0" rpy="0 0 0"/></joint>\n',
        ]
    else:
        parts += [
            _link("wrist_pitch_link"),
            _link("palm", spec.hand, 0.03, 0.4),
            _link("hand", mass=0.01),
            _joint("wrist_pitch", "forearm", "wrist_pitch_link", "pitch", spec.forearm),
            _joint("wrist_yaw", "wrist_pitch_link", "palm", "yaw", 0.0),
            '  <joint name="hand_fixed" type="fixed"><parent link="palm"/><child link="hand"/>'
            f'<origin xyz="{spec.hand:.12g} 0 0" rpy="0 0 0"/></joint>\n',
        ]
    parts.append("</robot>\n")
    return "".join(parts)


def human_arm_model(spec: HumanArmSpec = HumanArmSpec()) -> RobotModel:
    """The demonstrator's arm as a :class:`RobotModel` (base ``torso``, tip wrist or hand)."""
    return RobotModel.from_urdf_string(
        human_arm_urdf(spec),
        "torso",
        spec.tip_link,
        source=f"<human arm {spec.dof} DoF>",
        name=f"human_{spec.dof}dof",
    )
