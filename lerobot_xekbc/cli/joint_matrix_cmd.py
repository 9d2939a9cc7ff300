"""``xekbc joint-matrix``: a chain's joint matrix K, joints, limits and alignment to the human."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from lerobot_xekbc.errors import XekbcError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "joint-matrix",
        help="print a robot's joint matrix K",
        description="Derive the joint matrix K of a robot card or of any URDF chain (paper §3.3.2), and "
        "optionally its virtual-unit alignment against another embodiment.",
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--robot", help="robot card name or .toml path (see `xekbc robots`)")
    source.add_argument("--urdf", help="any URDF file; needs --base and --tip")
    parser.add_argument("--base", help="base link of the chain (with --urdf)")
    parser.add_argument("--tip", help="end-effector link of the chain (with --urdf)")
    parser.add_argument("--against", metavar="CARD", help="align against this embodiment, e.g. 'human'")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(run=run)


def _finite(values: np.ndarray) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in values]


def describe(model, matrix) -> dict:  # noqa: ANN001
    """The JSON-ready description of a chain and its K."""
    from lerobot_xekbc.kinematics import AXIS_NAMES

    axes = model.joint_axes()
    return {
        "robot": model.name,
        "urdf": model.source,
        "base_link": model.base_link,
        "tip_link": model.tip_link,
        "K": matrix.K.tolist(),
        "joints": list(matrix.joint_names),
        "joint_axes": np.round(axes, 6).tolist(),
        "axis_classes": [AXIS_NAMES[col] for _, col in matrix.slots],
        "units_of_joints": [unit + 1 for unit, _ in matrix.slots],
        "lower": _finite(model.lower),
        "upper": _finite(model.upper),
        "velocity": _finite(model.velocity_limit),
        "effort": _finite(model.effort_limit),
        "link_lengths": np.round(model.link_lengths, 6).tolist(),
        "scale_constant": round(model.scale_constant, 6),
    }


def describe_alignment(alignment, against: str, robot: str) -> dict:  # noqa: ANN001
    """The JSON-ready alignment of the robot (target) against another embodiment (source)."""
    side = alignment.expanded_side
    return {
        "against": against,
        "against_K": alignment.source.K.tolist(),
        "robot_K": alignment.target.K.tolist(),
        "expanded": {"source": against, "target": robot}.get(side) if side else None,
        "virtual_rows": list(alignment.source_virtual or alignment.target_virtual),
        "G_joint": alignment.g_joint,
        "candidates": [{"virtual_rows": list(rows), "G_joint": g} for rows, g in alignment.placements()],
        "correspondence": [{"joint": j, "from": s} for j, s in alignment.correspondence()],
    }


def _chain(args: argparse.Namespace):  # noqa: ANN202
    from lerobot_xekbc.kinematics import RobotModel, derive_joint_matrix, load_card

    if args.robot:
        card = load_card(args.robot)
        return card.model, card.K, card.title or card.name
    if not (args.base and args.tip):
        raise XekbcError("--urdf needs --base LINK and --tip LINK")
    model = RobotModel.from_urdf(args.urdf, args.base, args.tip)
    return model, derive_joint_matrix(model), args.urdf


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.kinematics import align, load_card

    model, matrix, title = _chain(args)
    report = describe(model, matrix)
    if args.against:
        other = load_card(args.against)
        report["alignment"] = describe_alignment(align(other.K, matrix), other.name, model.name)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(_text(report, title))
    return 0


def _fmt(value: float | None) -> str:
    return "   inf" if value is None else f"{value:8.4f}"


def _text(report: dict, title: str) -> str:
    lines = [
        f"{report['robot']}: {title}",
        f"  URDF {report['urdf']}",
        f"  chain {report['base_link']} -> {report['tip_link']}, {len(report['joints'])} joints, "
        f"d = {report['scale_constant']:.4f} m (eq. 1)",
        "",
        f"  {'joint':<18} {'axis at q=0 (base frame)':<26} {'class':<6} unit {'lower':>8} {'upper':>8} {'vel':>8}",
    ]
    for i, name in enumerate(report["joints"]):
        axis = "[" + ", ".join(f"{v:+.3f}" for v in report["joint_axes"][i]) + "]"
        lines.append(
            f"  {name:<18} {axis:<26} {report['axis_classes'][i]:<6} {report['units_of_joints'][i]:>4} "
            f"{_fmt(report['lower'][i])} {_fmt(report['upper'][i])} {_fmt(report['velocity'][i])}"
        )
    lines += ["", "  K (rows = joint units from the base; columns = roll pitch yaw)"]
    lines += [f"    [{' '.join(str(v) for v in row)}]" for row in report["K"]]
    alignment = report.get("alignment")
    if alignment:
        lines += [
            "",
            f"  against {alignment['against']}: K = {alignment['against_K']}, robot K = {alignment['robot_K']} (aligned)",
        ]
        if alignment["expanded"]:
            lines.append(
                f"    {alignment['expanded']} expanded with virtual fixed units at rows {[r + 1 for r in alignment['virtual_rows']]}"
            )
            scores = ", ".join(
                f"{[r + 1 for r in c['virtual_rows']]}: {c['G_joint']}" for c in alignment["candidates"][:20]
            )
            lines.append(f"    G_joint per placement: {scores}")
        lines.append(f"    shared joint slots G_joint = {alignment['G_joint']}")
        lines.append("    correspondence (robot joint <- demonstrator joint):")
        for row in alignment["correspondence"]:
            source = row["from"] or "- (zero mask: free in imitation kinematics)"
            lines.append(f"      {row['joint']:<18} <- {source}")
    return "\n".join(lines)
