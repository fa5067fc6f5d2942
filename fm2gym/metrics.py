"""Path quality metrics, in one place: length, clearance, smoothness and planning time.

Every planner in fm2gym (the FM2 core, the palm and fingertip paths of the grasp planner) reports its paths
through :func:`path_metrics`, so the numbers in figures, benchmarks and evaluations mean the same thing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["arc_lengths", "turning_angles", "path_metrics"]


def arc_lengths(points: ArrayLike) -> np.ndarray:
    """The length (m) of a polyline (N, D) from its first point to each of its points, (N,), 0 first."""
    pts = np.asarray(points, dtype=float)
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])


def turning_angles(points: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Turning angle (rad) at each interior vertex of a polyline, and the arc length (m) it is spread over.

    The arc length of a vertex is the mean of its two adjacent segments, so ``angle / arc`` is the discrete
    curvature (rad/m). Repeated points are dropped first.
    """
    pts = np.asarray(points, dtype=float)
    seg = np.diff(pts, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    keep = lengths > 1e-12
    seg, lengths = seg[keep], lengths[keep]
    if len(seg) < 2:
        return np.zeros(0), np.zeros(0)
    unit = seg / lengths[:, None]
    cos = np.clip(np.einsum("ij,ij->i", unit[:-1], unit[1:]), -1.0, 1.0)
    return np.arccos(cos), 0.5 * (lengths[:-1] + lengths[1:])


def path_metrics(
    points: ArrayLike, clearance: ArrayLike | None = None, timings: dict[str, float] | None = None
) -> dict[str, float]:
    """Quality of a path given as (N, D) points in metres.

    - ``length`` (m);
    - ``min_clearance`` and ``mean_clearance`` (m), from ``clearance`` (distance to obstacles at each point);
    - ``turning_per_metre`` (rad/m): total turning angle divided by length, the path's mean curvature;
    - ``max_turning_per_metre`` (rad/m): the sharpest turn, the largest discrete curvature;
    - ``max_turning_angle`` (rad): the largest single turning angle;
    - ``time_<stage>`` and ``time_total`` (s), from ``timings``.
    """
    pts = np.asarray(points, dtype=float)
    length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    angles, arcs = turning_angles(pts)
    out = {
        "length": length,
        "turning_per_metre": float(angles.sum() / length) if length > 0 else 0.0,
        "max_turning_per_metre": float((angles / arcs).max()) if len(angles) else 0.0,
        "max_turning_angle": float(angles.max()) if len(angles) else 0.0,
    }
    if clearance is not None:
        clearance = np.asarray(clearance, dtype=float)
        out["min_clearance"] = float(clearance.min())
        out["mean_clearance"] = float(clearance.mean())
    if timings:
        out.update({f"time_{k}": float(v) for k, v in timings.items()})
        out["time_total"] = float(sum(timings.values()))
    return out
