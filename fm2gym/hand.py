"""The hand as a leader-follower formation: its geometry (m), forward and inverse kinematics (rad).

The paper's hand (its Fig. 4) is a Gifu-Hand-III-like kinematic chain treated as a robot formation: the
leader sits at the palm centre, the followers at every finger joint and fingertip. One :class:`HandSpec`
describes it and drives the planner (FK, IK, and the finger workspaces of :mod:`fm2gym.workspace`) and the
physics (the URDF of :mod:`fm2gym.urdf`). :data:`HANDS` names the stock hands; any other spec works too.
Why the stock hands are as they are: ``docs/hand-notes.md``.

Frames and angles
-----------------
The palm frame has its origin at the palm centre and its z axis along the palm normal, the approach
direction: the fingers extend along +z. Each finger has a base point on the palm and a *closing direction*
``c``, a unit vector in the palm plane pointing toward the hand's grasp axis. With ``y = z x c`` it defines
the finger's base frame ``(c, y, z)``. The paper's three angles per finger, in radians:

- ``gamma`` (abduction): rotation of the finger's plane about ``c``; it tilts the finger sideways.
- ``beta`` (flexion of the proximal phalanx against the palm): the proximal phalanx's elevation above the
  palm plane, from ``c`` toward the normal: ``beta = pi/2`` stands it straight up along the normal.
- ``alpha`` (flexion of the middle joint): the intermediate phalanx bends by ``alpha`` toward ``c``; the
  distal joint is coupled to it, bending by ``coupling * alpha`` (the Gifu hand's linked 3rd and 4th joints).

So the paper's open configuration (alpha = 0, beta = 90 deg, gamma = +-10 deg) is the fingers straight and
parallel to the palm normal, slightly spread: the convention is the paper's own, with no mapping.
The elevation of the phalanges is ``beta``, ``beta - alpha`` and ``beta - (1 + coupling) * alpha``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import ArrayLike

__all__ = ["HANDS", "FingerSpec", "HandSpec", "IKResult", "resolve_hand", "rotation_matrix"]

DEG = math.pi / 180


def rotation_matrix(rotation: ArrayLike | None) -> np.ndarray:
    """A 3x3 rotation matrix from None (identity), a matrix, or a unit quaternion (x, y, z, w)."""
    if rotation is None:
        return np.eye(3)
    rot = np.asarray(rotation, dtype=float)
    if rot.shape == (4,):
        x, y, z, w = rot / np.linalg.norm(rot)
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
    if rot.shape == (3, 3):
        return rot
    raise ValueError(f"palm rotation must be None, a 3x3 matrix or a quaternion (x, y, z, w), got {rotation!r}")


@dataclass(frozen=True)
class FingerSpec:
    """One finger: base point (m, palm frame), closing direction, phalanx lengths (m), limits (rad).

    ``limits`` holds ``(min, max)`` for gamma, beta and alpha in that order; ``open`` is the finger's open
    configuration (gamma, beta, alpha) that the approach phase opens toward.
    """

    name: str
    base: tuple[float, float, float]
    closing: tuple[float, float, float]
    lengths: tuple[float, float, float]
    limits: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    open: tuple[float, float, float]
    coupling: float = 1.0
    radius: float = 0.008

    def __post_init__(self):
        if len(self.lengths) != 3 or not all(np.isfinite(v) and v > 0 for v in self.lengths):
            raise ValueError(f"finger {self.name!r}: lengths must be 3 positive values (m), got {self.lengths!r}")
        if len(self.limits) != 3:
            raise ValueError(f"finger {self.name!r}: limits must be 3 (min, max) pairs, got {self.limits!r}")
        for label, (lo, hi) in zip(("gamma", "beta", "alpha"), self.limits, strict=True):
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise ValueError(f"finger {self.name!r}: {label} limits must satisfy min < max, got ({lo}, {hi})")
        if not (np.isfinite(self.coupling) and 0 <= self.coupling <= 2):
            raise ValueError(f"finger {self.name!r}: coupling must be in [0, 2], got {self.coupling!r}")
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"finger {self.name!r}: radius must be positive (m), got {self.radius!r}")
        c = np.asarray(self.closing, dtype=float)
        if c.shape != (3,) or abs(np.linalg.norm(c) - 1) > 1e-9 or abs(c[2]) > 1e-9:
            raise ValueError(
                f"finger {self.name!r}: closing must be a unit vector in the palm plane (z = 0), got {self.closing!r}"
            )
        if np.shape(self.base) != (3,) or not np.all(np.isfinite(self.base)):
            raise ValueError(f"finger {self.name!r}: base must be 3 finite coordinates (m), got {self.base!r}")
        for label, v, (lo, hi) in zip(("gamma", "beta", "alpha"), self.open, self.limits, strict=True):
            if not lo <= v <= hi:
                raise ValueError(f"finger {self.name!r}: open {label} {v} is outside its limits ({lo}, {hi})")

    @property
    def frame(self) -> np.ndarray:
        """The finger's base frame as columns ``(c, y, z)`` in the palm frame (read-only, made once)."""
        frame = self.__dict__.get("_frame")
        if frame is None:
            c = np.asarray(self.closing, dtype=float)
            z = np.array([0.0, 0.0, 1.0])
            frame = np.stack([c, np.cross(z, c), z], axis=1)
            frame.flags.writeable = False
            object.__setattr__(self, "_frame", frame)  # a cache, not a field: equality and hash ignore it
        return frame

    @property
    def reach(self) -> float:
        """The longest base-to-fingertip distance (m): all phalanges in line."""
        return float(sum(self.lengths))

    def lower(self) -> np.ndarray:
        return np.array([lim[0] for lim in self.limits])

    def upper(self) -> np.ndarray:
        return np.array([lim[1] for lim in self.limits])


def _finger(name, base, closing_angle, lengths, gamma, open_gamma, radius):
    c = (math.cos(closing_angle), math.sin(closing_angle), 0.0)
    c = tuple(0.0 if abs(v) < 1e-15 else v for v in c)
    return FingerSpec(
        name=name,
        base=base,
        closing=c,
        lengths=lengths,
        limits=((-gamma, gamma), (0.0, 90 * DEG), (0.0, 90 * DEG)),
        open=(open_gamma, 90 * DEG, 0.0),
        radius=radius,
    )


@dataclass(frozen=True)
class HandSpec:
    """The whole hand: fingers and the palm, a box with ``palm_half_extents`` (m) whose top face is z = 0.

    ``palm_mass`` and ``link_density`` (kg, kg/m^3) give the URDF's masses. ``link_hulls`` says how the
    physics (:mod:`fm2gym.sim`) simulates the phalanges: as PyBullet loads a URDF's cylinders by default,
    convex hulls with Bullet's collision margin around them, about 1 mm (True), or as exact cylinders
    (False); either way the links have the inertia Bullet gives the hulls, to which the joints' gains are
    tuned. The three-finger hand has hulls, the five-finger hand exact cylinders (why: ``docs/hand-notes.md``).
    ``name`` names the URDF's robot; the spec's content, name included, keys its workspaces and URDF files.
    """

    fingers: tuple[FingerSpec, ...]
    palm_half_extents: tuple[float, float, float] = (0.045, 0.05, 0.01)
    palm_mass: float = 0.4
    link_density: float = 1100.0
    name: str = "hand"
    link_hulls: bool = True

    def __post_init__(self):
        if len(self.fingers) < 1:
            raise ValueError("a hand needs at least one finger")
        names = [f.name for f in self.fingers]
        if len(set(names)) != len(names):
            raise ValueError(f"finger names must be unique, got {names}")
        if len(self.palm_half_extents) != 3 or not all(v > 0 for v in self.palm_half_extents):
            raise ValueError(f"palm_half_extents must be 3 positive values (m), got {self.palm_half_extents!r}")
        if not (self.palm_mass > 0 and self.link_density > 0):
            raise ValueError(f"palm_mass and link_density must be positive, got {self.palm_mass}, {self.link_density}")
        if not isinstance(self.link_hulls, bool):
            raise ValueError(f"link_hulls must be True or False, got {self.link_hulls!r}")

    @classmethod
    def three_finger(cls) -> HandSpec:
        """The default hand: a thumb opposing two fingers, approximately human-sized like Gifu Hand III.

        Gifu Hand III's exact link table is not public; the numbers are a human hand's, rounded: phalanges
        of 45/25/20 mm (fingers) and 40/30/25 mm (thumb), 8 and 9 mm link radii, a 90 x 100 mm palm.

        Joint limits are the paper's open configuration, which it imposes "by software ... which imitate the
        mechanical limits of the system" (section III-B): alpha in [0, 90 deg] (open at alpha_max = 0),
        beta in [0, 90 deg] (open at beta_max = 90 deg: no hyperextension) and gamma in [-10, 10 deg]
        (open at gamma_max = +-10 deg); coupling 1 (distal = alpha, the paper's linked 3rd and 4th joints).

        Bases (m, palm frame): the thumb's at (0, -0.05, -0.01), 10 mm behind the palm face, so that the
        longer thumb's straight tip is level with the fingers' curled tips (as Gifu Hand III's thumb base is
        mounted below the fingers'); the fingers' at (+-0.03, 0.04, 0), 60 mm apart, so that their links pass
        outside a 35 mm box's faces. The straight open fingers frame a 90 mm aperture. Why these placements:
        ``docs/hand-notes.md``.
        """
        fingers = (
            _finger("thumb", (0.0, -0.05, -0.01), math.pi / 2, (0.040, 0.030, 0.025), 10 * DEG, 0.0, 0.009),
            _finger("index", (0.03, 0.04, 0.0), -math.pi / 2, (0.045, 0.025, 0.020), 10 * DEG, 10 * DEG, 0.008),
            _finger("middle", (-0.03, 0.04, 0.0), -math.pi / 2, (0.045, 0.025, 0.020), 10 * DEG, -10 * DEG, 0.008),
        )
        return cls(fingers=fingers, name="three_finger_hand")

    @classmethod
    def five_finger(cls) -> HandSpec:
        """The paper's future work: a thumb opposing four fingers on a wider palm (same phalanx sizes).

        The four fingers are identical, as Gifu Hand III's are (why not human-like: ``docs/hand-notes.md``);
        their bases are 22 mm apart on a 100 x 110 mm palm, their open abductions spread from +10 to -10 deg.
        """
        fingers = [_finger("thumb", (0.0, -0.045, -0.01), math.pi / 2, (0.040, 0.030, 0.025), 10 * DEG, 0.0, 0.009)]
        for i, (name, x) in enumerate((("index", 0.033), ("middle", 0.011), ("ring", -0.011), ("little", -0.033))):
            spread = (10 - 20 * i / 3) * DEG
            lengths = (0.045, 0.025, 0.020)
            fingers.append(_finger(name, (x, 0.045, 0.0), -math.pi / 2, lengths, 10 * DEG, spread, 0.008))
        return cls(
            fingers=tuple(fingers), palm_half_extents=(0.05, 0.055, 0.01), name="five_finger_hand", link_hulls=False
        )

    # --- identity ----------------------------------------------------------------------------------
    @property
    def n_fingers(self) -> int:
        return len(self.fingers)

    def key(self) -> str:
        """A short hash of the spec, used to cache workspaces on disk (how the physics simulates the links,
        ``link_hulls``, leaves the kinematics and so the key as they are)."""
        fields = {k: v for k, v in asdict(self).items() if k != "link_hulls"}
        return hashlib.sha1(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:16]

    def finger_index(self, finger: int | str) -> int:
        if isinstance(finger, str):
            names = [f.name for f in self.fingers]
            if finger not in names:
                raise ValueError(f"unknown finger {finger!r}; this hand has {names}")
            return names.index(finger)
        if not 0 <= int(finger) < self.n_fingers:
            raise ValueError(f"finger index must be in [0, {self.n_fingers}), got {finger!r}")
        return int(finger)

    def open_angles(self) -> np.ndarray:
        """The open configuration, shape (n_fingers, 3) of (gamma, beta, alpha) in radians."""
        return np.array([f.open for f in self.fingers])

    def lower(self) -> np.ndarray:
        return np.array([f.lower() for f in self.fingers])

    def upper(self) -> np.ndarray:
        return np.array([f.upper() for f in self.fingers])

    def within_limits(self, angles: ArrayLike, tol: float = 1e-9) -> np.ndarray:
        """Whether each configuration (..., n_fingers, 3) is inside the joint limits."""
        a = np.asarray(angles, dtype=float)
        return np.all((a >= self.lower() - tol) & (a <= self.upper() + tol), axis=(-1, -2))

    def sample_angles(self, rng: np.random.Generator, size: int | tuple[int, ...] = ()) -> np.ndarray:
        """Uniform random configurations within the limits, shape (*size, n_fingers, 3)."""
        size = (size,) if np.isscalar(size) else tuple(size)
        return rng.uniform(self.lower(), self.upper(), size=size + (self.n_fingers, 3))

    # --- forward kinematics ------------------------------------------------------------------------
    def forward(
        self, angles: ArrayLike, palm_position: ArrayLike | None = None, palm_rotation: ArrayLike | None = None
    ) -> Followers:
        """Positions of every follower for configurations ``angles`` (..., n_fingers, 3), in metres.

        ``palm_position`` (3,) and ``palm_rotation`` (None, 3x3 or quaternion xyzw) place the palm frame in
        the world; both default to the identity pose, giving palm-frame coordinates. Vectorised over any
        leading batch shape of ``angles``.
        """
        a = np.asarray(angles, dtype=float)
        if a.shape[-2:] != (self.n_fingers, 3):
            raise ValueError(f"angles must have shape (..., {self.n_fingers}, 3), got {a.shape}")
        gamma, beta, alpha = a[..., 0], a[..., 1], a[..., 2]
        frames = np.stack([f.frame for f in self.fingers])  # (F, 3, 3) columns c, y, z
        lengths = np.array([f.lengths for f in self.fingers])  # (F, 3)
        coupling = np.array([f.coupling for f in self.fingers])
        bases = np.array([f.base for f in self.fingers])
        c, y, z = frames[..., 0], frames[..., 1], frames[..., 2]
        cg, sg = np.cos(gamma)[..., None], np.sin(gamma)[..., None]
        e_n = cg * z - sg * y  # the finger plane's "up" (..., F, 3)
        e_y = cg * y + sg * z  # the flexion axis
        thetas = np.stack([beta, beta - alpha, beta - (1 + coupling) * alpha], axis=-1)  # (..., F, 3)
        dirs = np.cos(thetas)[..., None] * c[:, None, :] + np.sin(thetas)[..., None] * e_n[..., None, :]
        steps = dirs * lengths[..., None]  # (..., F, 3 links, 3)
        points = bases[:, None, :] + np.concatenate(
            [np.zeros(steps.shape[:-2] + (1, 3)), np.cumsum(steps, axis=-2)], axis=-2
        )  # (..., F, 4, 3): base, middle joint, distal joint, fingertip
        th = thetas[..., 2][..., None]
        pad = np.sin(th) * c + (-np.cos(th)) * e_n  # fingertip pad normal, facing the grasp
        tip_frames = np.stack([dirs[..., 2, :], -e_y, pad], axis=-1)  # columns x (distal), y, z (pad)
        rot = rotation_matrix(palm_rotation)
        pos = np.zeros(3) if palm_position is None else np.asarray(palm_position, dtype=float)
        points = points @ rot.T + pos
        tip_frames = rot @ tip_frames
        return Followers(points=points, tip_frames=tip_frames)

    def fingertips(
        self, angles: ArrayLike, palm_position: ArrayLike | None = None, palm_rotation: ArrayLike | None = None
    ) -> np.ndarray:
        """Fingertip positions (..., n_fingers, 3), in metres: :meth:`forward`'s last followers, faster.

        The planar chain as a complex number: ``u + i v = exp(i beta) (L1 + L2 exp(-i alpha) +
        L3 exp(-i (1 + coupling) alpha))``, then ``tip = base + u c + v (cos(gamma) z - sin(gamma) y)``.
        """
        a = np.asarray(angles, dtype=float)
        if a.shape[-2:] != (self.n_fingers, 3):
            raise ValueError(f"angles must have shape (..., {self.n_fingers}, 3), got {a.shape}")
        gamma, beta, alpha = a[..., 0], a[..., 1], a[..., 2]
        lengths = np.array([f.lengths for f in self.fingers])
        coupling = np.array([f.coupling for f in self.fingers])
        tip = np.exp(1j * beta) * (
            lengths[:, 0] + lengths[:, 1] * np.exp(-1j * alpha) + lengths[:, 2] * np.exp(-1j * (1 + coupling) * alpha)
        )
        u, v = tip.real, tip.imag
        frames = np.stack([f.frame for f in self.fingers])
        local = np.stack([u, -v * np.sin(gamma), v * np.cos(gamma)], axis=-1)  # in (c, y, z)
        points = np.einsum("fij,...fj->...fi", frames, local) + np.array([f.base for f in self.fingers])
        if palm_rotation is not None:
            points = points @ rotation_matrix(palm_rotation).T
        if palm_position is not None:
            points = points + np.asarray(palm_position, dtype=float)
        return points

    # --- inverse kinematics ------------------------------------------------------------------------
    def inverse(
        self,
        finger: int | str,
        target: ArrayLike,
        palm_position: ArrayLike | None = None,
        palm_rotation: ArrayLike | None = None,
        tol: float = 1e-6,
        closest: bool = True,
        seed: ArrayLike | None = None,
    ) -> IKResult:
        """Joint angles (gamma, beta, alpha) that put one fingertip at ``target`` (m), within the limits.

        ``target`` is in the world frame given the palm pose (palm frame by default). Analytic: gamma from
        the target's bearing about the closing direction, alpha from the base-to-target distance (a 1-D root
        of the planar chain's length), beta from the bearing in the finger plane. When no solution lies within
        the limits, a bounded least-squares search returns the closest reachable configuration with
        ``reachable=False``; no solver error escapes. ``closest=False`` skips that search (a fast
        reachability test): the result is then the best analytic candidate, or the open configuration.
        ``seed`` (a configuration near the answer, such as the previous step's) replaces that search by damped
        least squares from the seed: fast, and local.
        """
        i = self.finger_index(finger)
        t = np.asarray(target, dtype=float)
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise ValueError(f"target must be 3 finite coordinates (m), got {target!r}")
        rot = rotation_matrix(palm_rotation)
        pos = np.zeros(3) if palm_position is None else np.asarray(palm_position, dtype=float)
        local = rot.T @ (t - pos)
        return _finger_ik(self, i).solve(local, tol, closest, seed)

    def reachable(
        self,
        finger: int | str,
        targets: ArrayLike,
        palm_position: ArrayLike | None = None,
        palm_rotation: ArrayLike | None = None,
        tol: float = 1e-6,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Whether one finger reaches each of ``targets`` (N, 3; m, world frame given the palm pose, palm
        frame by default), with the angles (N, 3; rad) that reach them: :meth:`inverse` with
        ``closest=False`` for many targets at once (the open angles where no analytic candidate exists).
        Returns ``(reachable (N,), angles (N, 3))``."""
        i = self.finger_index(finger)
        t = np.atleast_2d(np.asarray(targets, dtype=float))
        if t.ndim != 2 or t.shape[1] != 3:
            raise ValueError(f"targets must have shape (N, 3) (m), got shape {np.shape(targets)}")
        if not np.all(np.isfinite(t)):
            raise ValueError(f"targets must be finite, got {t[~np.all(np.isfinite(t), axis=1)][:3].tolist()}")
        rot = rotation_matrix(palm_rotation)
        pos = np.zeros(3) if palm_position is None else np.asarray(palm_position, dtype=float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"palm_position must be 3 finite coordinates (m), got {palm_position!r}")
        local = (t - pos) @ rot
        ik = _finger_ik(self, i)
        parts = [ik.solve_many(local[k : k + 4096], tol) for k in range(0, max(len(local), 1), 4096)]  # bounded
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


HANDS: dict[str, Callable[[], HandSpec]] = {"three_finger": HandSpec.three_finger, "five_finger": HandSpec.five_finger}
"""The stock hands by name (the environments' ``hand=`` strings, the command line's ``--hand``): name -> factory."""


def resolve_hand(hand: str | HandSpec) -> HandSpec:
    """The spec of ``hand``: a name of :data:`HANDS`, or a :class:`HandSpec` as it is."""
    if isinstance(hand, HandSpec):
        return hand
    if isinstance(hand, str) and hand in HANDS:
        return HANDS[hand]()
    raise ValueError(f"hand must be one of {tuple(HANDS)} or a fm2gym.hand.HandSpec, got {hand!r}")


@dataclass(frozen=True)
class Followers:
    """Forward kinematics: ``points`` (..., F, 4, 3) are each finger's base, middle joint, distal joint and
    fingertip; ``tip_frames`` (..., F, 3, 3) have columns along the distal phalanx, the flexion axis and the
    fingertip pad's normal (facing the grasp)."""

    points: np.ndarray
    tip_frames: np.ndarray

    @property
    def fingertips(self) -> np.ndarray:
        return self.points[..., -1, :]


@dataclass(frozen=True)
class IKResult:
    """An IK solution: ``angles`` (gamma, beta, alpha) in rad, ``residual`` (m) to the target, ``reachable``."""

    angles: np.ndarray
    residual: float
    reachable: bool


class _FingerIK:
    """Analytic IK of one finger, with the planar chain length tabulated against alpha once."""

    def __init__(self, spec: HandSpec, index: int):
        f = spec.fingers[index]
        self.spec, self.index, self.finger = spec, index, f
        self.L1, self.L2, self.L3 = f.lengths
        self.k = f.coupling
        self.base = np.asarray(f.base, dtype=float)
        self.frame = f.frame
        self.lo, self.hi = f.lower(), f.upper()
        self.alphas = np.linspace(self.lo[2], self.hi[2], 257)
        self.rho = np.abs(self._chain(self.alphas))

    def _chain(self, alpha):
        """The planar chain at beta = 0 as a complex number (u + i v)."""
        return self.L1 + self.L2 * np.exp(-1j * alpha) + self.L3 * np.exp(-1j * (1 + self.k) * alpha)

    def _chain_scalar(self, alpha: float) -> tuple[complex, complex]:
        e1 = complex(math.cos(alpha), -math.sin(alpha))
        ek = complex(math.cos((1 + self.k) * alpha), -math.sin((1 + self.k) * alpha))
        value = self.L1 + self.L2 * e1 + self.L3 * ek
        deriv = -1j * self.L2 * e1 - 1j * (1 + self.k) * self.L3 * ek
        return value, deriv

    def _alpha_roots(self, rho: float) -> list[float]:
        diff = self.rho - rho
        idx = np.nonzero(np.signbit(diff[:-1]) != np.signbit(diff[1:]))[0]
        roots = []
        for j in idx:
            a0, a1 = self.alphas[j], self.alphas[j + 1]
            d0, d1 = diff[j], diff[j + 1]
            a = a0 + (a1 - a0) * d0 / (d0 - d1) if d0 != d1 else a0
            for _ in range(4):  # Newton on |C(a)| = rho
                val, der = self._chain_scalar(a)
                mag = abs(val)
                slope = (val.real * der.real + val.imag * der.imag) / mag
                if slope == 0:
                    break
                a = min(max(a - (mag - rho) / slope, a0), a1)
            roots.append(a)
        if abs(diff[-1]) < 1e-12:
            roots.append(self.alphas[-1])
        return roots

    def _fk(self, q) -> np.ndarray:
        """Fingertip position (palm frame) of configuration q = (gamma, beta, alpha); scalar maths, fast."""
        gamma, beta, alpha = (float(v) for v in q)
        val, _ = self._chain_scalar(alpha)
        tip = complex(math.cos(beta), math.sin(beta)) * val
        u, v = tip.real, tip.imag
        return self.base + self.frame @ np.array([u, -v * math.sin(gamma), v * math.cos(gamma)])

    def solve(self, local: np.ndarray, tol: float, closest: bool = True, seed=None) -> IKResult:
        d = self.frame.T @ (local - self.base)  # components along c, y, z
        u, dy, dz = float(d[0]), float(d[1]), float(d[2])
        r = math.hypot(dy, dz)
        best = None
        for gamma, v in ((math.atan2(-dy, dz), r), (math.atan2(dy, -dz), -r)):
            if not self.lo[0] - 1e-12 <= gamma <= self.hi[0] + 1e-12:
                continue
            bearing = math.atan2(v, u)
            for alpha in self._alpha_roots(math.hypot(u, v)):
                val, _ = self._chain_scalar(alpha)
                beta = math.remainder(bearing - math.atan2(val.imag, val.real), 2 * math.pi)
                if self.lo[1] - 1e-12 <= beta <= self.hi[1] + 1e-12:
                    q = np.clip([gamma, beta, alpha], self.lo, self.hi)
                    res = float(np.linalg.norm(self._fk(q) - local))
                    if best is None or res < best.residual:
                        best = IKResult(q, res, res <= tol)
        if best is not None and best.reachable:
            return best
        if seed is not None:
            tracked = self.track(local, seed, tol)
            return tracked if best is None or tracked.residual < best.residual else best
        if not closest:
            if best is None:
                q = np.asarray(self.finger.open, dtype=float)
                best = IKResult(q, float(np.linalg.norm(self._fk(q) - local)), False)
            return best
        return self._closest(local, tol, best)

    def solve_many(self, local: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`solve` with ``closest=False`` for many palm-frame points (N, 3) at once: whether each is
        reachable (N,) and the angles (N, 3; rad) of its best analytic candidate (the open angles where there
        is none). The same candidates in the same order as one call per point, in arrays; the arithmetic is
        numpy's, so where the chain's length is flat in alpha (alpha at its lower limit) the angles may differ
        from :meth:`solve`'s by more than round-off, both reaching the point. Memory grows as N times 257."""
        local = np.atleast_2d(np.asarray(local, dtype=float))
        n = len(local)
        d = (local - self.base) @ self.frame  # components along c, y, z
        u, dy, dz = d[:, 0], d[:, 1], d[:, 2]
        r = np.hypot(dy, dz)
        rho = np.hypot(u, r)
        # The alpha roots of |C(alpha)| = rho: one per sign change of the table, refined by Newton. A point
        # whose rho lies outside the table's range (by more than the end test's 1e-12) has none: it skips the table.
        near = np.nonzero((rho >= self.rho.min() - 1e-9) & (rho <= self.rho.max() + 1e-9))[0]
        if not len(near):  # no point within reach: none reachable, the open angles
            return np.zeros(n, dtype=bool), np.tile(np.asarray(self.finger.open, dtype=float), (n, 1))
        diff = self.rho[None, :] - rho[near, None]
        point, j = np.nonzero(np.signbit(diff[:, :-1]) != np.signbit(diff[:, 1:]))
        a0, a1 = self.alphas[j], self.alphas[j + 1]
        d0, d1 = diff[point, j], diff[point, j + 1]
        point = near[point]
        same = d0 == d1
        a = np.where(same, a0, a0 + (a1 - a0) * d0 / np.where(same, 1.0, d0 - d1))
        active = np.ones(len(a), dtype=bool)
        target = rho[point]
        for _ in range(4):
            val, der = self._chain_many(a)
            mag = np.abs(val)
            slope = (val.real * der.real + val.imag * der.imag) / mag
            active &= slope != 0
            step = (mag - target) / np.where(active, slope, 1.0)
            a = np.where(active, np.minimum(np.maximum(a - step, a0), a1), a)
        end = near[np.abs(diff[:, -1]) < 1e-12]
        point = np.concatenate([point, end])
        a = np.concatenate([a, np.full(len(end), self.alphas[-1])])
        rank = np.concatenate([j, np.full(len(end), len(self.alphas))])  # a point's roots in the scalar order
        # Each root on both gamma branches, the first branch's candidates before the second's.
        cand_point = np.concatenate([point, point])
        alpha = np.concatenate([a, a])
        branch = np.repeat([0, 1], len(point))
        order = branch * (len(self.alphas) + 1) + np.concatenate([rank, rank])
        sign = np.where(branch == 0, 1.0, -1.0)
        gamma = np.arctan2(-sign * dy[cand_point], sign * dz[cand_point])
        v = sign * r[cand_point]
        bearing = np.arctan2(v, u[cand_point])
        val, _ = self._chain_many(alpha)
        x = bearing - np.arctan2(val.imag, val.real)
        beta = x - 2 * np.pi * np.round(x / (2 * np.pi))
        ok = (self.lo[0] - 1e-12 <= gamma) & (gamma <= self.hi[0] + 1e-12)
        ok &= (self.lo[1] - 1e-12 <= beta) & (beta <= self.hi[1] + 1e-12)
        q = np.clip(np.stack([gamma, beta, alpha], axis=1), self.lo, self.hi)
        res = np.where(ok, np.linalg.norm(self._fk_many(q) - local[cand_point], axis=1), np.inf)
        angles = np.tile(np.asarray(self.finger.open, dtype=float), (n, 1))
        reachable = np.zeros(n, dtype=bool)
        pick = np.lexsort((order, res, cand_point))  # per point: the least residual, the first on a tie
        first = pick[np.r_[True, cand_point[pick][1:] != cand_point[pick][:-1]]] if len(pick) else pick
        first = first[np.isfinite(res[first])]
        angles[cand_point[first]] = q[first]
        reachable[cand_point[first]] = res[first] <= tol
        return reachable, angles

    def _chain_many(self, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_chain_scalar` for an array of alphas."""
        e1 = np.cos(alpha) - 1j * np.sin(alpha)
        ek = np.cos((1 + self.k) * alpha) - 1j * np.sin((1 + self.k) * alpha)
        value = self.L1 + self.L2 * e1 + self.L3 * ek
        deriv = -1j * self.L2 * e1 - 1j * (1 + self.k) * self.L3 * ek
        return value, deriv

    def _fk_many(self, q: np.ndarray) -> np.ndarray:
        """:meth:`_fk` for configurations (N, 3)."""
        val, _ = self._chain_many(q[:, 2])
        tip = (np.cos(q[:, 1]) + 1j * np.sin(q[:, 1])) * val
        u, v = tip.real, tip.imag
        local = np.stack([u, -v * np.sin(q[:, 0]), v * np.cos(q[:, 0])], axis=1)
        return self.base + local @ self.frame.T

    def _closest(self, local: np.ndarray, tol: float, best: IKResult | None) -> IKResult:
        """Bounded least squares from a few starts: the closest configuration within the limits."""
        from scipy.optimize import least_squares

        starts = [np.asarray(self.finger.open), 0.5 * (self.lo + self.hi), self.lo + 0.25 * (self.hi - self.lo)]
        if best is not None:
            starts.insert(0, best.angles)
        for q0 in starts:
            try:
                sol = least_squares(
                    lambda q: self._fk(q) - local, np.clip(q0, self.lo, self.hi), bounds=(self.lo, self.hi)
                )
            except (ValueError, np.linalg.LinAlgError):
                continue
            q = np.clip(sol.x, self.lo, self.hi)
            res = float(np.linalg.norm(self._fk(q) - local))
            if best is None or res < best.residual:
                best = IKResult(q, res, res <= tol)
        return best

    def track(self, local: np.ndarray, seed: np.ndarray, tol: float) -> IKResult:
        """Damped least squares projected on the limits from ``seed``: a fast local closest configuration,
        for following a path step by step (a fraction of a millisecond where :meth:`_closest` takes tens)."""
        q = np.clip(np.asarray(seed, dtype=float), self.lo, self.hi)
        r = self._fk(q) - local
        for _ in range(30):
            jac = np.empty((3, 3))
            for k in range(3):
                dq = q.copy()
                dq[k] += 1e-6
                jac[:, k] = (self._fk(dq) - local - r) / 1e-6
            try:
                step = np.linalg.solve(jac.T @ jac + 1e-6 * np.eye(3), -jac.T @ r)
            except np.linalg.LinAlgError:
                break
            q_new = np.clip(q + step, self.lo, self.hi)
            r_new = self._fk(q_new) - local
            if np.linalg.norm(r_new) >= np.linalg.norm(r) - 1e-12:
                break
            q, r = q_new, r_new
        res = float(np.linalg.norm(r))
        return IKResult(q, res, res <= tol)


_finger_ik = functools.lru_cache(maxsize=64)(_FingerIK)
