"""Validation at the boundary: robot cards, URDF chains and option values refused by name, in one line.

Every case goes through the real reader (tomllib, ElementTree, Pinocchio) or the real command line
(``lerobot_xekbc.cli.main.main``) and must give an ``XekbcError`` (exit status 2, one stderr line)
naming the file and the key, joint, link or option at fault.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import re
import string
from pathlib import Path

import numpy as np
import pytest
from chain_urdf import chain_urdf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lerobot_xekbc.cli.main import main
from lerobot_xekbc.embodiment.config import EmbodimentConfig
from lerobot_xekbc.errors import ParameterError, RobotModelError, XekbcError
from lerobot_xekbc.kinematics import RobotModel, load_card
from lerobot_xekbc.kinematics.cards import CARD_SCHEMA, RobotCard
from lerobot_xekbc.kinematics.imk import IMKParams

# A valid card of the bundled NAO arm, as TOML source per key (so that a case can put any text in).
NAO_CARD = {
    "name": '"mynao"',
    "urdf": '"nao_v6_right_arm.urdf"',
    "base_link": '"torso"',
    "tip_link": '"r_gripper"',
    "home": "[0.0, -0.1, 0.0, 0.3, 0.0]",
}


def write_card(folder: Path, text: str | None = None, **keys: str | None) -> Path:
    """A card file: NAO_CARD with ``keys`` replaced (None drops a key), or ``text`` as given."""
    if text is None:
        entries = {**NAO_CARD, **keys}
        text = "".join(f"{key} = {value}\n" for key, value in entries.items() if value is not None)
    path = folder / "card.toml"
    path.write_text(text, encoding="utf-8")
    return path


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, list[str]]:
    """Exit status and stderr lines of one ``xekbc`` command run in this process."""
    status = main([str(a) for a in argv])
    return status, capsys.readouterr().err.strip().splitlines()


def assert_refused(capsys: pytest.CaptureFixture[str], pattern: str, *argv: str) -> str:
    """The command exits 2 with one stderr line matching ``pattern``; returns that line."""
    status, lines = run_cli(capsys, *argv)
    assert status == 2, lines
    assert len(lines) == 1, lines
    assert re.search(pattern, lines[0]), lines[0]
    return lines[0]


# ----------------------------------------------------------------------------- robot cards
def test_the_base_card_loads(tmp_path: Path) -> None:
    card = load_card(write_card(tmp_path))
    assert card.name == "mynao" and card.model.dof == 5
    np.testing.assert_allclose(card.home_q, [0.0, -0.1, 0.0, 0.3, 0.0])


CARD_CASES = [
    ({"home": '"abc"'}, r"'home' must be a list of finite numbers .*not the string 'abc'"),
    ({"home": "5"}, r"'home' must be a list of finite numbers .*not the integer 5"),
    ({"home": "[]"}, r"'home' must be a list of finite numbers"),
    ({"home": "[nan, -0.1, 0.0, 0.3, 0.0]"}, r"'home' .*item 0 is the number nan"),
    ({"home": "[0.0, -0.1, inf, 0.3, 0.0]"}, r"'home' .*item 2 is the number inf"),
    ({"home": "[0.0, true, 0.0, 0.3, 0.0]"}, r"'home' .*item 1 is the boolean true"),
    ({"home": "[0.0, 0.1, 0.3]"}, r"'home' has 3 values, the chain has 5 joints"),
    ({"home": "[0.0, -0.1, 0.0, 0.0, 0.0]"}, r"'home' pose is outside the limits of \['RElbowRoll'\]"),
    ({"urdf": "7"}, r"'urdf' must be a string, not the integer 7"),
    ({"urdf": '""'}, r"'urdf' must be a non-empty string"),
    ({"urdf": '"nowhere.urdf"'}, r"URDF 'nowhere.urdf' not found"),
    ({"base_link": "[1, 2]"}, r"'base_link' must be a string, not a list of 2 items"),
    ({"tip_link": '"hand"'}, r"tip link 'hand' does not exist"),
    ({"name": '"../../evil"'}, r"'name' must be a plain name .*'../../evil'"),
    ({"name": '".hidden"'}, r"'name' must be a plain name"),
    ({"name": '"a/b"'}, r"'name' must be a plain name"),
    ({"name": '"nao robot"'}, r"'name' must be a plain name"),
    ({"name": '""'}, r"'name' must be a plain name"),
    ({"name": '"' + "n" * 101 + '"'}, r"'name' must be at most 100 characters"),
    ({"name": "1979-05-27"}, r"'name' must be a string, not the date/time 1979-05-27"),
    ({"hom": "[0.0, -0.1, 0.0, 0.3, 0.0]", "home": None}, r"unknown key 'hom'; did you mean 'home'\?"),
    ({"tip_lnk": '"r_gripper"'}, r"unknown key 'tip_lnk'; did you mean 'tip_link'\?"),
    ({"colour": '"red"'}, r"unknown key 'colour'; valid keys are: name, urdf"),
    ({"tip_link": None}, r"robot card lacks tip_link"),
    ({"kind": '"robo"'}, r"'kind' must be one of robot, human, not the string 'robo'"),
    ({"title": "3.5"}, r"'title' must be a string, not the number 3.5"),
    ({"forward": "[0, 0, 0]"}, r"'forward' must be three finite numbers, not all zero"),
    ({"forward": "[1, nan, 0]"}, r"'forward' must be three finite numbers"),
    (
        {"joint_matrix": "[[0, 1, 2], [1, 0, 4]]"},
        r"'joint_matrix' must be a list of rows .*holds the integer 4",
    ),
    ({"joint_matrix": "[[0, 1, 2], [1, 0]]"}, r"'joint_matrix' must be a list of rows of three integers"),
    (
        {"joint_matrix": "[[0, 1, 1], [1, 0, 2]]"},
        r"'joint_matrix': unit 0 of the joint matrix is \[0, 1, 1\]",
    ),
    ({"joint_matrix": "[[0, 1, 2], [1, 0, 2]]"}, r"'joint_matrix' does not fit the chain: .*holds 4 joints"),
    ({"paper_joint_matrix": '"K"'}, r"'paper_joint_matrix' must be a list of rows"),
    ({"human_arm": "5"}, r"'human_arm' must be a table"),
]


@pytest.mark.parametrize(
    ("keys", "pattern"), CARD_CASES, ids=[re.sub(r"\W+", "_", str(k))[:40] for k, _ in CARD_CASES]
)
def test_bad_card_keys_are_refused_by_name(tmp_path: Path, keys: dict, pattern: str) -> None:
    path = write_card(tmp_path, **keys)
    with pytest.raises(XekbcError) as caught:
        load_card(path)
    message = str(caught.value)
    assert "\n" not in message
    assert re.search(pattern, message), message
    assert str(path) in message or "tip link" in message  # chain errors name the URDF instead


HUMAN_CARD = {
    "name": '"demonstrator"',
    "kind": '"human"',
    "urdf": '"human_arm_5dof.urdf"',
    "base_link": '"torso"',
    "tip_link": '"wrist"',
    "home": None,
}


@pytest.mark.parametrize(
    ("table", "pattern"),
    [
        ("{ upper_arm = 0.3, dof = 6 }", r"'human_arm'.dof must be 5 or 7"),
        ("{ dof = 5.0 }", r"'human_arm'.dof must be an integer"),
        ("{ upper_am = 0.3 }", r"'human_arm': unknown key 'upper_am'; did you mean 'upper_arm'\?"),
        ("{ forearm = -0.2 }", r"'human_arm'.forearm must be a finite number > 0"),
        ("{ hand = nan }", r"'human_arm'.hand must be a finite number > 0, not nan"),
        ("{ dof = 7 }", r"a 7-DoF human_arm runs from 'torso' to 'hand', not 'torso' to 'wrist'"),
    ],
)
def test_bad_human_arm_tables_are_refused_by_key(tmp_path: Path, table: str, pattern: str) -> None:
    path = write_card(tmp_path, **{**HUMAN_CARD, "human_arm": table})
    with pytest.raises(RobotModelError, match=pattern):
        load_card(path)


def test_a_good_human_arm_table_sets_the_segment_lengths(tmp_path: Path) -> None:
    card = load_card(
        write_card(tmp_path, **{**HUMAN_CARD, "human_arm": "{ upper_arm = 0.3, forearm = 0.25 }"})
    )
    assert card.model.dof == 5
    assert card.model.link_lengths.sum() == pytest.approx(0.55, abs=1e-9)


def test_toml_syntax_errors_give_the_line(tmp_path: Path) -> None:
    path = write_card(tmp_path, text='name = "mynao"\nurdf = "nao_v6_right_arm.urdf"\nbase_link = torso\n')
    with pytest.raises(RobotModelError, match=r"card.toml: not valid TOML: .*line 3"):
        load_card(path)


def test_a_card_that_is_not_utf8_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "caf\u00e9"\n'.encode("latin-1"))
    with pytest.raises(RobotModelError, match=r"latin1.toml: not UTF-8 text \(byte 0xe9 at offset 11\)"):
        load_card(path)


def test_a_card_folder_is_refused(tmp_path: Path) -> None:
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    with pytest.raises(RobotModelError, match=r"folder.toml: cannot read the robot card"):
        load_card(folder)


def test_unknown_card_names_suggest_the_closest(tmp_path: Path) -> None:
    with pytest.raises(
        RobotModelError, match=r"unknown robot 'nao2' \(did you mean 'nao'\?\); robot cards are: amir"
    ):
        load_card("nao2")
    with pytest.raises(RobotModelError, match=r"unknown robot '../robots/nao'"):
        load_card("../robots/nao")


def test_cards_built_in_python_need_plain_names() -> None:
    with pytest.raises(RobotModelError, match=r"robot card '../x': 'name' must be a plain name"):
        RobotCard("../x", Path("nao_v6_right_arm.urdf"), "torso", "r_gripper")
    with pytest.raises(RobotModelError, match=r"'home' must be finite angles"):
        RobotCard("x", Path("nao_v6_right_arm.urdf"), "torso", "r_gripper", home=(0.0, math.nan))


@pytest.mark.parametrize(
    ("keys", "pattern"),
    [
        ({"home": '"abc"'}, r"'home' must be a list"),
        ({"urdf": "7"}, r"'urdf' must be a string"),
        ({"hom": "[0.0]", "home": None}, r"did you mean 'home'\?"),
        ({"home": "[0.0, nan, 0.0, 0.3, 0.0]"}, r"item 1 is the number nan"),
    ],
)
def test_bad_cards_on_the_command_line_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], keys: dict, pattern: str
) -> None:
    card = write_card(tmp_path, **keys)
    assert_refused(capsys, pattern, "joint-matrix", "--robot", card)
    out = tmp_path / "out"
    assert_refused(capsys, pattern, "retarget", tmp_path / "missing.trc", "--robot", card, "--out", out)
    assert not out.exists()


# ----------------------------------------------------------------------------- card fuzzing
def _toml_string(text: str) -> str:
    """A TOML basic string: backslash, quote and control characters escaped."""
    escaped = "".join(
        f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F else "\\" + c if c in '"\\' else c for c in text
    )
    return f'"{escaped}"'


def _toml(value: object) -> str:
    """TOML source of a Python value (inline arrays and tables)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return (
            "nan"
            if math.isnan(value)
            else ("inf" if value > 0 else "-inf")
            if math.isinf(value)
            else repr(value)
        )
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, (datetime.date, datetime.time)):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_string(k)} = {_toml(v)}" for k, v in value.items()) + "}"
    raise TypeError(type(value))


_TEXT = st.text(alphabet=st.characters(exclude_categories=("Cs",)), max_size=12)
_SCALARS = st.one_of(
    _TEXT,
    st.sampled_from(
        ["nao_v6_right_arm.urdf", "torso", "r_gripper", "RBicep", "human", "robot", "..", "a/b", ".x"]
    ),
    st.integers(-10, 10),
    st.integers(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.dates(),
)
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: (
        st.lists(inner, max_size=6)
        | st.dictionaries(st.sampled_from(["upper_arm", "forearm", "hand", "dof", "x"]), inner, max_size=4)
    ),
    max_leaves=12,
)
# Near-valid values that reach the deeper checks (angle lists of any length, joint-matrix rows).
_NEAR = st.one_of(
    st.lists(st.floats(-3.0, 3.0), max_size=8),
    st.lists(st.lists(st.integers(-1, 4), min_size=2, max_size=4), min_size=1, max_size=5),
    st.fixed_dictionaries(
        {}, optional={"upper_arm": st.floats(-1, 1), "dof": st.integers(4, 8), "hand": st.floats(0.01, 0.2)}
    ),
)
_BASES = [
    {
        "name": "mynao",
        "urdf": "nao_v6_right_arm.urdf",
        "base_link": "torso",
        "tip_link": "r_gripper",
        "home": [0.0, -0.1, 0.0, 0.3, 0.0],
        "kind": "robot",
        "forward": [1.0, 0.0, 0.0],
    },
    {
        "name": "demonstrator",
        "kind": "human",
        "urdf": "human_arm_5dof.urdf",
        "base_link": "torso",
        "tip_link": "wrist",
        "human_arm": {"upper_arm": 0.3, "forearm": 0.25, "hand": 0.08, "dof": 5},
    },
]


@st.composite
def fuzzed_cards(draw: st.DrawFn) -> dict:
    """A valid card with some keys replaced by values of random types, some dropped, some added."""
    card = dict(draw(st.sampled_from(_BASES)))
    keys = sorted(CARD_SCHEMA)
    for key in draw(st.sets(st.sampled_from(keys), max_size=3)):
        card[key] = draw(_VALUES | _NEAR)
    if draw(st.integers(0, 4)) == 0:
        del card[draw(st.sampled_from(sorted(card)))]
    if draw(st.integers(0, 3)) == 0:
        card[draw(st.text(alphabet=string.ascii_letters + "_", min_size=1, max_size=10))] = draw(_VALUES)
    return card


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(card=fuzzed_cards())
def test_fuzzed_cards_raise_only_our_errors(tmp_path: Path, card: dict) -> None:
    path = tmp_path / "fuzz.toml"
    path.write_text(
        "".join(f"{_toml_string(key)} = {_toml(value)}\n" for key, value in card.items()), encoding="utf-8"
    )
    try:
        loaded = load_card(path)
    except XekbcError as err:
        assert "\n" not in str(err)
        return
    assert set(card) <= set(CARD_SCHEMA)
    assert loaded.model.dof == loaded.home_q.size and np.isfinite(loaded.home_q).all()
    assert loaded.model.scale_constant > 0


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(raw=st.binary(max_size=200) | _TEXT.map(lambda text: text.encode("utf-8")))
def test_arbitrary_bytes_as_a_card_raise_only_our_errors(tmp_path: Path, raw: bytes) -> None:
    path = tmp_path / "raw.toml"
    path.write_bytes(raw)
    with pytest.raises(XekbcError):
        load_card(path)


# ----------------------------------------------------------------------------- URDF chains
def _chain() -> str:
    return chain_urdf([[0, 0, 0], [0, 0, 0.2], [0, 0, 0.4]], [[0, 0, 1], [0, 1, 0], [0, 1, 0]], [0.1, 0, 0.4])


def _joint_2(urdf: str, old: str, new: str) -> str:
    """``urdf`` with ``old`` replaced by ``new`` inside joint_2's element only."""
    start = urdf.index('<joint name="joint_2"')
    end = urdf.index("</joint>", start)
    assert old in urdf[start:end]
    return urdf[:start] + urdf[start:end].replace(old, new, 1) + urdf[end:]


def _origin_of_joint_2(urdf: str) -> str:
    return re.search(r'<joint name="joint_2".*?<origin xyz="([^"]*)"', urdf).group(1)


def _bad_urdfs() -> list[tuple[str, str, str]]:
    good = _chain()
    axis = re.search(r'<joint name="joint_2".*?<axis xyz="([^"]*)"', good).group(1)
    zero_lengths = chain_urdf([[0, 0, 0], [0, 0, 0], [0, 0, 0]], [[0, 0, 1], [0, 1, 0], [1, 0, 0]], [0, 0, 0])
    return [
        (
            "zero axis",
            _joint_2(good, f'axis xyz="{axis}"', 'axis xyz="0 0 0"'),
            r"joint 'joint_2' has the zero axis '0 0 0'",
        ),
        (
            "nan origin",
            _joint_2(good, _origin_of_joint_2(good), "nan 0 0.2"),
            r"joint 'joint_2' origin xyz: 'nan 0 0.2' is not a list of 3 finite",
        ),
        (
            "inf rpy",
            _joint_2(good, 'rpy="', 'rpy="inf '),
            r"joint 'joint_2' origin rpy: .* is not a list of 3 finite",
        ),
        (
            "inf axis",
            _joint_2(good, f'axis xyz="{axis}"', 'axis xyz="0 inf 0"'),
            r"joint 'joint_2' axis: '0 inf 0' is not a list of 3 finite",
        ),
        (
            "nan lower",
            _joint_2(good, 'lower="-2.0"', 'lower="nan"'),
            r"joint 'joint_2': limit lower='nan' is not a finite number",
        ),
        (
            "inf velocity",
            _joint_2(good, 'velocity="1"', 'velocity="inf"'),
            r"joint 'joint_2': limit velocity='inf' is not a finite number",
        ),
        (
            "zero velocity",
            _joint_2(good, 'velocity="1"', 'velocity="0"'),
            r"joint 'joint_2' has velocity limit 0.0; it must be positive",
        ),
        (
            "negative effort",
            _joint_2(good, 'effort="1"', 'effort="-3"'),
            r"joint 'joint_2' has negative effort limit -3.0",
        ),
        (
            "lower above upper",
            _joint_2(good, 'lower="-2.0" upper="2.0"', 'lower="1.0" upper="-1.0"'),
            r"joint 'joint_2' has lower limit 1.0 above upper -1.0",
        ),
        (
            "duplicate link",
            good.replace('<link name="tip"/>', '<link name="tip"/><link name="link_1"/>'),
            r"link name 'link_1' used more than once",
        ),
        (
            "duplicate joint",
            good.replace('name="joint_3"', 'name="joint_1"'),
            r"joint name 'joint_1' used more than once",
        ),
        (
            "nameless link",
            good.replace('<link name="tip"/>', '<link name="tip"/><link/>'),
            r"a <link> has no name",
        ),
        (
            "nan visual origin",
            good.replace(
                '<link name="link_1"/>',
                '<link name="link_1"><visual><origin xyz="0 nan 0"/><geometry><sphere radius="0.1"/></geometry></visual></link>',
            ),
            r"link 'link_1' visual origin xyz: '0 nan 0' is not a list of 3 finite",
        ),
        (
            "nan inertial origin",
            good.replace(
                '<link name="link_2"/>',
                '<link name="link_2"><inertial><origin xyz="0 0 0" rpy="nan 0 0"/><mass value="1"/></inertial></link>',
            ),
            r"link 'link_2' inertial origin rpy: 'nan 0 0' is not a list of 3 finite",
        ),
        (
            "zero-length links",
            zero_lengths,
            r"the chain 'base' -> 'tip' has links of zero length only .*scale d would be 0",
        ),
    ]


BAD_URDFS = _bad_urdfs()


@pytest.mark.parametrize(("case", "urdf", "pattern"), BAD_URDFS, ids=[case for case, _, _ in BAD_URDFS])
def test_bad_urdf_chains_are_refused_by_name(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str, urdf: str, pattern: str
) -> None:
    with pytest.raises(RobotModelError, match=pattern):
        RobotModel.from_urdf_string(urdf, "base", "tip", source="chain.urdf")
    path = tmp_path / "chain.urdf"
    path.write_text(urdf)
    line = assert_refused(capsys, pattern, "joint-matrix", "--urdf", path, "--base", "base", "--tip", "tip")
    assert str(path) in line


def test_the_unmodified_chain_loads() -> None:
    model = RobotModel.from_urdf_string(_chain(), "base", "tip")
    assert model.dof == 3 and model.scale_constant == pytest.approx(0.2 + 0.2 + 0.1)


def test_a_zero_axis_on_a_fixed_joint_is_harmless() -> None:
    urdf = _chain().replace(
        '<joint name="tip_fixed" type="fixed">', '<joint name="tip_fixed" type="fixed"><axis xyz="0 0 0"/>'
    )
    assert RobotModel.from_urdf_string(urdf, "base", "tip").dof == 3


def _same_name_urdf(joint: str, fixed: str) -> str:
    """A head chain (yaw, pitch) plus an arm joint outside it; the pitch joint is called ``joint``
    and the fixed tip joint ``fixed``, names a link may share."""

    def rev(name: str, parent: str, child: str, xyz: str, axis: str) -> str:
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="0.1 0 0.2"/><axis xyz="{axis}"/>'
            f'<limit lower="-2" upper="2" velocity="1" effort="1"/></joint>\n'
        )

    return (
        '<robot name="head">\n<link name="torso"/><link name="Neck"/><link name="HeadPitch"/><link name="CameraTop"/>'
        '<link name="RShoulder"/>\n'
        + rev("HeadYaw", "torso", "Neck", "0 0 0.1265", "0 0 1")
        + rev(joint, "Neck", "HeadPitch", "0.01 0 0.02", "0 1 0")
        + f'<joint name="{fixed}" type="fixed"><parent link="HeadPitch"/><child link="CameraTop"/>'
        '<origin xyz="0.059 0 0.064" rpy="0 0.02 0"/></joint>\n'
        + rev("RShoulderPitch", "torso", "RShoulder", "0 -0.098 0.1", "0 1 0")
        + "</robot>\n"
    )


@pytest.mark.parametrize(
    ("base", "tip"), [("torso", "CameraTop"), ("torso", "HeadPitch"), ("Neck", "CameraTop")]
)
def test_a_link_and_a_joint_may_share_a_name(base: str, tip: str) -> None:
    shared = RobotModel.from_urdf_string(_same_name_urdf("HeadPitch", "CameraTop"), base, tip)
    renamed = RobotModel.from_urdf_string(_same_name_urdf("HeadPitchJoint", "CameraFixed"), base, tip)
    assert shared.joint_names == tuple(
        "HeadPitch" if n == "HeadPitchJoint" else n for n in renamed.joint_names
    )
    assert "HeadPitch" in shared.link_placements()
    rng = np.random.default_rng(7)
    for q in rng.uniform(-1.5, 1.5, (5, shared.dof)):
        a, b = shared.fk(q), renamed.fk(q)
        np.testing.assert_allclose(a.position, b.position, atol=1e-12)
        np.testing.assert_allclose(a.rotation, b.rotation, atol=1e-12)
        np.testing.assert_allclose(shared.jacobian(q), renamed.jacobian(q), atol=1e-12)
    np.testing.assert_allclose(shared.link_lengths, renamed.link_lengths, atol=1e-12)


def test_the_collision_model_of_a_chain_with_a_shared_name(tmp_path: Path) -> None:
    from lerobot_xekbc.kinematics.collision import CollisionModel

    sphere = '<collision><origin xyz="0 0 0.05"/><geometry><sphere radius="0.03"/></geometry></collision>'
    models = []
    for joint, fixed in (("HeadPitch", "CameraTop"), ("HeadPitchJoint", "CameraFixed")):
        xml = _same_name_urdf(joint, fixed)
        for link in ("torso", "Neck", "HeadPitch", "CameraTop"):
            xml = xml.replace(f'<link name="{link}"/>', f'<link name="{link}">{sphere}</link>')
        path = tmp_path / f"{joint}.urdf"
        path.write_text(xml)
        models.append(CollisionModel(RobotModel.from_urdf(path, "torso", "CameraTop"), floor=-0.05))
    shared, renamed = models
    assert shared.num_pairs == renamed.num_pairs > 0
    q = np.random.default_rng(3).uniform(-1.5, 1.5, (6, 2))
    np.testing.assert_allclose(
        shared.clearance(q).self_distance, renamed.clearance(q).self_distance, atol=1e-12
    )
    np.testing.assert_allclose(
        shared.clearance(q).floor_distance, renamed.clearance(q).floor_distance, atol=1e-12
    )


# ----------------------------------------------------------------------------- parameters from Python
def _numeric_fields(cls: type) -> list[tuple[str, str]]:
    return [(f.name, f.type) for f in dataclasses.fields(cls) if f.type in ("int", "float")]


@pytest.mark.parametrize("cls", [IMKParams, EmbodimentConfig])
def test_every_numeric_field_refuses_nan_and_wrong_types(cls: type) -> None:
    fields = _numeric_fields(cls)
    assert len(fields) >= 10
    for name, kind in fields:
        bad = [math.nan, math.inf, "1", True] + ([1.5] if kind == "int" else [])
        for value in bad:
            with pytest.raises(ParameterError, match=rf"^{cls.__name__}\.{name} = .*: must be") as caught:
                cls(**{name: value})
            assert caught.value.field == name


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"max_outer": -1}, r"IMKParams.max_outer = -1: must be an integer >= 0"),
        ({"max_inner": 0}, r"IMKParams.max_inner = 0: must be an integer >= 1"),
        ({"eta_q": 0.0}, r"IMKParams.eta_q = 0.0: must be a finite number > 0"),
        ({"eta_x": -1.0}, r"IMKParams.eta_x = -1.0: must be a finite number > 0"),
        ({"adam_lr": 0.0}, r"IMKParams.adam_lr"),
        ({"position_weight": -0.1}, r"IMKParams.position_weight = -0.1: must be a finite number >= 0"),
        (
            {"position_weight": 0.0, "orientation_weight": 0.0},
            r"position_weight and orientation_weight are both 0",
        ),
        ({"null_space_pull": 1}, r"IMKParams.null_space_pull = 1: must be true or false"),
        ({"free_joint_inertia": -1e-3}, r"IMKParams.free_joint_inertia"),
        ({"tol_q": -1e-4}, r"IMKParams.tol_q"),
    ],
)
def test_imk_params_are_range_checked(kwargs: dict, pattern: str) -> None:
    with pytest.raises(ParameterError, match=pattern):
        IMKParams(**kwargs)


def test_imk_params_accept_the_edges_that_mean_something() -> None:
    params = IMKParams(
        max_outer=0, adam_steps=0, lambda_q=0.0, free_joint_inertia=0.0, position_weight=0.0, tol_x=0
    )
    assert dataclasses.replace(params, eta_q=0.5).eta_q == 0.5
    with pytest.raises(ParameterError, match="max_backtracks"):
        dataclasses.replace(params, max_backtracks=-2)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"epochs": 0}, r"EmbodimentConfig.epochs = 0: must be an integer >= 1"),
        ({"hidden_dim": 0}, r"EmbodimentConfig.hidden_dim = 0: must be an integer >= 1"),
        ({"num_layers": 0}, r"EmbodimentConfig.num_layers"),
        ({"batch_size": 0}, r"EmbodimentConfig.batch_size"),
        ({"lr": 0.0}, r"EmbodimentConfig.lr = 0.0: must be a finite number > 0"),
        (
            {"local_negative_fraction": 1.5},
            r"EmbodimentConfig.local_negative_fraction = 1.5: must be a finite number >= 0 and <= 1",
        ),
        ({"seed": -1}, r"EmbodimentConfig.seed = -1: must be an integer >= 0"),
        ({"group_negatives": "yes"}, r"EmbodimentConfig.group_negatives = 'yes': must be true or false"),
    ],
)
def test_embodiment_config_is_range_checked(kwargs: dict, pattern: str) -> None:
    with pytest.raises(ParameterError, match=pattern):
        EmbodimentConfig(**kwargs)


# ----------------------------------------------------------------------------- options on the command line
OPTION_CASES = [
    (
        ["retarget", "d.trc", "--robot", "nao", "--imk-solver", "paper", "--imk", "max_outer=-1"],
        r"--imk max_outer=-1: must be an integer >= 0",
    ),
    (
        ["retarget", "d.trc", "--robot", "nao", "--imk-solver", "paper", "--imk", "eta_q=nan"],
        r"--imk eta_q=nan: must be a finite number > 0, not nan",
    ),
    (
        ["retarget", "d.trc", "--robot", "nao", "--imk-solver", "paper", "--imk", "eta_qq=0.2"],
        r"--imk eta_qq=0.2: unknown key 'eta_qq'; did you mean 'eta_q'\?",
    ),
    (
        ["retarget", "d.trc", "--robot", "nao", "--imk-solver", "paper", "--imk", "max_outer=2.5"],
        r"--imk max_outer=2.5: max_outer must be an integer, not '2.5'",
    ),
    (
        ["retarget", "d.trc", "--robot", "nao", "--imk-solver", "paper", "--imk", "null_space_pull=maybe"],
        r"null_space_pull must be true or false, not 'maybe'",
    ),
    (
        ["retarget", "d.trc", "--robot", "nao", "--imk-solver", "paper", "--imk", "eta_q"],
        r"--imk eta_q: expected KEY=VALUE",
    ),
    (
        [
            "retarget",
            "d.trc",
            "--robot",
            "nao",
            "--imk-solver",
            "paper",
            "--imk",
            "position_weight=0",
            "--imk",
            "orientation_weight=0",
        ],
        r"--imk position_weight=0: position_weight and orientation_weight are both 0",
    ),
    (
        ["build-dataset", "d.trc", "--robot", "nao", "--imk-solver", "paper", "--imk", "max_inner=0"],
        r"--imk max_inner=0: must be an integer >= 1",
    ),
    (
        ["retarget", "d.trc", "--robot", "nao", "--imk", "joint_weight=nan"],
        r"--imk joint_weight=nan: must be a finite number >= 0",
    ),
    (
        ["retarget", "d.trc", "--robot", "nao", "--imk", "joint_weigth=0.1"],
        r"unknown key 'joint_weigth'; did you mean 'joint_weight'\?",
    ),
    (
        ["retarget", "d.trc", "--robot", "nao", "--imk", "max_iterations=1.5"],
        r"max_iterations must be an integer, not '1.5'",
    ),
    (
        ["build-dataset", "d.trc", "--robot", "nao", "--imk", "velocity_fraction=2"],
        r"--imk velocity_fraction=2: must be a finite number > 0 and <= 1",
    ),
    (
        ["build-dataset", "d.trc", "--robot", "nao", "--target-fps", "0"],
        r"--target-fps 0: must be an integer >= 1",
    ),
    (
        ["build-dataset", "d.trc", "--robot", "nao", "--target-fps", "-30"],
        r"--target-fps -30: must be an integer >= 1",
    ),
    (
        ["build-dataset", "d.trc", "--robot", "nao", "--num-workers", "0"],
        r"--num-workers 0: must be an integer >= 1",
    ),
    (["retarget", "d.trc", "--robot", "nao", "--fps", "0"], r"--fps 0.0: must be a finite number > 0"),
    (
        ["retarget", "d.trc", "--robot", "nao", "--fps", "nan"],
        r"--fps nan: must be a finite number > 0, not nan",
    ),
    (["demo-info", "d.trc", "--fps", "-30"], r"--fps -30.0: must be a finite number > 0"),
    (["retarget", "d.trc", "--robot", "nao", "--max-gap", "-1"], r"--max-gap -1: must be an integer >= 0"),
    (
        ["retarget", "d.trc", "--robot", "nao", "--smooth", "-2"],
        r"--smooth -2.0: must be a finite number >= 0",
    ),
    (
        ["retarget", "d.trc", "--robot", "nao", "--smooth", "inf"],
        r"--smooth inf: must be a finite number >= 0, not inf",
    ),
    (["gap", "d.trc", "--robot", "nao", "--epochs", "0"], r"--epochs 0: must be an integer >= 1"),
    (["gap", "d.trc", "--robot", "nao", "--hidden-dim", "0"], r"--hidden-dim 0: must be an integer >= 1"),
    (["gap", "d.trc", "--robot", "nao", "--layers", "-1"], r"--layers -1: must be an integer >= 1"),
    (["gap", "d.trc", "--robot", "nao", "--max-units", "0"], r"--max-units 0: must be an integer >= 1"),
    (["gap", "d.trc", "--robot", "nao", "--seed", "-5"], r"--seed -5: must be an integer >= 0"),
    (["gap", "d.trc", "--robot", "nao", "--max-gap", "-3"], r"--max-gap -3: must be an integer >= 0"),
    (
        ["sim-eval", "--replay", "--dataset", "ds", "--tolerance", "nan"],
        r"--tolerance nan: must be a finite number > 0",
    ),
    (
        ["sim-eval", "--replay", "--dataset", "ds", "--substeps", "0"],
        r"--substeps 0: must be an integer >= 1",
    ),
    (
        ["sim-eval", "--replay", "--dataset", "ds", "--episode", "-1"],
        r"--episode -1: must be an integer >= 0",
    ),
    (
        ["sim-eval", "--replay", "--dataset", "ds", "--collision-margin", "-0.01"],
        r"--collision-margin -0.01: must be a finite number >= 0",
    ),
]


@pytest.mark.parametrize(
    ("argv", "pattern"), OPTION_CASES, ids=[" ".join(a[:1] + a[3:]) for a, _ in OPTION_CASES]
)
def test_bad_option_values_are_one_line_naming_the_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], pattern: str
) -> None:
    out = tmp_path / "out"
    extra = [] if argv[0] == "demo-info" else ["--out", out]
    assert_refused(capsys, pattern, *argv, *extra)
    assert not out.exists()


@pytest.mark.parametrize(
    ("option", "value", "pattern"),
    [
        ("--fps", "0", r"--fps 0.0: must be a finite number > 0"),
        ("--frames", "1", r"--frames 1: must be an integer >= 2"),
        ("--laps", "nan", r"--laps nan"),
        ("--height", "-1.7", r"--height -1.7"),
        ("--jitter", "-0.1", r"--jitter -0.1"),
        ("--dropped", "-1", r"--dropped -1"),
        ("--decimals", "-2", r"--decimals -2"),
    ],
)
def test_make_demo_refuses_out_of_range_numbers(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str, value: str, pattern: str
) -> None:
    out = tmp_path / "demo"
    assert_refused(capsys, pattern, "make-demo", out, option, value)
    assert not out.exists()


def test_good_imk_options_reach_the_params() -> None:
    from lerobot_xekbc.cli.retarget_cmd import imk_params

    params = imk_params(["eta_q=0.25", "max_outer=0", "null_space_pull=false", " tol_q = 1e-3 "])
    assert (params.eta_q, params.max_outer, params.null_space_pull, params.tol_q) == (0.25, 0, False, 1e-3)
