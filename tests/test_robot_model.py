"""Chain models on Pinocchio: extraction from any URDF, FK, Jacobians, limits, scale, bad input."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from chain_urdf import chain_urdf

from lerobot_xekbc.errors import RobotModelError
from lerobot_xekbc.kinematics import RobotModel, load_card
from lerobot_xekbc.resources import example_robot_data_dir

# End-effector positions at q = 0 from ROBOT_FACTS.md (base frame, metres).
ZERO_POSE_TIP = {
    "nao": (0.16095 + 0.05775, -0.113, 0.100 - 0.01231),
    "amir": (0.0, -0.001523 + 0.31 + 0.31 + 0.0405 + 0.0795, 0.248),
    "mh5": (0.088 + 0.0715 + 0.2335 + 0.0865, 0.0, 0.199 + 0.131 + 0.310 + 0.0399),
    "lbr": (0.0, 0.0, 1.306),
}


@pytest.mark.parametrize("robot", sorted(ZERO_POSE_TIP))
def test_zero_pose_tip_matches_robot_facts(robot: str) -> None:
    model = load_card(robot).model
    np.testing.assert_allclose(model.fk(np.zeros(model.dof)).position, ZERO_POSE_TIP[robot], atol=1e-6)
    np.testing.assert_allclose(model.fk(np.zeros(model.dof)).rotation, np.eye(3), atol=1e-9)


@pytest.mark.parametrize("robot", sorted(ZERO_POSE_TIP))
def test_jacobian_matches_finite_differences(robot: str) -> None:
    model = load_card(robot).model
    q = model.clip(np.random.default_rng(0).uniform(-1, 1, model.dof))
    J = model.jacobian(q)
    eps = 1e-6
    pose = model.fk_se3(q)
    for j in range(model.dof):
        dq = np.zeros(model.dof)
        dq[j] = eps
        moved = model.fk_se3(q + dq)
        np.testing.assert_allclose((moved.translation - pose.translation) / eps, J[:3, j], atol=1e-5)
        omega = pin.log3(moved.rotation @ pose.rotation.T) / eps
        np.testing.assert_allclose(omega, J[3:, j], atol=1e-5)


def test_scale_constant_is_the_summed_link_lengths() -> None:
    nao = load_card("nao").model
    expected = math.hypot(0.105, 0.015) + 0.05595 + math.hypot(0.05775, 0.01231)
    assert nao.scale_constant == pytest.approx(expected, abs=1e-9)
    assert nao.link_lengths.shape == (nao.dof,)
    lbr = load_card("lbr").model
    assert lbr.scale_constant == pytest.approx(1.306 - 0.1575, abs=1e-9)


def test_full_body_urdf_chain_is_extracted_and_the_rest_locked() -> None:
    path = example_robot_data_dir() / "talos_data" / "robots" / "talos_reduced.urdf"
    arm = RobotModel.from_urdf(path, "torso_2_link", "arm_right_7_link")
    assert arm.joint_names == tuple(f"arm_right_{i}_joint" for i in range(1, 8))
    full = pin.buildModelFromUrdf(str(path))
    data = full.createData()
    q_full = pin.neutral(full)
    q = np.random.default_rng(1).uniform(-0.5, 0.5, 7)
    for name, value in zip(arm.joint_names, q, strict=True):
        q_full[full.joints[full.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(full, data, q_full)
    base = data.oMf[full.getFrameId("torso_2_link")]
    tip = data.oMf[full.getFrameId("arm_right_7_link")]
    np.testing.assert_allclose(arm.fk(q).position, base.actInv(tip).translation, atol=1e-12)


def test_locked_joints_take_the_given_positions() -> None:
    path = example_robot_data_dir() / "talos_data" / "robots" / "talos_reduced.urdf"
    straight = RobotModel.from_urdf(path, "base_link", "arm_right_7_link")
    assert "torso_1_joint" in straight.joint_names
    rest = RobotModel.from_urdf(path, "torso_2_link", "arm_right_7_link")
    turned = RobotModel.from_urdf(
        path, "torso_2_link", "arm_right_7_link", locked_positions={"head_1_joint": 0.4}
    )
    assert "head_1_joint" not in turned.joint_names
    q = np.zeros(7)
    np.testing.assert_allclose(turned.fk(q).position, rest.fk(q).position, atol=1e-12)
    head_rest = rest.link_placements(q)["head_2_link"].rotation
    head_turned = turned.link_placements(q)["head_2_link"].rotation
    assert np.degrees(np.linalg.norm(pin.log3(head_rest.T @ head_turned))) == pytest.approx(
        np.degrees(0.4), abs=1e-6
    )
    with pytest.raises(RobotModelError, match="do not exist"):
        RobotModel.from_urdf(path, "torso_2_link", "arm_right_7_link", locked_positions={"nope": 0.1})


def test_continuous_joints_keep_one_unbounded_angle() -> None:
    urdf = chain_urdf(
        [[0, 0, 0], [0, 0, 0.2]],
        [[0, 0, 1], [0, 1, 0]],
        [0.1, 0, 0.2],
        joint_types=["continuous", "revolute"],
    )
    model = RobotModel.from_urdf_string(urdf, "base", "tip")
    assert model.dof == 2 and model.joint_types == ("continuous", "revolute")
    assert model.lower[0] == -math.inf and model.upper[0] == math.inf
    np.testing.assert_allclose(model.fk(np.array([np.pi / 2, 0.0])).position, [0, 0.1, 0.2], atol=1e-12)


def test_unparsable_urdf_names_file_and_line(tmp_path) -> None:  # noqa: ANN001
    bad = tmp_path / "broken.urdf"
    bad.write_text('<robot name="x">\n  <link name="a">\n</robot>\n')
    with pytest.raises(RobotModelError, match=r"broken.urdf: not valid XML \(line 3"):
        RobotModel.from_urdf(bad, "a", "b")
    with pytest.raises(RobotModelError, match="URDF file not found"):
        RobotModel.from_urdf(tmp_path / "missing.urdf", "a", "b")


def test_unknown_links_list_the_existing_ones() -> None:
    path = load_card("nao").urdf
    with pytest.raises(RobotModelError, match=r"tip link 'hand' does not exist; links are: .*r_gripper"):
        RobotModel.from_urdf(path, "torso", "hand")
    with pytest.raises(RobotModelError, match=r"tip link 'torso' is not below base link 'RBicep'"):
        RobotModel.from_urdf(path, "RBicep", "torso")


@pytest.mark.parametrize("joint_type", ["prismatic", "planar", "floating"])
def test_chain_joints_k_cannot_represent_are_named(joint_type: str) -> None:
    urdf = chain_urdf(
        [[0, 0, 0], [0, 0, 0.2]], [[0, 0, 1], [0, 1, 0]], [0.1, 0, 0.2], joint_types=["revolute", joint_type]
    )
    with pytest.raises(RobotModelError, match=rf"joint 'joint_2' is {joint_type}"):
        RobotModel.from_urdf_string(urdf, "base", "tip")


def test_a_prismatic_joint_outside_the_chain_is_locked() -> None:
    urdf = chain_urdf(
        [[0, 0, 0], [0, 0, 0.2], [0, 0, 0.3]],
        [[0, 0, 1], [0, 1, 0], [1, 0, 0]],
        [0.1, 0, 0.3],
        joint_types=["revolute", "revolute", "prismatic"],
    )
    model = RobotModel.from_urdf_string(urdf, "base", "link_2")
    assert model.joint_names == ("joint_1", "joint_2")


def test_limits_and_clipping() -> None:
    model = load_card("amir").model
    assert model.lower[1] == 0.0 and model.upper[2] == 0.0
    q = np.full(model.dof, 5.0)
    clipped = model.clip(q)
    assert not model.limit_violations(clipped).any()
    assert model.limit_violations(q).any()
    with pytest.raises(ValueError, match="expected 5 joint positions"):
        model.fk(np.zeros(3))


def test_shipped_human_arm_urdfs_are_the_generators_output() -> None:
    from lerobot_xekbc.kinematics import HumanArmSpec, human_arm_urdf
    from lerobot_xekbc.resources import robots_dir

    for dof in (5, 7):
        card = load_card(f"human_{dof}dof")
        assert card.human_spec == HumanArmSpec(dof=dof)
        assert (robots_dir() / f"human_arm_{dof}dof.urdf").read_text() == human_arm_urdf(
            HumanArmSpec(dof=dof)
        )
        from_file = RobotModel.from_urdf(card.urdf, card.base_link, card.tip_link)
        q = from_file.clip(np.random.default_rng(dof).uniform(-1, 1, dof))
        np.testing.assert_allclose(from_file.fk(q).position, card.model.fk(q).position, atol=1e-12)


def test_human_arm_zero_pose_points_forward_with_the_given_lengths() -> None:
    from lerobot_xekbc.kinematics import HumanArmSpec, human_arm_model

    arm = human_arm_model(HumanArmSpec(upper_arm=0.3, forearm=0.25, dof=5))
    np.testing.assert_allclose(arm.fk(np.zeros(5)).position, [0.55, 0, 0], atol=1e-12)
    hanging = np.array([0.0, np.pi / 2, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(arm.fk(hanging).position, [0, 0, -0.55], atol=1e-12)
    flexed = np.array([0.0, 0.0, 0.0, 0.0, np.pi / 2])  # elbow bent toward the midline (+y)
    np.testing.assert_allclose(arm.fk(flexed).position, [0.3, 0.25, 0], atol=1e-12)
    assert arm.scale_constant == pytest.approx(0.55)
