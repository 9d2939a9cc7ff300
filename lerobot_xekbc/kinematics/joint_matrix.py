"""The joint matrix K, the joint angle matrix Q(q) and the unit joint matrix C (paper §3.3.2).

K has one row per joint unit and one column per rotation axis of the base frame (roll x, pitch y,
yaw z); entry k > 0 says the unit's k-th joint from the base turns about that axis, 0 that the
unit has no joint about it. A row of zeros is a virtual fixed unit (eq. 13).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_xekbc.errors import JointMatrixError

AXIS_NAMES = ("roll", "pitch", "yaw")


@dataclass(frozen=True)
class JointMatrix:
    """K (units x 3) with the chain's joint names; joint i of the chain sits at ``slots[i]``."""

    K: np.ndarray
    joint_names: tuple[str, ...] = ()
    slots: tuple[tuple[int, int], ...] = field(init=False)

    def __post_init__(self) -> None:
        K = np.array(self.K, dtype=int)
        if K.ndim != 2 or K.shape[1] != 3:
            raise JointMatrixError(f"a joint matrix has 3 columns (roll, pitch, yaw); got shape {K.shape}")
        slots: list[tuple[int, int]] = []
        for unit, row in enumerate(K):
            used = sorted(int(v) for v in row if v != 0)
            if any(v < 0 or v > 3 for v in row) or used != list(range(1, len(used) + 1)):
                raise JointMatrixError(
                    f"unit {unit} of the joint matrix is {row.tolist()}: its non-zero entries must number the "
                    f"unit's joints 1, 2, 3 from the base, each once"
                )
            for order in range(1, len(used) + 1):
                slots.append((unit, int(np.flatnonzero(row == order)[0])))
        names = tuple(self.joint_names) or tuple(f"joint_{i + 1}" for i in range(len(slots)))
        if len(names) != len(slots):
            raise JointMatrixError(
                f"the joint matrix {K.tolist()} holds {len(slots)} joints, but {len(names)} names were given"
            )
        K.setflags(write=False)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "slots", tuple(slots))

    @property
    def units(self) -> int:
        """Number of joint units, virtual ones included."""
        return self.K.shape[0]

    @property
    def dof(self) -> int:
        """Number of joints."""
        return len(self.slots)

    @property
    def C(self) -> np.ndarray:
        """Unit joint matrix C = f_u(K) (eqs. 13-14): 1 where a joint exists."""
        return (self.K > 0).astype(int)

    def jam(self, q: np.ndarray) -> np.ndarray:
        """Joint angle matrix Q(q): (..., units, 3) with every angle at its K position (eq. 6)."""
        q = np.asarray(q, dtype=float)
        if q.shape[-1] != self.dof:
            raise JointMatrixError(
                f"expected {self.dof} joint angles {list(self.joint_names)}, got shape {q.shape}"
            )
        Q = np.zeros(q.shape[:-1] + (self.units, 3))
        rows, cols = self.slot_arrays()
        Q[..., rows, cols] = q
        return Q

    def vector(self, Q: np.ndarray) -> np.ndarray:
        """Joint angle vector q(Q), the inverse of :meth:`jam`."""
        Q = np.asarray(Q, dtype=float)
        if Q.shape[-2:] != (self.units, 3):
            raise JointMatrixError(f"expected a ({self.units}, 3) joint angle matrix, got shape {Q.shape}")
        rows, cols = self.slot_arrays()
        return Q[..., rows, cols]

    def slot_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Row and column index arrays of the joints' slots, in chain order."""
        if not self.slots:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
        rows, cols = zip(*self.slots, strict=True)
        return np.array(rows), np.array(cols)

    def with_virtual_units(self, positions: tuple[int, ...]) -> JointMatrix:
        """K expanded with virtual fixed units [0, 0, 0] at the given row indices of the result."""
        total = self.units + len(positions)
        if len(set(positions)) != len(positions) or any(p < 0 or p >= total for p in positions):
            raise JointMatrixError(f"virtual unit rows {positions} do not fit a matrix of {total} units")
        rows = iter(self.K)
        K = np.array([[0, 0, 0] if r in positions else next(rows) for r in range(total)], dtype=int)
        return JointMatrix(K, self.joint_names)

    def axis_of(self, joint: int) -> str:
        """Name of the axis class (roll, pitch, yaw) of chain joint ``joint``."""
        return AXIS_NAMES[self.slots[joint][1]]

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, JointMatrix)
            and np.array_equal(self.K, other.K)
            and self.joint_names == other.joint_names
        )

    def __hash__(self) -> int:
        return hash((self.K.tobytes(), self.K.shape, self.joint_names))
