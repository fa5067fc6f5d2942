"""The arithmetic of sampling the FM2 fields, shared by the grasp phase's fingertip waves
(:class:`fm2gym.planning.grasp_phase.FingerWave`) and the episode's fields (:mod:`fm2gym.fields`): fields
stacked with their gradients as channels (per metre; one interpolation samples them all), world points in
the palm frame (m), and a finger's arrival time extended beyond its window at unit slope (s at unit speed).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from fm2gym.grid import VoxelGrid

__all__ = ["beyond_window", "row_norms", "to_palm", "with_gradients"]


def with_gradients(grid: VoxelGrid, fields: Sequence[ArrayLike]) -> np.ndarray:
    """Fields on ``grid`` stacked with their gradients (per metre) as channels: (*shape, 4 * len(fields)).

    In float32, as the observations are: half the memory to fill at each reset (what float32 changes: see
    docs/planner-notes.md, "The fields in float32").
    """
    out = []
    for f in fields:
        f = np.asarray(f, dtype=np.float32)
        out.append(f)
        out.extend(np.gradient(f, *grid.spacing))
    return np.stack(out, axis=-1)


def row_norms(x: np.ndarray) -> np.ndarray:
    """The Euclidean norm of each row of ``x`` (N, D): ``np.linalg.norm(x, axis=1)``'s arithmetic, without its
    dispatch (a per-step cost in the observation's features)."""
    return np.sqrt(np.add.reduce(x * x, axis=1))


def to_palm(points: ArrayLike, palm: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """World points (N, 3) in the palm frame, row by row (one (1, 3) product per row, stacked): a batched
    (N, 3) product may round otherwise, and the fingertip features must not depend on how many points are
    sampled at once."""
    return ((np.asarray(points, dtype=float).reshape(-1, 3) - palm)[:, None, :] @ rot)[:, 0]


def beyond_window(s: np.ndarray, local: np.ndarray, inside: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Sampled (T, grad T) rows (N, 4; palm frame) at ``inside``, the window point nearest each ``local``,
    extended to ``local``: T plus the distance, and along the clamped axes the distance's gradient; the
    gradient then turned into the world (row by row, as :func:`to_palm`)."""
    out = local - inside
    if out.any():  # some point beyond its window (the common case: none)
        gap = row_norms(out)
        far = gap > 0
        s[far, 0] += gap[far]
        s[far, 1:] = np.where(out[far] != 0, out[far] / np.maximum(gap[far, None], 1e-300), s[far, 1:])
    s[:, 1:] = (s[:, None, 1:] @ rot.T)[:, 0]
    return s
