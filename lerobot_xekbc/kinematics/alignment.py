"""Align two joint matrices with virtual fixed units and map joint angles between them (eqs. 9-20).

The matrix with fewer units is expanded: virtual units [0, 0, 0] go where the number of shared
joint slots G_joint = sum(C_target * C_expand) (eqs. 15-16) is largest. Among equally good
placements the one keeping the real units nearest the base wins (virtual units toward the tip),
which is the lexicographically smallest tuple of real-unit rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from lerobot_xekbc.errors import JointMatrixError
from lerobot_xekbc.kinematics.joint_matrix import JointMatrix

MAX_LISTED_CANDIDATES = 5000


def _unit_scores(small: np.ndarray, large: np.ndarray) -> np.ndarray:
    """Shared joint slots between every unit of ``small`` and every unit of ``large``."""
    return small @ large.T


def best_real_rows(small: JointMatrix, large: JointMatrix) -> tuple[tuple[int, ...], int]:
    """Rows of the expanded matrix that keep ``small``'s real units, and the G_joint they reach.

    Dynamic programming over order-preserving placements; ties go to the earliest rows.
    """
    m, n = small.units, large.units
    if m > n:
        raise JointMatrixError(f"cannot expand a {m}-unit matrix to {n} units")
    score = _unit_scores(small.C, large.C)
    # best[i][j]: best G placing units i.. of small into rows j.. of large
    best = np.full((m + 1, n + 1), -1, dtype=int)
    best[m, :] = 0
    for i in range(m - 1, -1, -1):
        for j in range(n - (m - i), -1, -1):
            take = score[i, j] + best[i + 1, j + 1]
            skip = best[i, j + 1] if n - (j + 1) >= m - i else -1
            best[i, j] = max(take, skip)
    rows: list[int] = []
    j = 0
    for i in range(m):
        while score[i, j] + best[i + 1, j + 1] != best[i, j]:
            j += 1
        rows.append(j)
        j += 1
    return tuple(rows), int(best[0, 0])


def insertion_candidates(small: JointMatrix, large: JointMatrix) -> list[tuple[tuple[int, ...], int]]:
    """Every placement of virtual units into ``small`` (rows of the virtual units) with its G_joint.

    The list of eq. (19) when one unit is inserted; capped at MAX_LISTED_CANDIDATES entries.
    """
    m, n = small.units, large.units
    out = []
    for virtual in combinations(range(n), n - m):
        expanded = small.with_virtual_units(virtual)
        out.append((virtual, int((expanded.C * large.C).sum())))
        if len(out) >= MAX_LISTED_CANDIDATES:
            break
    return out


@dataclass(frozen=True)
class Alignment:
    """Source (demonstrator) and target (robot) joint matrices expanded to the same number of units."""

    source: JointMatrix
    target: JointMatrix
    source_virtual: tuple[int, ...]
    target_virtual: tuple[int, ...]
    g_joint: int

    @property
    def shared(self) -> np.ndarray:
        """C_gap = C_source * C_target (eq. 15): slots where both have a joint."""
        return self.source.C * self.target.C

    def source_to_target(self, q_source: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Target joint angles from source angles, and the mask of target joints that have a source
        counterpart; joints without one are zero (the zero mask of eq. 10)."""
        Q = self.source.jam(q_source) * self.target.C
        return self.target.vector(Q), self.target.vector(self.source.C).astype(bool)

    def target_to_source(self, q_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Source joint angles from target angles (eq. 9), with the mask of source joints kept."""
        Q = self.target.jam(q_target) * self.source.C
        return self.source.vector(Q), self.source.vector(self.target.C).astype(bool)

    @property
    def expanded_side(self) -> str | None:
        """'source' or 'target': which matrix received virtual units (None when none was needed)."""
        if self.source_virtual:
            return "source"
        return "target" if self.target_virtual else None

    def placements(self) -> list[tuple[tuple[int, ...], int]]:
        """Every placement the expanded side could have had, with its G_joint (eq. 19)."""
        if self.expanded_side is None:
            return []
        expanded, other, virtual = (
            (self.source, self.target, self.source_virtual)
            if self.expanded_side == "source"
            else (self.target, self.source, self.target_virtual)
        )
        original = JointMatrix(np.delete(expanded.K, list(virtual), axis=0), expanded.joint_names)
        return insertion_candidates(original, other)

    def correspondence(self) -> list[tuple[str, str | None]]:
        """For every target joint, the source joint it copies (None where masked)."""
        source_at = dict(zip(self.source.slots, self.source.joint_names, strict=True))
        return [
            (name, source_at.get(slot))
            for slot, name in zip(self.target.slots, self.target.joint_names, strict=True)
        ]


def align(source: JointMatrix, target: JointMatrix) -> Alignment:
    """Expand whichever matrix has fewer units so both have the same, maximising G_joint."""
    if source.units == target.units:
        return Alignment(source, target, (), (), int((source.C * target.C).sum()))
    small, large = (source, target) if source.units < target.units else (target, source)
    real_rows, g_joint = best_real_rows(small, large)
    virtual = tuple(r for r in range(large.units) if r not in real_rows)
    expanded = small.with_virtual_units(virtual)
    if small is source:
        return Alignment(expanded, target, virtual, (), g_joint)
    return Alignment(source, expanded, (), virtual, g_joint)
