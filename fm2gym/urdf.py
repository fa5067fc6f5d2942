"""The hand's URDF, generated from a :class:`~fm2gym.hand.HandSpec` so that physics and planning share one
description (lengths in metres, angles in radians, masses in kilograms).

:func:`urdf_path` is the file the physics loads: for a stock hand (:data:`fm2gym.hand.HANDS`, equal by
content) the committed ``fm2gym/assets/<spec.name>.urdf`` that ``scripts/make_urdf.py`` writes (a test fails
when it differs from what the spec generates); for any other spec the generated text, written once into
the cache directory (:func:`fm2gym.workspace.cache_dir`) under a name keyed by the text's hash.

Structure: the root link ``palm`` (a box whose top face is the palm plane z = 0; its frame, and its inertial
frame, at the palm centre, so the pose PyBullet reports for the base is the palm frame). Per finger, four
revolute joints and a fixed one: ``<f>_gamma`` (axis ``c``), ``<f>_beta`` (axis ``-y``), ``<f>_alpha`` and
``<f>_distal`` (axis ``+y`` of the phalanx frames) and ``<f>_tip``, whose child link ``<f>_tip`` has the
fingertip frame of :meth:`HandSpec.forward` (x along the distal phalanx, z the pad normal).

Coupling: PyBullet ignores URDF ``<mimic>``, so none is written; the physics commands the distal joint to
``coupling * alpha`` at every control step (position control of both joints), and kinematic resets set it
the same way.
"""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from fm2gym.hand import HANDS, HandSpec
from fm2gym.workspace import cache_dir

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

__all__ = ["hand_urdf", "joint_names", "asset_path", "urdf_path", "stock_name", "DISTAL_COLLISION_RADIUS"]

DISTAL_COLLISION_RADIUS = 0.8  # the distal phalanx's collision radius, in fingertip radii


def joint_names(spec: HandSpec) -> list[list[str]]:
    """Per finger, its four revolute joints' names: gamma, beta, alpha, distal."""
    return [[f"{f.name}_{j}" for j in ("gamma", "beta", "alpha", "distal")] for f in spec.fingers]


def _v(values) -> str:
    return " ".join(f"{0.0 if abs(v) < 1e-12 else v:.9g}" for v in values)


def _inertial(mass: float, inertia, xyz=(0, 0, 0), rpy=(0, 0, 0)) -> str:
    ixx, iyy, izz = inertia
    return (
        f'    <inertial>\n      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n      <mass value="{mass:.9g}"/>\n'
        f'      <inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/>\n'
        "    </inertial>\n"
    )


def _shape(kind: str, geometry: str, xyz=(0, 0, 0), rpy=(0, 0, 0), material: str | None = None) -> str:
    mat = f'\n      <material name="{material}"/>' if material else ""
    return (
        f'    <{kind}>\n      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n      <geometry>{geometry}</geometry>'
        f"{mat}\n    </{kind}>\n"
    )


def _phalanx(name: str, length: float, radius: float, density: float, distal: bool = False) -> str:
    mass = density * math.pi * radius**2 * length
    axial = 0.5 * mass * radius**2
    transverse = mass * (3 * radius**2 + length**2) / 12
    along_x = (0, math.pi / 2, 0)  # a cylinder's axis is its z; this lays it along the link's x
    geom = f'<cylinder radius="{radius:.9g}" length="{length:.9g}"/>'
    # The distal phalanx's collision stops a fingertip radius short of the tip, and is a little thinner, so
    # that a touch near the fingertip registers on the fingertip sphere alone (a precision grasp's contact).
    c_len, c_rad = (length - radius, DISTAL_COLLISION_RADIUS * radius) if distal else (length, radius)
    c_geom = f'<cylinder radius="{c_rad:.9g}" length="{c_len:.9g}"/>'
    return (
        f'  <link name="{name}">\n'
        + _inertial(mass, (transverse, transverse, axial), (length / 2, 0, 0), along_x)
        + _shape("visual", geom, (length / 2, 0, 0), along_x, "finger")
        + _shape("collision", c_geom, (c_len / 2, 0, 0), along_x)
        + "  </link>\n"
    )


def _joint(name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=None, limits=None) -> str:
    out = f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    out += f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n'
    if axis is not None:
        out += f'    <axis xyz="{_v(axis)}"/>\n'
    if limits is not None:
        out += f'    <limit lower="{limits[0]:.9g}" upper="{limits[1]:.9g}" effort="2.0" velocity="3.0"/>\n'
        out += '    <dynamics damping="0.01" friction="0.0"/>\n'
    return out + "  </joint>\n"


def hand_urdf(spec: HandSpec) -> str:
    """The URDF text of the hand (deterministic, so a committed copy can be compared byte for byte)."""
    hx, hy, hz = spec.palm_half_extents
    m = spec.palm_mass
    palm_inertia = (m * (hy**2 + hz**2) / 3, m * (hx**2 + hz**2) / 3, m * (hx**2 + hy**2) / 3)
    box = f'<box size="{_v((2 * hx, 2 * hy, 2 * hz))}"/>'
    parts = [
        '<?xml version="1.0"?>\n',
        f"<!-- Generated by scripts/make_urdf.py from HandSpec {spec.name!r} (key {spec.key()}); do not edit. -->\n",
        f'<robot name="{spec.name}">\n',
        '  <material name="palm"><color rgba="0.35 0.35 0.4 1"/></material>\n',
        '  <material name="finger"><color rgba="0.85 0.75 0.6 1"/></material>\n',
        '  <material name="tip"><color rgba="0.8 0.3 0.25 1"/></material>\n',
        '  <link name="palm">\n',
        _inertial(m, palm_inertia),
        _shape("visual", box, (0, 0, -hz), material="palm"),
        _shape("collision", box, (0, 0, -hz)),
        "  </link>\n",
    ]
    tiny = (1e-6, 1e-6, 1e-6)
    for f, names in zip(spec.fingers, joint_names(spec), strict=True):
        rpy = Rotation.from_matrix(f.frame).as_euler("xyz")
        (g_lo, g_hi), (b_lo, b_hi), (a_lo, a_hi) = f.limits
        k = f.coupling
        d_lo, d_hi = sorted((k * a_lo, k * a_hi))
        if d_hi - d_lo < 1e-9:
            d_hi = d_lo + 1e-6
        L1, L2, L3 = f.lengths
        r = f.radius
        tip_mass = spec.link_density * 4 / 3 * math.pi * r**3
        sphere = f'<sphere radius="{r:.9g}"/>'
        parts += [
            f'  <link name="{f.name}_knuckle">\n' + _inertial(1e-3, tiny) + "  </link>\n",
            _joint(names[0], "revolute", "palm", f"{f.name}_knuckle", f.base, rpy, (1, 0, 0), (g_lo, g_hi)),
            _phalanx(f"{f.name}_proximal", L1, r, spec.link_density),
            _joint(
                names[1],
                "revolute",
                f"{f.name}_knuckle",
                f"{f.name}_proximal",
                axis=(0, -1, 0),
                limits=(b_lo, b_hi),
            ),
            _phalanx(f"{f.name}_intermediate", L2, r, spec.link_density),
            _joint(
                names[2],
                "revolute",
                f"{f.name}_proximal",
                f"{f.name}_intermediate",
                (L1, 0, 0),
                axis=(0, 1, 0),
                limits=(a_lo, a_hi),
            ),
            _phalanx(f"{f.name}_distal", L3, r, spec.link_density, distal=True),
            _joint(
                names[3],
                "revolute",
                f"{f.name}_intermediate",
                f"{f.name}_distal",
                (L2, 0, 0),
                axis=(0, 1, 0),
                limits=(d_lo, d_hi),
            ),
            f'  <link name="{f.name}_tip">\n'
            + _inertial(tip_mass, (0.4 * tip_mass * r**2,) * 3)
            + _shape("visual", sphere, material="tip")
            + _shape("collision", sphere)
            + "  </link>\n",
            _joint(f"{f.name}_tip", "fixed", f"{f.name}_distal", f"{f.name}_tip", (L3, 0, 0), (math.pi, 0, 0)),
        ]
    parts.append("</robot>\n")
    return "".join(parts)


def stock_name(spec: HandSpec) -> str | None:
    """The name in :data:`fm2gym.hand.HANDS` of the stock hand that ``spec`` equals field for field, or None."""
    return next((name for name, make in HANDS.items() if make() == spec), None)


def asset_path(spec: HandSpec) -> Traversable:
    """Where the committed URDF of a stock hand lives in the package (ValueError for any other spec:
    :func:`urdf_path` generates theirs)."""
    from importlib.resources import files

    if stock_name(spec) is None:
        raise ValueError(f"no committed URDF for HandSpec {spec.name!r}: it is none of {tuple(HANDS)}; see urdf_path")
    return files("fm2gym") / "assets" / f"{spec.name}.urdf"


def urdf_path(spec: HandSpec) -> Traversable | Path:
    """The URDF file of ``spec`` for PyBullet to load: the committed one of a stock hand, else the generated
    text in ``cache_dir()/urdf/hand_<hash of the text>.urdf``, written atomically once and reused (rewritten
    if its content differs)."""
    if stock_name(spec) is not None:
        return asset_path(spec)
    text = hand_urdf(spec)
    path = cache_dir() / "urdf" / f"hand_{hashlib.sha1(text.encode()).hexdigest()[:16]}.urdf"
    try:
        if path.read_text() == text:
            return path
    except OSError:
        pass  # missing or unreadable: written below
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path


CYLINDER_SIDES = 48


def cylinder_hull_obj(sides: int = CYLINDER_SIDES) -> str:
    """The OBJ text of a ``sides``-gon prism of unit radius and unit half-height: the collision hull that
    :class:`fm2gym.sim.World` scales to each cylinder. A file, because PyBullet leaks a hull passed as
    ``vertices=`` (``docs/hand-notes.md``)."""
    theta = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    lines = [
        f"# fm2gym's cylinder collision hull: a {sides}-sided prism, unit radius and half-height",
        "# (scaled per object by fm2gym.sim.World). Written by scripts/make_urdf.py.",
    ]
    lines += [f"v {float(np.cos(t))!r} {float(np.sin(t))!r} {z!r}" for z in (-1.0, 1.0) for t in theta]
    lines.append("f " + " ".join(str(i) for i in range(sides, 0, -1)))
    lines.append("f " + " ".join(str(sides + i) for i in range(1, sides + 1)))
    lines += [f"f {i + 1} {(i + 1) % sides + 1} {sides + (i + 1) % sides + 1} {sides + i + 1}" for i in range(sides)]
    return "\n".join(lines) + "\n"


def cylinder_hull_path():
    """Where the committed cylinder hull (:func:`cylinder_hull_obj`) lives in the package."""
    from importlib.resources import files

    return files("fm2gym") / "assets" / "cylinder_hull.obj"
