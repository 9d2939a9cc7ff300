"""The joint matrix of paper §3.3.2: derivation from URDFs, JAM, virtual units, correspondence."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
from chain_urdf import chain_urdf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lerobot_xekbc.errors import JointMatrixError
from lerobot_xekbc.kinematics import (
    HumanArmSpec,
    JointMatrix,
    RobotModel,
    align,
    best_real_rows,
    derive_joint_matrix,
    explicit_joint_matrix,
    human_arm_model,
    insertion_candidates,
    load_card,
)

# Eq. (33) of the paper.
PAPER_K = {
    "nao": [[0, 1, 2], [1, 0, 2], [1, 0, 0]],
    "amir": [[2, 0, 1], [1, 0, 0], [1, 2, 0]],
    "mh5": [[0, 2, 1], [2, 1, 0], [2, 1, 0]],
    "lbr": [[0, 2, 1], [0, 2, 1], [0, 2, 1], [0, 0, 1]],
}
K_HUMAN_7 = [[1, 2, 3], [1, 0, 2], [0, 1, 2]]
K_ROBOT_1 = [[0, 1, 2], [1, 0, 2], [1, 0, 0]]  # eq. (7)
K_ROBOT_2 = [[0, 1, 2], [0, 1, 2], [0, 1, 2], [0, 0, 1]]  # eq. (11)
THETA = np.arange(1.0, 8.0)  # theta_1 .. theta_7 as the numbers 1..7


@pytest.mark.parametrize("robot", sorted(PAPER_K))
def test_robot_urdfs_give_the_papers_joint_matrix(robot: str) -> None:
    assert derive_joint_matrix(load_card(robot).model).K.tolist() == PAPER_K[robot]


@pytest.mark.parametrize(("dof", "expected"), [(5, [[1, 2, 3], [1, 0, 2]]), (7, K_HUMAN_7)])
def test_human_arm_models_give_the_papers_joint_matrix(dof: int, expected: list) -> None:
    for lengths in ((0.316, 0.248, 0.083), (0.25, 0.31, 0.05)):
        spec = HumanArmSpec(*lengths, dof=dof)
        assert derive_joint_matrix(human_arm_model(spec)).K.tolist() == expected


def test_jam_of_the_human_arm_is_eq_6() -> None:
    Q = JointMatrix(K_HUMAN_7).jam(THETA)
    assert Q.tolist() == [[1, 2, 3], [4, 0, 5], [0, 6, 7]]


def test_same_unit_count_correspondence_is_eqs_9_and_10() -> None:
    alignment = align(JointMatrix(K_HUMAN_7), JointMatrix(K_ROBOT_1))
    q_robot, mask = alignment.source_to_target(THETA)
    assert q_robot.tolist() == [2, 3, 4, 5, 0]  # eq. (10): [th2h, th3h, th4h, th5h, 0]
    assert mask.tolist() == [True, True, True, True, False]
    q_human, kept = alignment.target_to_source(np.arange(1.0, 6.0))
    assert q_human.tolist() == [0, 1, 2, 3, 4, 0, 0]  # eq. (9): [0, th1r, th2r, th3r, th4r, 0, 0]
    assert kept.tolist() == [False, True, True, True, True, False, False]


def test_virtual_unit_insertion_is_eqs_17_to_20() -> None:
    human, robot = JointMatrix(K_HUMAN_7), JointMatrix(K_ROBOT_2)
    candidates = insertion_candidates(human, robot)
    assert [g for _, g in candidates] == [4, 4, 4, 5]  # eq. (19)
    expanded = [human.with_virtual_units(rows).C.tolist() for rows, _ in candidates]
    assert expanded[0] == [[0, 0, 0], [1, 1, 1], [1, 0, 1], [0, 1, 1]]  # eq. (17), first of four
    assert expanded[3] == [[1, 1, 1], [1, 0, 1], [0, 1, 1], [0, 0, 0]]
    alignment = align(human, robot)
    assert alignment.source_virtual == (3,) and alignment.g_joint == 5
    q_robot, _ = alignment.source_to_target(THETA)
    assert q_robot.tolist() == [2, 3, 0, 5, 6, 7, 0]  # eq. (20)


def test_the_side_with_fewer_units_is_expanded_whichever_it_is() -> None:
    human7, short_robot = JointMatrix(K_HUMAN_7), JointMatrix([[0, 1, 2], [1, 0, 2]])
    alignment = align(human7, short_robot)
    assert alignment.expanded_side == "target" and alignment.source_virtual == ()
    assert alignment.target.units == 3
    q_robot, mask = alignment.source_to_target(THETA)
    assert q_robot.tolist() == [2, 3, 4, 5] and mask.all()


@pytest.mark.parametrize("robot", sorted(PAPER_K))
@pytest.mark.parametrize("style", ["rotated", "negated"])
def test_rotated_frames_and_negated_axes_give_the_same_matrix(robot: str, style: str) -> None:
    model = load_card(robot).model
    origins = model.joint_origins()
    for seed in range(3):
        urdf = chain_urdf(origins[:-1], model.joint_axes(), origins[-1], style=style, seed=seed)
        variant = RobotModel.from_urdf_string(urdf, "base", "tip")
        assert derive_joint_matrix(variant).K.tolist() == PAPER_K[robot]
        q = np.random.default_rng(seed).uniform(-1.0, 1.0, model.dof)
        q_variant = -q if style == "negated" else q
        np.testing.assert_allclose(variant.fk(q_variant).position, model.fk(q).position, atol=1e-9)


def test_axis_far_from_the_base_axes_names_the_joint_and_an_explicit_K_overrides() -> None:
    tilted = np.array([0.0, np.sin(0.5), np.cos(0.5)])  # 28.6 deg from z
    urdf = chain_urdf([[0, 0, 0], [0, 0, 0.3]], [[0, 0, 1], tilted], [0, 0, 0.5])
    model = RobotModel.from_urdf_string(urdf, "base", "tip", source="tilted.urdf")
    with pytest.raises(JointMatrixError, match=r"tilted.urdf: joint 'joint_2' turns about .* 28.6 deg"):
        derive_joint_matrix(model)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        K = explicit_joint_matrix(model, [[0, 0, 1], [0, 0, 1]])
    assert K.K.tolist() == [[0, 0, 1], [0, 0, 1]]
    assert any("joint_2" in str(w.message) for w in caught)


def test_explicit_K_that_disagrees_with_the_urdf() -> None:
    model = load_card("nao").model
    with pytest.raises(JointMatrixError, match=r"holds 4 joints.*has 5"):
        explicit_joint_matrix(model, [[0, 1, 2], [1, 0, 2]])
    with pytest.warns(UserWarning, match="RShoulderPitch"):
        explicit_joint_matrix(model, [[1, 0, 2], [1, 0, 2], [1, 0, 0]])
    assert explicit_joint_matrix(model, PAPER_K["nao"]) == derive_joint_matrix(model)


def test_malformed_matrices_are_refused() -> None:
    with pytest.raises(JointMatrixError, match="3 columns"):
        JointMatrix([[1, 2]])
    with pytest.raises(JointMatrixError, match=r"unit 1 .*\[1, 0, 3\]"):
        JointMatrix([[1, 2, 3], [1, 0, 3]])
    with pytest.raises(JointMatrixError, match="holds 2 joints, but 3 names"):
        JointMatrix([[1, 0, 2]], ("a", "b", "c"))


# --- property tests over random chains ---------------------------------------------------------

AXES = [np.eye(3)[i] * s for i in range(3) for s in (1, -1)]


@st.composite
def random_chains(draw):  # noqa: ANN201
    n = draw(st.integers(1, 8))
    axes = [AXES[draw(st.integers(0, 5))] for _ in range(n)]
    origins, point = [], np.zeros(3)
    for _ in range(n):
        step = draw(st.sampled_from([0.0, 0.0, 0.02, 0.1, 0.25]))
        direction = np.array(draw(st.tuples(*[st.floats(-1, 1)] * 3))) + 1e-3
        point = point + step * direction / np.linalg.norm(direction)
        origins.append(point.copy())
    tip = point + np.array([0.1, 0.0, 0.05])
    return np.array(origins), np.array(axes), tip, draw(st.sampled_from(["aligned", "rotated", "negated"]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chain=random_chains(), seed=st.integers(0, 10_000))
def test_random_chains_round_trip_q_and_jam(chain, seed: int) -> None:  # noqa: ANN001
    origins, axes, tip, style = chain
    model = RobotModel.from_urdf_string(chain_urdf(origins, axes, tip, style=style, seed=seed), "base", "tip")
    K = derive_joint_matrix(model)
    reference = derive_joint_matrix(
        RobotModel.from_urdf_string(chain_urdf(origins, axes, tip), "base", "tip")
    )
    assert K.K.tolist() == reference.K.tolist()
    assert K.dof == model.dof and K.joint_names == model.joint_names
    for row in K.K:  # no axis twice in a unit, joints numbered 1.. from the base
        used = sorted(v for v in row if v)
        assert used == list(range(1, len(used) + 1))
    q = np.random.default_rng(seed).uniform(-3, 3, (4, model.dof))
    np.testing.assert_array_equal(K.vector(K.jam(q)), q)
    Q = K.jam(q)
    np.testing.assert_array_equal(K.jam(K.vector(Q)), Q)
    np.testing.assert_array_equal(Q * (1 - K.C), 0)


unit_rows = st.lists(st.integers(0, 1), min_size=3, max_size=3).filter(any)


def _matrix_from_units(units: list[list[int]]) -> JointMatrix:
    return JointMatrix(np.array([np.cumsum(row) * np.array(row) for row in units]))


@settings(max_examples=200, deadline=None)
@given(small=st.lists(unit_rows, min_size=1, max_size=4), extra=st.lists(unit_rows, min_size=0, max_size=4))
def test_virtual_unit_placement_maximises_g_joint_against_brute_force(small, extra) -> None:  # noqa: ANN001
    large_units = small + extra if len(extra) else small
    rng = np.random.default_rng(len(small) * 10 + len(extra))
    large_units = [large_units[i] for i in rng.permutation(len(large_units))]
    A, B = _matrix_from_units(small), _matrix_from_units(large_units)
    rows, g_joint = best_real_rows(A, B)
    brute = max(
        itertools.combinations(range(B.units), A.units),
        key=lambda keep: (int((A.C * B.C[list(keep)]).sum()), [-r for r in keep]),
    )
    assert g_joint == int((A.C * B.C[list(brute)]).sum())
    assert rows == brute  # same maximum and the same tie-break (real units nearest the base)
    alignment = align(A, B)
    assert alignment.g_joint == g_joint == int(alignment.shared.sum())
    q = rng.uniform(-1, 1, A.dof)
    q_target, mask = alignment.source_to_target(q)
    back, kept = alignment.target_to_source(q_target)
    np.testing.assert_array_equal(back[kept], q[kept])
    assert mask.sum() == kept.sum() == g_joint
