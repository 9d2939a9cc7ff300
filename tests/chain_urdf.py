"""Build URDF text for a serial chain given joint origins and axes in the base frame at q = 0.

The same chain can be written with identity joint frames (axes as given), with every axis along
local z and the rotation carried by the origins' rpy, or with negated axes.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def _frame_aligning_z(axis: np.ndarray, spin: float) -> np.ndarray:
    """A rotation whose z column is ``axis``, turned by ``spin`` about it."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    base = np.column_stack((x, y, z))
    c, s = np.cos(spin), np.sin(spin)
    return base @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _origin(xyz: np.ndarray, rotation: np.ndarray) -> str:
    rpy = pin.rpy.matrixToRpy(rotation)
    return f'<origin xyz="{xyz[0]:.12g} {xyz[1]:.12g} {xyz[2]:.12g}" rpy="{rpy[0]:.15g} {rpy[1]:.15g} {rpy[2]:.15g}"/>'


def chain_urdf(
    origins: np.ndarray,
    axes: np.ndarray,
    tip: np.ndarray,
    *,
    style: str = "aligned",
    lower: float = -2.0,
    upper: float = 2.0,
    seed: int = 0,
    joint_types: list[str] | None = None,
) -> str:
    """URDF of a chain ``base -> link_1 .. link_n -> tip`` (style: aligned, rotated or negated)."""
    rng = np.random.default_rng(seed)
    origins, axes, tip = np.asarray(origins, float), np.asarray(axes, float), np.asarray(tip, float)
    n = len(origins)
    types = joint_types or ["revolute"] * n
    frames = [np.eye(3)]
    for axis in axes:
        frames.append(
            _frame_aligning_z(axis, rng.uniform(-np.pi, np.pi)) if style == "rotated" else np.eye(3)
        )
    parts = ['<?xml version="1.0"?>\n<robot name="chain">\n  <link name="base"/>\n']
    previous = np.zeros(3)
    for i in range(n):
        parent_rot, own_rot = frames[i], frames[i + 1]
        xyz = parent_rot.T @ (origins[i] - previous)
        if style == "rotated":
            axis_text = "0 0 1"
        else:
            axis = -axes[i] if style == "negated" else axes[i]
            axis_text = " ".join(f"{v:.12g}" for v in axis)
        limit = (
            f'<limit lower="{lower}" upper="{upper}" velocity="1" effort="1"/>'
            if types[i] != "continuous"
            else ""
        )
        parts.append(
            f'  <link name="link_{i + 1}"/>\n  <joint name="joint_{i + 1}" type="{types[i]}">'
            f'<parent link="{"base" if i == 0 else f"link_{i}"}"/><child link="link_{i + 1}"/>'
            f'{_origin(xyz, parent_rot.T @ own_rot)}<axis xyz="{axis_text}"/>{limit}</joint>\n'
        )
        previous = origins[i]
    last_rot = frames[-1]
    parts.append(
        f'  <link name="tip"/>\n  <joint name="tip_fixed" type="fixed"><parent link="link_{n}"/><child link="tip"/>'
        f"{_origin(last_rot.T @ (tip - previous), last_rot.T)}</joint>\n</robot>\n"
    )
    return "".join(parts)
