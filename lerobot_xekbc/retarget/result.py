"""The retargeting result of one robot: targets, the three reconstructions, convergence, metrics."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_xekbc.retarget.metrics import (
    joint_error,
    largest_step,
    limit_violations,
    path_rmse,
    peak_acceleration_ratio,
    peak_speed_ratio,
    shape_error,
    similarity_shape_error,
)

METHODS = ("ik", "jam", "imk")


@dataclass(frozen=True)
class Reconstruction:
    """One method's joint trajectory and the end-effector poses it produces (robot base frame)."""

    q: np.ndarray  # (T, dof)
    positions: np.ndarray  # (T, 3)
    rotations: np.ndarray  # (T, 3, 3)
    unconverged: np.ndarray  # (T,) bool
    seconds: float  # solve time for all frames
    self_distance: np.ndarray | None = None  # (T,) smallest distance between two links (m)
    floor_distance: np.ndarray | None = None  # (T,) smallest distance of a link to the floor (m)


@dataclass(frozen=True)
class RetargetResult:
    """Everything :func:`retarget` computed for one robot over one demonstration."""

    robot: str
    joint_names: tuple[str, ...]
    fps: float
    lower: np.ndarray
    upper: np.ndarray
    q_target: np.ndarray
    mask: np.ndarray
    target_positions: np.ndarray
    target_rotations: np.ndarray
    ik: Reconstruction
    jam: Reconstruction
    imk: Reconstruction
    human_q: np.ndarray
    human_joint_names: tuple[str, ...]
    human_positions: np.ndarray  # (T, 3) human tip relative to the shoulder (torso frame)
    scale: float
    shoulder: np.ndarray
    signs: np.ndarray
    ik_iterations: np.ndarray
    imk_iterations: np.ndarray
    ik_error: np.ndarray
    ik_reached: np.ndarray
    correspondence: tuple[tuple[str, str | None], ...]
    params: dict[str, Any] = field(default_factory=dict)
    velocity_limit: np.ndarray | None = None  # (dof,) rad/s
    acceleration_limit: np.ndarray | None = None  # (dof,) rad/s^2 (inf: none) when the card states them
    placement_scale: float = 1.0  # IMK's placement of the target path: scale about its centre
    placement_offset: np.ndarray | None = None  # (3,) and offset (m, base frame)
    retime_factor: float = 1.0  # how many times slower than the demonstration the episode plays

    @property
    def num_frames(self) -> int:
        return int(self.q_target.shape[0])

    def placed_target(self) -> np.ndarray:
        """The target path where IMK drew it: scaled about its centre and offset (base frame)."""
        if self.placement_offset is None:
            return self.target_positions
        centre = self.target_positions.mean(axis=0)
        return centre + self.placement_scale * (self.target_positions - centre) + self.placement_offset

    def method(self, name: str) -> Reconstruction:
        """The reconstruction named 'ik', 'jam' or 'imk'."""
        if name not in METHODS:
            raise KeyError(f"unknown method '{name}'; choose one of {', '.join(METHODS)}")
        return getattr(self, name)

    def metrics(self) -> dict[str, dict[str, float | int]]:
        """Per method: how close to the targets (shape errors, joint error, position RMSE) and
        whether a robot can execute it (limits, peak speed over the limit, largest step, frames
        in self-collision or below the floor, clearance, unconverged frames)."""
        out: dict[str, dict[str, float | int]] = {}
        for name in METHODS:
            rec = self.method(name)
            entry: dict[str, float | int] = {
                "shape_error": shape_error(rec.positions, self.target_positions),
                "similarity_shape_error": similarity_shape_error(rec.positions, self.target_positions),
                "joint_error": joint_error(rec.q, self.q_target, self.mask),
                "limit_violations": limit_violations(rec.q, self.lower, self.upper),
                "unconverged_frames": int(rec.unconverged.sum()),
                "ms_per_frame": 1000.0 * rec.seconds / max(self.num_frames, 1),
                "position_rmse_m": path_rmse(rec.positions, self.target_positions),
                "largest_step_rad": largest_step(rec.q),
                "retime_factor": self.retime_factor,
            }
            if self.velocity_limit is not None:
                entry["peak_speed_over_limit"] = peak_speed_ratio(rec.q, self.velocity_limit, self.fps)
            if self.acceleration_limit is not None:
                entry["peak_acceleration_over_limit"] = peak_acceleration_ratio(
                    rec.q, self.acceleration_limit, self.fps
                )
            for key, distances in (
                ("self_collision_frames", rec.self_distance),
                ("floor_frames", rec.floor_distance),
            ):
                if distances is not None:
                    entry[key] = int((np.asarray(distances) < 0.0).sum())
            finite = [
                np.asarray(d)[np.isfinite(d)]
                for d in (rec.self_distance, rec.floor_distance)
                if d is not None
            ]
            finite = [d for d in finite if d.size]
            if finite:
                entry["min_clearance_m"] = float(min(d.min() for d in finite))
            if name == "imk" and self.placement_offset is not None:
                entry["placement_scale"] = self.placement_scale
                entry["placement_offset_m"] = [float(v) for v in self.placement_offset]
            out[name] = entry
        return out

    # persistence -------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the result as one ``.npz`` file (arrays) with its metadata as JSON inside."""
        path = Path(path)
        arrays: dict[str, np.ndarray] = {}
        for key, value in asdict(self).items():
            if isinstance(value, dict) and key in METHODS:
                for sub, array in value.items():
                    if array is not None:
                        arrays[f"{key}.{sub}"] = np.asarray(array)
            elif isinstance(value, np.ndarray):
                arrays[key] = value
        meta = {
            "robot": self.robot,
            "joint_names": list(self.joint_names),
            "human_joint_names": list(self.human_joint_names),
            "fps": self.fps,
            "scale": self.scale,
            "correspondence": [list(pair) for pair in self.correspondence],
            "params": self.params,
            "placement_scale": self.placement_scale,
            "retime_factor": self.retime_factor,
        }
        arrays["meta"] = np.array(json.dumps(meta))
        from lerobot_xekbc.outputs import write_with

        def write(tmp: Path) -> None:
            with tmp.open("wb") as stream:  # a file object: numpy appends no '.npz' to the name
                np.savez_compressed(stream, **arrays)

        return write_with(path, write)

    @classmethod
    def load(cls, path: str | Path) -> RetargetResult:
        """Read a result written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            recs = {
                name: Reconstruction(
                    data[f"{name}.q"],
                    data[f"{name}.positions"],
                    data[f"{name}.rotations"],
                    data[f"{name}.unconverged"],
                    float(data[f"{name}.seconds"]),
                    *(
                        data[f"{name}.{sub}"] if f"{name}.{sub}" in data.files else None
                        for sub in ("self_distance", "floor_distance")
                    ),
                )
                for name in METHODS
            }
            plain = {k: data[k] for k in data.files if "." not in k and k != "meta"}
        return cls(
            robot=meta["robot"],
            joint_names=tuple(meta["joint_names"]),
            fps=meta["fps"],
            human_joint_names=tuple(meta["human_joint_names"]),
            scale=meta["scale"],
            correspondence=tuple((a, b) for a, b in meta["correspondence"]),
            params=meta["params"],
            placement_scale=float(meta.get("placement_scale", 1.0)),
            retime_factor=float(meta.get("retime_factor", 1.0)),
            **recs,
            **{k: v for k, v in plain.items() if k != "scale"},
        )
