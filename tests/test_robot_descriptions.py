"""The four robot descriptions (robots/*.urdf) and their robot cards (configs/robots/*.toml).

The expected numbers are the kinematic facts of the public descriptions (joint origins, axes, position
and velocity limits, zero-pose positions), typed here independently of the URDF files. Each file is
checked with Pinocchio and with PyBullet, and the two must agree on the forward kinematics.
"""

from __future__ import annotations

import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet
import pytest

REPO = Path(__file__).resolve().parents[1]
ROBOTS_DIR = REPO / "robots"
CARDS_DIR = REPO / "configs" / "robots"

TOL = 1e-6  # metres / unit-axis components
LIMIT_TOL = 1e-9  # the limits are typed with the same digits as the facts


def _chain_world(offsets: list[tuple[float, float, float]]) -> list[np.ndarray]:
    """World positions of consecutive frames when every origin has rpy = 0 (q = 0)."""
    out, p = [], np.zeros(3)
    for off in offsets:
        p = p + np.asarray(off, float)
        out.append(p.copy())
    return out


# One entry per robot: chain joints as (name, world origin at q = 0, world axis, lower, upper, velocity),
# fixed frames as (name, world origin at q = 0).
_AMIR_OFFSETS = [
    (0, 0, 0.248),
    (0, -0.001523, -0.097),
    (0, 0, 0.097),
    (0, 0.31, 0),
    (0, 0.31, 0),
    (0, 0.0405, 0),
    (0, 0.0795, 0),
]
_AMIR_W = _chain_world(_AMIR_OFFSETS)
_MH5_OFFSETS = [
    (0, 0, 0.199),
    (0.088, 0, 0.131),
    (0, 0, 0.310),
    (0.0715, 0, 0.0399),
    (0.2335, 0, 0),
    (0.0865, 0, 0),
]
_MH5_W = _chain_world(_MH5_OFFSETS)

FACTS = {
    "nao": {
        "urdf": "nao_v6_right_arm.urdf",
        "base": "torso",
        "tip": "r_gripper",
        "joints": [
            ("RShoulderPitch", (0, -0.098, 0.100), (0, 1, 0), -2.08567, 2.08567, 8.26797),
            ("RShoulderRoll", (0, -0.098, 0.100), (0, 0, 1), -1.32645, 0.314159, 7.19407),
            ("RElbowYaw", (0.105, -0.113, 0.100), (1, 0, 0), -2.08567, 2.08567, 8.26797),
            ("RElbowRoll", (0.105, -0.113, 0.100), (0, 0, 1), 0.0349066, 1.54462, 7.19407),
            ("RWristYaw", (0.16095, -0.113, 0.100), (1, 0, 0), -1.82387, 1.82387, 24.6229),
        ],
        "fixed": [("r_gripper", (0.2187, -0.113, 0.08769))],
        "tip_world": (0.2187, -0.113, 0.08769),
        "links": ["torso", "RShoulder", "RBicep", "RElbow", "RForeArm", "r_wrist", "r_gripper"],
        "paper_K": [[0, 1, 2], [1, 0, 2], [1, 0, 0]],
    },
    "amir": {
        "urdf": "amir740.urdf",
        "base": "base",
        "tip": "tcp",
        "joints": [
            ("Joint_1", _AMIR_W[1], (0, 0, 1), -2.96706, 2.96706, 1.0),
            ("Joint_2", _AMIR_W[2], (1, 0, 0), 0.0, 2.356194, 1.0),
            ("Joint_3", _AMIR_W[3], (1, 0, 0), -2.792527, 0.0, 1.0),
            ("Joint_4", _AMIR_W[4], (1, 0, 0), -2.094395, 1.308997, 1.0),
            ("Joint_5", _AMIR_W[5], (0, 1, 0), -2.75762, 2.75762, 2.0),
        ],
        "fixed": [("link0", _AMIR_W[0]), ("tcp", _AMIR_W[6])],
        "tip_world": _AMIR_W[6],
        "links": ["base", "link0", "link1", "link2", "link3", "link4", "gripper_base", "tcp"],
        "paper_K": [[2, 0, 1], [1, 0, 0], [1, 2, 0]],
    },
    "mh5": {
        "urdf": "motoman_mh5.urdf",
        "base": "base_link",
        "tip": "link_t",
        "joints": [
            ("joint_s", _MH5_W[0], (0, 0, 1), -2.9671, 2.9671, 2.96),
            ("joint_l", _MH5_W[1], (0, 1, 0), -1.1345, 2.6180, 2.96),
            ("joint_u", _MH5_W[2], (0, -1, 0), -1.0122, 3.2218, 2.96),
            ("joint_r", _MH5_W[3], (-1, 0, 0), -3.3161, 3.3161, 3.48),
            ("joint_b", _MH5_W[4], (0, -1, 0), -2.1817, 2.1817, 3.48),
            ("joint_t", _MH5_W[5], (-1, 0, 0), -6.2831, 6.2831, 6.97),
        ],
        "fixed": [("tool0", _MH5_W[5])],  # tool0 coincides with the flange link_t
        "tip_world": _MH5_W[5],
        "links": ["base_link", "link_s", "link_l", "link_u", "link_r", "link_b", "link_t", "tool0"],
        "paper_K": [[0, 2, 1], [2, 1, 0], [2, 1, 0]],
    },
    "lbr": {
        "urdf": "kuka_lbr_iiwa14_r820.urdf",
        "base": "iiwa_link_0",
        "tip": "iiwa_link_ee",
        "joints": [
            ("iiwa_joint_1", (0, 0, 0.1575), (0, 0, 1), -2.96706, 2.96706, 1.4835),
            ("iiwa_joint_2", (0, 0, 0.3600), (0, 1, 0), -2.09440, 2.09440, 1.4835),
            ("iiwa_joint_3", (0, 0, 0.5645), (0, 0, 1), -2.96706, 2.96706, 1.7453),
            ("iiwa_joint_4", (0, 0, 0.7800), (0, -1, 0), -2.09440, 2.09440, 1.3090),
            ("iiwa_joint_5", (0, 0, 0.9645), (0, 0, 1), -2.96706, 2.96706, 2.2689),
            ("iiwa_joint_6", (0, 0, 1.1800), (0, 1, 0), -2.09440, 2.09440, 2.3562),
            ("iiwa_joint_7", (0, 0, 1.2610), (0, 0, 1), -3.05433, 3.05433, 2.3562),
        ],
        "fixed": [("iiwa_link_ee", (0, 0, 1.3060))],
        "tip_world": (0, 0, 1.3060),
        "links": [f"iiwa_link_{i}" for i in range(8)] + ["iiwa_link_ee"],
        "paper_K": [[0, 2, 1], [0, 2, 1], [0, 2, 1], [0, 0, 1]],
        "efforts": [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0],  # KUKA datasheet rated torques
    },
}
NAMES = list(FACTS)
CARD_KEYS = {"name", "title", "urdf", "base_link", "tip_link", "home", "source", "paper_joint_matrix"}
CARD_OPTIONAL = {"joint_matrix", "floor"}


# ----------------------------------------------------------------------------- helpers
def _urdf_path(name: str) -> Path:
    return ROBOTS_DIR / FACTS[name]["urdf"]


def _xml(name: str) -> ET.Element:
    return ET.parse(_urdf_path(name)).getroot()


def _card(name: str) -> dict:
    with open(CARDS_DIR / f"{name}.toml", "rb") as fh:
        return tomllib.load(fh)


def _vec(text: str | None) -> np.ndarray:
    return np.array([float(x) for x in (text or "0 0 0").split()])


def _chain_joints(root: ET.Element, base: str, tip: str) -> list[ET.Element]:
    """URDF <joint> elements from base to tip (all types), in order."""
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    chain, link = [], tip
    while link != base:
        assert link in by_child, f"{tip} is not below {base}"
        j = by_child[link]
        chain.append(j)
        link = j.find("parent").get("link")
    return chain[::-1]


@pytest.fixture(scope="module")
def pin_models():
    out = {}
    for name in NAMES:
        model = pin.buildModelFromUrdf(str(_urdf_path(name)))
        out[name] = (model, model.createData())
    return out


@pytest.fixture(scope="module")
def bullet():
    cid = pybullet.connect(pybullet.DIRECT)
    bodies = {
        name: pybullet.loadURDF(str(_urdf_path(name)), useFixedBase=True, physicsClientId=cid)
        for name in NAMES
    }
    yield cid, bodies
    pybullet.disconnect(cid)


def _bullet_joints(cid: int, body: int) -> dict[str, tuple]:
    return {
        pybullet.getJointInfo(body, i, physicsClientId=cid)[1].decode(): pybullet.getJointInfo(
            body, i, physicsClientId=cid
        )
        for i in range(pybullet.getNumJoints(body, physicsClientId=cid))
    }


def _bullet_link_index(cid: int, body: int, link: str) -> int:
    for i in range(pybullet.getNumJoints(body, physicsClientId=cid)):
        if pybullet.getJointInfo(body, i, physicsClientId=cid)[12].decode() == link:
            return i
    raise KeyError(link)


def _bullet_tip(cid: int, body: int, name: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    info = _bullet_joints(cid, body)
    for (jname, *_), qi in zip(FACTS[name]["joints"], q, strict=True):
        pybullet.resetJointState(body, info[jname][0], float(qi), physicsClientId=cid)
    st = pybullet.getLinkState(
        body,
        _bullet_link_index(cid, body, FACTS[name]["tip"]),
        computeForwardKinematics=True,
        physicsClientId=cid,
    )
    rot = np.array(pybullet.getMatrixFromQuaternion(st[5])).reshape(3, 3)
    return np.array(st[4]), rot


def _pin_q(model: pin.Model, name: str, q_chain) -> np.ndarray:
    q = pin.neutral(model)
    for (jname, *_), qi in zip(FACTS[name]["joints"], q_chain, strict=True):
        q[model.joints[model.getJointId(jname)].idx_q] = qi
    return q


# ----------------------------------------------------------------------------- file-level checks
@pytest.mark.parametrize("name", NAMES)
def test_file_header_and_names(name):
    text = _urdf_path(name).read_text()
    assert text.lstrip().startswith("<!--"), "each description starts with a comment naming its source"
    header = text[: text.index("-->")]
    assert "licen" in header.lower() or "BSD" in header
    assert "estimate" in header.lower()
    root = _xml(name)
    for el in root.findall("link") + root.findall("joint"):
        assert "/" not in el.get("name")
    assert [link.get("name") for link in root.findall("link")] == FACTS[name]["links"]
    assert "<mesh" not in text


@pytest.mark.parametrize("name", NAMES)
def test_every_link_has_inertial_visual_collision(name):
    for link in _xml(name).findall("link"):
        lname = link.get("name")
        inertial = link.find("inertial")
        assert inertial is not None, lname
        assert float(inertial.find("mass").get("value")) > 0, lname
        ine = inertial.find("inertia")
        ixx, iyy, izz = (float(ine.get(k)) for k in ("ixx", "iyy", "izz"))
        assert min(ixx, iyy, izz) > 0, lname
        # physically realisable principal moments (triangle inequality)
        assert ixx + iyy >= izz and iyy + izz >= ixx and izz + ixx >= iyy, lname
        assert link.findall("visual"), lname
        assert link.findall("collision"), lname
        for el in link.findall("visual") + link.findall("collision"):
            geom = el.find("geometry")
            assert geom is not None and len(geom) == 1 and geom[0].tag in {"box", "cylinder", "sphere"}, lname


@pytest.mark.parametrize("name", NAMES)
def test_urdf_chain_joints(name):
    facts = FACTS[name]
    root = _xml(name)
    chain = _chain_joints(root, facts["base"], facts["tip"])
    moving = [j for j in chain if j.get("type") != "fixed"]
    assert [j.get("name") for j in moving] == [j[0] for j in facts["joints"]]
    for j, (jname, _, axis, lower, upper, vel) in zip(moving, facts["joints"], strict=True):
        assert j.get("type") == "revolute", jname
        origin = j.find("origin")
        assert np.allclose(_vec(origin.get("rpy")), 0.0), "every origin has rpy = 0 in this description"
        assert np.allclose(_vec(j.find("axis").get("xyz")), axis, atol=0), jname
        lim = j.find("limit")
        assert float(lim.get("lower")) == pytest.approx(lower, abs=LIMIT_TOL), jname
        assert float(lim.get("upper")) == pytest.approx(upper, abs=LIMIT_TOL), jname
        assert float(lim.get("velocity")) == pytest.approx(vel, abs=LIMIT_TOL), jname
        assert float(lim.get("effort")) > 0, jname
        dyn = j.find("dynamics")
        assert dyn is not None and 0 < float(dyn.get("damping")) <= 1.0, jname
    if "efforts" in facts:
        assert [float(j.find("limit").get("effort")) for j in moving] == facts["efforts"]
    # joints off the base -> tip chain (MH5's tool0) are fixed frames only
    on_chain = {j.get("name") for j in chain}
    for j in root.findall("joint"):
        assert j.get("name") in on_chain or j.get("type") == "fixed", j.get("name")


# ----------------------------------------------------------------------------- Pinocchio
@pytest.mark.parametrize("name", NAMES)
def test_pinocchio_zero_pose(name, pin_models):
    facts = FACTS[name]
    model, data = pin_models[name]
    assert model.nq == model.nv == len(facts["joints"])
    q = pin.neutral(model)
    assert np.allclose(q, 0.0)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q)
    for jname, pos, axis, *_ in facts["joints"]:
        jid = model.getJointId(jname)
        assert jid < model.njoints, jname
        assert model.joints[jid].shortname().startswith(("JointModelR", "JointModelRevolute")), jname
        np.testing.assert_allclose(data.oMi[jid].translation, pos, atol=TOL, err_msg=jname)
        jac = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        world_axis = jac[3:, model.joints[jid].idx_v]
        np.testing.assert_allclose(world_axis, axis, atol=TOL, err_msg=jname)
        np.testing.assert_allclose(data.oMi[jid].rotation, np.eye(3), atol=TOL, err_msg=jname)
    for fname, pos in facts["fixed"] + [(facts["tip"], facts["tip_world"])]:
        fid = model.getFrameId(fname)
        assert fid < model.nframes, fname
        np.testing.assert_allclose(data.oMf[fid].translation, pos, atol=TOL, err_msg=fname)


@pytest.mark.parametrize("name", NAMES)
def test_pinocchio_limits(name, pin_models):
    model, _ = pin_models[name]
    for jname, _, _, lower, upper, vel in FACTS[name]["joints"]:
        jm = model.joints[model.getJointId(jname)]
        assert model.lowerPositionLimit[jm.idx_q] == pytest.approx(lower, abs=LIMIT_TOL), jname
        assert model.upperPositionLimit[jm.idx_q] == pytest.approx(upper, abs=LIMIT_TOL), jname
        assert model.velocityLimit[jm.idx_v] == pytest.approx(vel, abs=LIMIT_TOL), jname
        assert model.effortLimit[jm.idx_v] > 0, jname
    assert all(model.inertias[i].mass > 0 for i in range(1, model.njoints))


def test_reference_numbers():
    """A few numbers quoted in the facts, so a slip in the tables above shows up."""
    assert np.allclose(FACTS["nao"]["joints"][4][1], (0.16095, -0.113, 0.100))
    assert np.allclose(_AMIR_W[6], (0, 0.738477, 0.248))
    assert np.linalg.norm(_AMIR_W[6] - _AMIR_W[2]) == pytest.approx(0.74)
    assert np.allclose(_MH5_W[5], (0.4795, 0, 0.6799))


# ----------------------------------------------------------------------------- PyBullet
@pytest.mark.parametrize("name", NAMES)
def test_pybullet_loads_and_agrees(name, bullet, pin_models):
    cid, bodies = bullet
    body = bodies[name]
    facts = FACTS[name]
    root = _xml(name)
    assert pybullet.getNumJoints(body, physicsClientId=cid) == len(root.findall("joint"))
    info = _bullet_joints(cid, body)
    revolute = [n for n, i in info.items() if i[2] == pybullet.JOINT_REVOLUTE]
    assert revolute == [j[0] for j in facts["joints"]]
    for jname, _, _, lower, upper, vel in facts["joints"]:
        ji = info[jname]
        assert ji[8] == pytest.approx(lower, abs=LIMIT_TOL) and ji[9] == pytest.approx(upper, abs=LIMIT_TOL)
        assert ji[11] == pytest.approx(vel, abs=LIMIT_TOL) and ji[10] > 0

    model, data = pin_models[name]
    tip_id = model.getFrameId(facts["tip"])
    rng = np.random.default_rng(0)
    lows = np.array([j[3] for j in facts["joints"]])
    highs = np.array([j[4] for j in facts["joints"]])
    poses = [np.zeros(len(lows)), np.asarray(_card(name)["home"], float)]
    poses += [rng.uniform(lows, highs) for _ in range(3)]
    for k, qc in enumerate(poses):
        q = _pin_q(model, name, qc)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pos, rot = _bullet_tip(cid, body, name, qc)
        np.testing.assert_allclose(pos, data.oMf[tip_id].translation, atol=TOL, err_msg=f"pose {k}")
        np.testing.assert_allclose(rot, data.oMf[tip_id].rotation, atol=TOL, err_msg=f"pose {k}")
        if k == 0:
            np.testing.assert_allclose(pos, facts["tip_world"], atol=TOL)


# ----------------------------------------------------------------------------- robot cards
@pytest.mark.parametrize("name", NAMES)
def test_robot_card(name):
    card = _card(name)
    assert CARD_KEYS <= set(card) <= CARD_KEYS | CARD_OPTIONAL
    assert card["name"] == name
    assert card["title"] and card["source"]
    facts = FACTS[name]
    path = ROBOTS_DIR / card["urdf"]
    assert path.is_file()
    assert card["urdf"] == facts["urdf"]
    root = ET.parse(path).getroot()
    links = {link.get("name") for link in root.findall("link")}
    assert card["base_link"] in links and card["tip_link"] in links
    assert (card["base_link"], card["tip_link"]) == (facts["base"], facts["tip"])
    moving = [j for j in _chain_joints(root, card["base_link"], card["tip_link"]) if j.get("type") != "fixed"]
    home = card["home"]
    assert len(home) == len(moving)
    for qi, j in zip(home, moving, strict=True):
        lim = j.find("limit")
        assert float(lim.get("lower")) < qi < float(lim.get("upper")), j.get("name")
    assert card["paper_joint_matrix"] == facts["paper_K"]
    if "joint_matrix" in card:
        assert all(len(row) == 3 for row in card["joint_matrix"])


def test_cards_found_through_resources():
    from lerobot_xekbc.resources import robot_cards_dir, robots_dir

    for name in NAMES:
        assert (robot_cards_dir() / f"{name}.toml").is_file()
        assert (robots_dir() / FACTS[name]["urdf"]).is_file()
