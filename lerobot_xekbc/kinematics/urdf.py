"""Read the parts of a URDF that decide whether an arm chain can be used, with clear errors.

Pinocchio builds the kinematics; this module only checks the file, finds the chain between two
links and rewrites continuous joints as revolute ones so every chain joint has one coordinate.
The checks refuse, naming the link or joint, what Pinocchio would accept and compute nonsense from:
duplicate names, zero joint axes, non-finite origins, axes and limits (docs/errors.md lists them).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from lerobot_xekbc.errors import RobotModelError

SUPPORTED_CHAIN_JOINTS = ("revolute", "continuous")
# Joint types whose <axis> sets the motion (a zero axis leaves it undefined).
AXIS_JOINTS = ("revolute", "continuous", "prismatic", "planar")


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` element: its name, type, links, axis and limits."""

    name: str
    type: str
    parent: str
    child: str
    axis: tuple[float, float, float]
    lower: float
    upper: float
    velocity: float
    effort: float
    mimic: bool
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class UrdfDescription:
    """The parsed tree of a URDF file: links, joints, and the joint that ends at each link."""

    source: str
    robot_name: str
    links: tuple[str, ...]
    joints: tuple[UrdfJoint, ...]
    root: ET.Element

    def joint_into(self, link: str) -> UrdfJoint | None:
        """The joint whose child is ``link`` (None for the root link)."""
        for joint in self.joints:
            if joint.child == link:
                return joint
        return None

    def path_to_root(self, link: str) -> list[UrdfJoint]:
        """Joints from ``link`` up to the root link, nearest first."""
        path: list[UrdfJoint] = []
        seen: set[str] = set()
        while (joint := self.joint_into(link)) is not None:
            if joint.name in seen:
                raise RobotModelError(f"{self.source}: joint '{joint.name}' closes a kinematic loop")
            seen.add(joint.name)
            path.append(joint)
            link = joint.parent
        return path

    def chain(self, base_link: str, tip_link: str) -> list[UrdfJoint]:
        """All joints (fixed included) from ``base_link`` down to ``tip_link``, base first."""
        for link, role in ((base_link, "base"), (tip_link, "tip")):
            if link not in self.links:
                raise RobotModelError(
                    f"{self.source}: {role} link '{link}' does not exist; links are: {', '.join(self.links)}"
                )
        if base_link == tip_link:
            raise RobotModelError(f"{self.source}: base and tip are the same link '{base_link}'")
        upward = self.path_to_root(tip_link)
        chain: list[UrdfJoint] = []
        for joint in upward:
            chain.append(joint)
            if joint.parent == base_link:
                return chain[::-1]
        ancestors = [tip_link] + [joint.parent for joint in upward]
        raise RobotModelError(
            f"{self.source}: tip link '{tip_link}' is not below base link '{base_link}'; "
            f"links from the tip up to the root are: {', '.join(ancestors)}"
        )


def _floats(text: str | None, count: int, default: tuple[float, ...], where: str) -> tuple[float, ...]:
    if text is None:
        return default
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        raise RobotModelError(f"{where}: '{text}' is not a list of {count} numbers") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise RobotModelError(f"{where}: '{text}' is not a list of {count} finite numbers")
    return values


def _limit(element: ET.Element | None, key: str, default: float, where: str) -> float:
    if element is None or element.get(key) is None:
        return default
    try:
        value = float(element.get(key))
    except ValueError:
        raise RobotModelError(f"{where}: limit {key}='{element.get(key)}' is not a number") from None
    if not math.isfinite(value):
        raise RobotModelError(f"{where}: limit {key}='{element.get(key)}' is not a finite number")
    return value


def _origin(element: ET.Element, where: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The ``xyz`` and ``rpy`` of an element's ``<origin>`` (zeros when absent), finite."""
    origin = element.find("origin")
    if origin is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return (
        _floats(origin.get("xyz"), 3, (0.0, 0.0, 0.0), f"{where} origin xyz"),
        _floats(origin.get("rpy"), 3, (0.0, 0.0, 0.0), f"{where} origin rpy"),
    )


def _duplicates(names: list[str]) -> list[str]:
    return sorted(name for name, count in Counter(names).items() if count > 1)


def _check_links(root: ET.Element, source: str) -> tuple[str, ...]:
    """Link names, each present and used once; the origins inside every link finite."""
    links = []
    for element in root.findall("link"):
        name = element.get("name", "")
        if not name:
            raise RobotModelError(f"{source}: a <link> has no name")
        for part in ("inertial", "visual", "collision"):
            for child in element.findall(part):
                _origin(child, f"{source}: link '{name}' {part}")
        links.append(name)
    if not links:
        raise RobotModelError(f"{source}: the URDF has no <link>")
    twice = _duplicates(links)
    if twice:
        raise RobotModelError(
            f"{source}: link name{'s' if len(twice) > 1 else ''} {', '.join(map(repr, twice))} used more than once"
        )
    return tuple(links)


def parse_urdf(xml: str, source: str) -> UrdfDescription:
    """Parse URDF text; ``source`` names the file in every error."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as err:
        line, column = err.position
        raise RobotModelError(f"{source}: not valid XML (line {line}, column {column}): {err}") from None
    if root.tag != "robot":
        raise RobotModelError(f"{source}: the root element is <{root.tag}>, a URDF has <robot>")
    links = _check_links(root, source)
    joints = []
    for element in root.findall("joint"):
        name = element.get("name", "")
        if not name:
            raise RobotModelError(f"{source}: a <joint> has no name")
        where = f"{source}: joint '{name}'"
        parent, child = element.find("parent"), element.find("child")
        if parent is None or child is None:
            raise RobotModelError(f"{where} lacks a <parent> or <child> element")
        jtype = element.get("type", "")
        axis = _floats(
            element.find("axis").get("xyz") if element.find("axis") is not None else None,
            3,
            (1.0, 0.0, 0.0),
            f"{where} axis",
        )
        if jtype in AXIS_JOINTS and math.hypot(*axis) < 1e-12:
            raise RobotModelError(
                f"{where} has the zero axis '{element.find('axis').get('xyz')}'; a {jtype} joint needs a direction"
            )  # type: ignore[union-attr]
        xyz, rpy = _origin(element, where)
        limit = element.find("limit")
        if jtype == "revolute" and limit is None:
            raise RobotModelError(f"{where} is revolute but has no <limit lower upper velocity effort>")
        unbounded = jtype == "continuous"
        joints.append(
            UrdfJoint(
                name=name,
                type=jtype,
                parent=parent.get("link", ""),
                child=child.get("link", ""),
                axis=axis,
                lower=-math.inf if unbounded else _limit(limit, "lower", 0.0, where),
                upper=math.inf if unbounded else _limit(limit, "upper", 0.0, where),
                velocity=_limit(limit, "velocity", math.inf, where),
                effort=_limit(limit, "effort", math.inf, where),
                mimic=element.find("mimic") is not None,
                xyz=xyz,  # type: ignore[arg-type]
                rpy=rpy,  # type: ignore[arg-type]
            )
        )
    twice = _duplicates([joint.name for joint in joints])
    if twice:
        raise RobotModelError(
            f"{source}: joint name{'s' if len(twice) > 1 else ''} {', '.join(map(repr, twice))} used more than once"
        )
    for joint in joints:
        for link in (joint.parent, joint.child):
            if link not in links:
                raise RobotModelError(
                    f"{source}: joint '{joint.name}' refers to link '{link}', which does not exist"
                )
    return UrdfDescription(
        source=source, robot_name=root.get("name", ""), links=links, joints=tuple(joints), root=root
    )


def read_urdf(path: str | Path) -> UrdfDescription:
    """Read and parse a URDF file."""
    path = Path(path)
    try:
        xml = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise RobotModelError(f"{path}: URDF file not found") from None
    except (OSError, UnicodeDecodeError) as err:
        raise RobotModelError(f"{path}: cannot read the URDF ({err})") from None
    return parse_urdf(xml, str(path))


@dataclass(frozen=True)
class UrdfVisual:
    """One primitive ``<visual>`` of a link: its shape, size and pose in the link frame."""

    link: str
    shape: str  # box, cylinder, sphere or mesh
    size: tuple[float, ...]  # box: x y z; cylinder: radius length; sphere: radius; mesh: scale
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    rgba: tuple[float, float, float, float] | None
    mesh: str = ""


def link_visuals(description: UrdfDescription) -> list[UrdfVisual]:
    """Every ``<visual>`` of the file (materials resolved from ``<robot>``-level definitions)."""
    colors = {}
    for material in description.root.findall("material"):
        color = material.find("color")
        if color is not None and material.get("name"):
            colors[material.get("name")] = _floats(color.get("rgba"), 4, (0.7, 0.7, 0.7, 1.0), "material")
    out = []
    for link in description.root.findall("link"):
        name = link.get("name", "")
        for visual in link.findall("visual"):
            where = f"{description.source}: link '{name}' visual"
            origin = visual.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, 3, (0.0, 0.0, 0.0), where)
            rpy = _floats(origin.get("rpy") if origin is not None else None, 3, (0.0, 0.0, 0.0), where)
            material = visual.find("material")
            rgba = None
            if material is not None:
                color = material.find("color")
                rgba = (
                    _floats(color.get("rgba"), 4, (0.7, 0.7, 0.7, 1.0), where)
                    if color is not None
                    else colors.get(material.get("name", ""))
                )
            geometry = visual.find("geometry")
            shape = geometry[0] if geometry is not None and len(geometry) else None
            if shape is None:
                continue
            if shape.tag == "box":
                size = _floats(shape.get("size"), 3, (0.01, 0.01, 0.01), where)
            elif shape.tag == "cylinder":
                size = (float(shape.get("radius", 0.01)), float(shape.get("length", 0.01)))
            elif shape.tag == "sphere":
                size = (float(shape.get("radius", 0.01)),)
            elif shape.tag == "mesh":
                out.append(
                    UrdfVisual(
                        name,
                        "mesh",
                        _floats(shape.get("scale"), 3, (1.0, 1.0, 1.0), where),
                        xyz,
                        rpy,
                        rgba,
                        shape.get("filename", ""),
                    )
                )
                continue
            else:
                continue
            out.append(UrdfVisual(name, shape.tag, size, xyz, rpy, rgba))  # type: ignore[arg-type]
    return out


def check_chain_joints(description: UrdfDescription, chain: list[UrdfJoint]) -> None:
    """Refuse chain joints a joint matrix cannot represent (prismatic, planar, floating, mimic) and
    limits no motion can meet (lower above upper, velocity not positive, negative effort)."""
    for joint in chain:
        if joint.type == "fixed":
            continue
        if joint.type not in SUPPORTED_CHAIN_JOINTS:
            raise RobotModelError(
                f"{description.source}: joint '{joint.name}' is {joint.type}; the joint matrix represents "
                f"only rotational joints (revolute or continuous) between the base and the tip"
            )
        if joint.mimic:
            raise RobotModelError(
                f"{description.source}: joint '{joint.name}' mimics another joint; a mimic joint inside the "
                f"arm chain is not supported"
            )
        if joint.lower > joint.upper:
            raise RobotModelError(
                f"{description.source}: joint '{joint.name}' has lower limit {joint.lower} above upper {joint.upper}"
            )
        if joint.velocity <= 0:
            raise RobotModelError(
                f"{description.source}: joint '{joint.name}' has velocity limit {joint.velocity}; it must be positive"
            )
        if joint.effort < 0:
            raise RobotModelError(
                f"{description.source}: joint '{joint.name}' has negative effort limit {joint.effort}"
            )


def pinocchio_ready_xml(description: UrdfDescription) -> str:
    """URDF text with continuous joints turned revolute and mimic tags dropped, for Pinocchio.

    Continuous joints would otherwise get two coordinates (cos, sin) in Pinocchio; as revolute
    joints with wide limits they keep one angle, and their true unboundedness is kept by us.
    """
    root = ET.fromstring(ET.tostring(description.root))
    for element in root.findall("joint"):
        mimic = element.find("mimic")
        if mimic is not None:
            element.remove(mimic)
        if element.get("type") == "continuous":
            element.set("type", "revolute")
            limit = element.find("limit")
            if limit is None:
                limit = ET.SubElement(element, "limit")
            limit.set("lower", str(-1.0e3))
            limit.set("upper", str(1.0e3))
            limit.set("velocity", limit.get("velocity", "1e3"))
            limit.set("effort", limit.get("effort", "1e3"))
    return ET.tostring(root, encoding="unicode")
