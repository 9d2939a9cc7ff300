"""How alike two paths are in shape, whatever their place, orientation and size."""

from __future__ import annotations

import numpy as np


def similarity_shape_error(path: np.ndarray, reference: np.ndarray) -> float:
    """RMS distance between ``path`` and ``reference`` after the best rotation, translation and
    uniform scale of ``path`` (Umeyama), over the RMS radius of ``reference``: a displaced, tilted or
    smaller circle is still a circle (0), a line drawn for a circle is not."""
    path, reference = np.asarray(path, float), np.asarray(reference, float)
    P = path - path.mean(axis=0)
    H = reference - reference.mean(axis=0)
    size = float(np.sqrt((H**2).sum(axis=1).mean()))
    spread = float((P**2).sum())
    if size < 1e-12:
        return 0.0
    if spread < 1e-18:
        return 1.0
    U, S, Vt = np.linalg.svd(H.T @ P)
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(U @ Vt)) or 1.0)])
    rotation = U @ D @ Vt
    scale = float(np.trace(np.diag(S) @ D)) / spread
    return float(np.sqrt(((scale * P @ rotation.T - H) ** 2).sum(axis=1).mean()) / size)
