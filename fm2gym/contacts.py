"""Precision-grasp contacts: three points on the object whose triangle's barycentre is its centre of mass,
and their quality (force closure, Ferrari-Canny epsilon) with point contacts with friction.

A ball is the exception: its first candidates lie on circles ``SPHERE_CRADLE`` radii beyond its equator along
the approach (the deepest first, then shallower ones for the balls the fingers cannot cradle so deep), so the
barycentre is on the approach axis through the centre, not at it: cradled, the contact normals carry its weight,
where a ball held at its equator is only squeezed sideways (measured: docs/notes.md, ``fm2gym/contacts.py``).

Contacts are described in *palm axes*: relative to the object's centre, in the axes of the palm at its
pre-grasp orientation (z is the approach direction, the thumb on the palm's -y side). One finger each:
the thumb on the object's -y side, the two fingers on the +y side or on the +-x faces, so the triangle
encloses the centre of mass (the paper's section III-C).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import ConvexHull, QhullError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "CLOSURE_EPSILON",
    "SPREAD_PATTERNS",
    "TIP_GAP",
    "WIDE_SPREAD_PATTERNS",
    "Contacts",
    "SPHERE_CRADLE",
    "box_candidates",
    "centred",
    "cradle_candidates",
    "fingertips_apart",
    "force_closure",
    "grasp_quality",
    "round_candidates",
    "spread_candidates",
]

# How far beyond a ball's equator (in radii, along the approach) its cradles lie, the deepest tried first.
SPHERE_CRADLE = (0.3, 0.25, 0.2, 0.15, 0.1)
# The Ferrari-Canny epsilon above which contacts are in force closure (above the hull's round-off).
CLOSURE_EPSILON = 1e-6


@dataclass(frozen=True)
class Contacts:
    """Contact ``points`` (F, 3) and inward surface ``normals`` (F, 3), in palm axes about the object centre.
    ``ranked``: the set comes from a family whose order is its preference (the three-finger families, their
    order set in physics), so a planner takes the first feasible one; a set of the spread search
    (:func:`spread_candidates`, ordered by stagger alone) is taken only clear of the scene by 2 mm while
    another may be."""

    points: np.ndarray
    normals: np.ndarray
    label: str = ""
    ranked: bool = True

    @property
    def barycentre(self) -> np.ndarray:
        return self.points.mean(axis=0)


def box_candidates(hx: float, hy: float, hz: float, n_fingers: int) -> Iterator[Contacts]:
    """Thumb on the -y face, index on +x, middle on -x, fingers' y chosen so the barycentre is the centre."""
    if n_fingers != 3:
        return
    for y_split, dz in itertools.product((0.5, 0.35, 0.65), (0.0, -0.25, 0.25)):
        y1 = hy * y_split  # index y; the middle gets hy - y1, so the mean y is (-hy + y1 + y2) / 3 = 0
        y2 = hy - y1
        if not (-hy < y1 < hy and -hy < y2 < hy):
            continue
        z = dz * hz
        pts = np.array([[0.0, -hy, -2 * z], [hx, y1, z], [-hx, y2, z]])
        normals = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
        yield Contacts(pts, normals, f"box y1={y1:.4f} dz={z:.4f}")


def cradle_candidates(radius: float, n_fingers: int) -> Iterator[Contacts]:
    """A ball's contacts evenly spaced on circles ``SPHERE_CRADLE`` radii beyond its equator, thumb toward -y."""
    for depth, offset in itertools.product(SPHERE_CRADLE, (0.0, -10.0, 10.0)):
        z = depth * radius
        ring = math.sqrt(radius**2 - z**2)
        rad = np.radians([-90.0 + offset + 360.0 * i / n_fingers for i in range(n_fingers)])
        pts = np.stack([ring * np.cos(rad), ring * np.sin(rad), np.full(n_fingers, z)], axis=1)
        yield Contacts(pts, -pts / radius, f"ball cradle depth={depth:.2f} offset={offset:.0f}deg")


def round_candidates(radius: float, height_span: float, n_fingers: int) -> Iterator[Contacts]:
    """Equal angular spacing around the vertical axis, the thumb toward -y: the barycentre is on the axis."""
    for offset, dz in itertools.product((0.0, -10.0, 10.0), (0.0, -0.2, 0.2)):
        # Thumb at -90 deg; the fingers spread evenly over the +y side.
        angles = [-90.0 + offset] + [-90.0 + offset + 360.0 * (i + 1) / n_fingers for i in range(n_fingers - 1)]
        z = dz * height_span
        rad = np.radians(angles)
        zs = np.full(n_fingers, z)
        zs[0] = -(n_fingers - 1) * z  # keeps the mean height at the centre
        pts = np.stack([radius * np.cos(rad), radius * np.sin(rad), zs], axis=1)
        normals = -np.stack([np.cos(rad), np.sin(rad), np.zeros(n_fingers)], axis=1)
        if height_span == radius:  # a sphere: points on its surface, normals radial
            pts = pts / np.linalg.norm(pts, axis=1, keepdims=True) * radius
            normals = -pts / radius
        yield Contacts(pts, normals, f"round offset={offset:.0f}deg dz={z:.4f}")


def centred(candidates: Iterable[Contacts]) -> Iterator[Contacts]:
    """The candidates whose barycentre lies on the approach axis through the object's centre (palm axes),
    as they are asked for."""
    return (c for c in candidates if np.linalg.norm(c.barycentre[:2]) < 1e-9)


#: The least surface gap (m) between two fingertips at their contacts.
TIP_GAP = 0.001


def fingertips_apart(tips: np.ndarray, radii: np.ndarray, gap: float = TIP_GAP) -> bool:
    """Whether every two fingertip spheres (centres ``tips`` (F, 3), ``radii`` (F,)) keep ``gap`` (m) apart."""
    gaps = np.linalg.norm(tips[:, None] - tips[None], axis=-1) - (radii[:, None] + radii[None])
    return bool(gaps[np.triu_indices(len(tips), 1)].min() >= gap) if len(tips) > 1 else True


def _wrenches(points, normals, friction: float, edges: int, torque_scale: float) -> np.ndarray:
    """Unit-normal-force wrenches of the linearised friction cones' edges, (F * edges, 6)."""
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    t1 = np.cross(n, [1.0, 0.0, 0.0])
    parallel = np.linalg.norm(t1, axis=1) < 1e-6  # a normal along x: take the tangent from y instead
    t1[parallel] = np.cross(n[parallel], [0.0, 1.0, 0.0])
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    phi = [2 * math.pi * k / edges for k in range(edges)]
    cos, sin = np.array([math.cos(a) for a in phi]), np.array([math.sin(a) for a in phi])
    f = n[:, None] + friction * (cos[None, :, None] * t1[:, None] + sin[None, :, None] * t2[:, None])  # (F, E, 3)
    torque = np.cross(points[:, None], f) / torque_scale
    return np.concatenate([f, torque], axis=2).reshape(-1, 6)


def grasp_quality(
    points: ArrayLike,
    normals: ArrayLike,
    centre: ArrayLike | None = None,
    friction: float = 0.8,
    edges: int = 8,
    torque_scale: float | None = None,
) -> float:
    """The Ferrari-Canny epsilon (L1 metric) of point contacts with friction: the radius of the largest
    ball about the origin inside the convex hull of the contact wrenches; > 0 exactly for force closure.

    ``points`` (F, 3) and inward ``normals`` (F, 3) in any frame, ``centre`` the centre of mass (origin by
    default), ``friction`` the Coulomb coefficient, ``edges`` the sides of each linearised cone. Torques are
    divided by ``torque_scale`` (m; default the largest contact distance from the centre) so epsilon is
    unitless. A degenerate hull (coplanar wrenches) has epsilon 0.
    """
    pts = np.asarray(points, dtype=float)
    nrm = np.asarray(normals, dtype=float)
    if pts.shape != nrm.shape or pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points and normals must both be (F, 3), got {pts.shape} and {nrm.shape}")
    if not (np.isfinite(friction) and friction >= 0):
        raise ValueError(f"friction must be a non-negative coefficient, got {friction!r}")
    rel = pts - (np.zeros(3) if centre is None else np.asarray(centre, dtype=float))
    scale = float(torque_scale) if torque_scale else float(np.linalg.norm(rel, axis=1).max())
    w = _wrenches(rel, nrm, friction, edges, max(scale, 1e-9))
    try:
        hull = ConvexHull(w)
    except (QhullError, ValueError):
        return 0.0
    # Facet equations a.x + b <= 0 inside, |a| = 1: the origin's distance to a facet is -b.
    return float(max(0.0, (-hull.equations[:, -1]).min()))


def force_closure(
    points: ArrayLike, normals: ArrayLike, centre: ArrayLike | None = None, friction: float = 0.8, edges: int = 8
) -> bool:
    """Whether the contacts hold the object against any wrench (epsilon above ``CLOSURE_EPSILON``)."""
    return grasp_quality(points, normals, centre, friction, edges) > CLOSURE_EPSILON


#: Angle patterns (deg, palm axes: the thumb at -90) for a thumb opposing four fingers, tried in turn by
#: :func:`spread_candidates`: the thumb's angle and the middle and ring fingers'; the index's and the little
#: finger's angles are solved for so that the barycentre lies on the approach axis.
SPREAD_PATTERNS = tuple((-90.0, a, 180.0 - a) for a in (40.0, 45.0, 50.0, 54.0, 60.0, 65.0, 70.0))

#: A wider search, every 4 deg from 36 to 72 deg, for objects whose flat faces leave a spread few sets
#: clear of the phalanges (boxes: see :class:`fm2gym.objects.BoxKind`).
WIDE_SPREAD_PATTERNS = tuple((-90.0, a, 180.0 - a) for a in np.arange(36.0, 72.01, 4.0))


def spread_candidates(
    surface: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
    reach: Callable[[int, np.ndarray], np.ndarray],
    radii: ArrayLike,
    heights: ArrayLike,
    spans: ArrayLike,
    patterns: Iterable[tuple[float, float, float]] = SPREAD_PATTERNS,
    per_pattern: int = 3,
) -> Iterator[Contacts]:
    """Contact sets for a thumb opposing any number of fingers, found through the hand's reach.

    One finger per contact, ordered as the hand's (thumb first; the index at the +x side and the last
    finger at the -x side), each at an angle about the approach axis and a height ``dz`` along it (palm
    axes, about the object's centre). ``surface(theta, dz)`` gives the contact points and inward normals
    (N, 3 each) at angles (rad) and heights (m); ``reach(f, tips)`` whether finger ``f`` reaches fingertip
    centres ``tips`` (N, 3; palm frame); ``radii`` (F,) the fingertip radii. For each angle pattern (see
    :data:`SPREAD_PATTERNS`; the fingers between the index and the last spread evenly between the two
    angles it gives) and each palm stand-off in ``heights`` (m), every finger's reachable heights among
    ``spans`` (m, the allowed ``dz``) are found, and one height per finger chosen, as close to a common
    value as their ranges allow and with a mean of 0, so that the barycentre lies at the centre: the
    contacts stagger with the fingers' lengths (a shorter finger's nearer the palm). Yields up to
    ``per_pattern`` sets per pattern, the least staggered first.
    """
    from scipy.optimize import least_squares

    radii = np.asarray(radii, dtype=float)
    n = len(radii)
    if n < 3:
        return
    heights = np.asarray(heights, dtype=float)
    spans = np.asarray(spans, dtype=float)

    def balanced(
        theta: np.ndarray, dz: np.ndarray
    ) -> tuple[np.ndarray, float]:  # the index's and the last finger's angles that centre the barycentre
        def residual(v: np.ndarray) -> np.ndarray:
            t = theta.copy()
            t[1], t[-1] = v
            return surface(t, dz)[0][:, :2].sum(axis=0)

        sol = least_squares(residual, [theta[1], theta[-1]], xtol=1e-15, ftol=1e-15, gtol=1e-15)
        t = theta.copy()
        t[1], t[-1] = sol.x
        return t, float(np.abs(residual(sol.x)).max())

    def tips_at(
        theta: np.ndarray, dz: np.ndarray, h: ArrayLike, r: ArrayLike
    ) -> np.ndarray:  # fingertip centres (radii r; palm frame) for contacts at (theta, dz), stand-off h
        pts, nrm = surface(theta, dz)
        return pts - np.asarray(r, dtype=float).reshape(-1, 1) * nrm + np.outer(h, (0.0, 0.0, 1.0))

    for pattern in patterns:
        thumb, second, last_inner = np.radians(pattern)
        inner = np.linspace(second, last_inner, n - 3) if n > 3 else np.empty(0)
        step = 2 * math.pi / n
        theta, err = balanced(np.concatenate([[thumb, thumb + step], inner, [thumb - step]]), np.zeros(n))
        if err > 1e-9:
            continue
        # Which heights each finger reaches from each stand-off: (F, H, D), one call per finger.
        table = []
        for f in range(n):
            tips = tips_at(np.full(len(spans), theta[f]), spans, np.zeros(len(spans)), np.full(len(spans), radii[f]))
            grid = tips[None] + heights[:, None, None] * np.array([0.0, 0.0, 1.0])
            table.append(reach(f, grid.reshape(-1, 3)).reshape(len(heights), len(spans)))
        table = np.stack(table)
        options = []
        for k, h in enumerate(heights):
            choice = _staggered_heights(table[:, k], spans)
            if choice is not None:
                options.append((float(np.ptp(choice)), float(h), choice))
        found = 0
        for spread, h, choice in sorted(options, key=lambda o: (o[0], o[1])):
            th, err = balanced(theta, choice)
            tips = tips_at(th, choice, np.full(n, h), radii)
            if err > 1e-9 or not all(reach(f, tips[f : f + 1])[0] for f in range(n)):
                continue
            if not fingertips_apart(tips, radii):
                continue
            pts, nrm = surface(th, choice)
            label = f"spread {pattern[1]:.0f}/{pattern[2]:.0f}deg h={h:.3f} stagger={spread:.4f}"
            yield Contacts(pts, nrm, label, ranked=False)
            found += 1
            if found == per_pattern:
                break


def _staggered_heights(ok: np.ndarray, spans: np.ndarray):
    """One contact height per finger from ``spans`` (D,) where ``ok`` (F, D) says it reaches, their mean
    exactly 0 and as close to a common value as the reachable heights allow; None where there is none."""
    if not ok.any(axis=1).all():
        return None
    lo = np.array([spans[o].min() for o in ok])
    hi = np.array([spans[o].max() for o in ok])
    if lo.sum() > 0 or hi.sum() < 0:
        return None
    a, b = float(lo.min()), float(hi.max())
    for _ in range(50):  # the common value c each finger comes as close to as its range allows: mean 0
        c = 0.5 * (a + b)
        if np.clip(c, lo, hi).sum() > 0:
            b = c
        else:
            a = c
    choice = np.clip(0.5 * (a + b), lo, hi)
    choice -= choice.mean()
    # Each chosen height near one the finger reaches (its reachable heights need not form one interval).
    step = float(spans[1] - spans[0]) if len(spans) > 1 else 0.0
    for f, o in enumerate(ok):
        if np.min(np.abs(spans[o] - choice[f])) > step:
            return None
    return choice
