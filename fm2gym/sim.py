"""The physics world: the only module that imports pybullet.

A :class:`World` owns one ``BulletClient`` (DIRECT, or GUI for ``render_mode="human"``). It loads the hand
from the URDF generated from its :class:`~fm2gym.hand.HandSpec` (:func:`fm2gym.urdf.urdf_path`: the committed
file of a stock hand, a generated one for any other), moves the palm with a fixed constraint
whose pivot follows a commanded pose, and position-controls the joints, commanding each distal joint to
``coupling * alpha`` (PyBullet ignores URDF mimic joints); the phalanges are convex hulls or exact
cylinders as ``HandSpec.link_hulls`` says. The object, table and clutter are built from the planner's
:class:`~fm2gym.scene.Scene`, so planning and physics share one geometry.

Units: metres, seconds, radians, newtons. Control runs at ``dt = substeps * time_step`` seconds a step.
Why the contact and solver constants have their values: ``docs/hand-notes.md``.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fm2gym.grid import Box, Cylinder, Sphere
from fm2gym.hand import HandSpec
from fm2gym.scene import Scene
from fm2gym.urdf import cylinder_hull_path, joint_names, urdf_path

if TYPE_CHECKING:
    from numpy.typing import ArrayLike


def _import_pybullet_quietly():
    """PyBullet, imported with its "pybullet build time" banner (written to the stderr file descriptor, unbuffered)
    kept out of fm2gym's output."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return pybullet


pybullet = _import_pybullet_quietly()
from pybullet_utils.bullet_client import BulletClient  # noqa: E402 - after the quiet import

__all__ = ["World", "Contact", "quaternion_from_matrix"]


class _Client(BulletClient):
    """``BulletClient`` connected without an ``options`` string: with one (even empty) PyBullet prints
    "argv[0]=" on stdout at every connection."""

    def __init__(self, connection_mode: int):
        self._shapes, self._pid = {}, os.getpid()  # BulletClient's own fields, which its __del__ reads
        self._client = pybullet.connect(connection_mode)


# Contact and control parameters of the physics (the env's behaviour depends on them; the measurements that
# chose them: docs/hand-notes.md, "Physics constants").
ROLLING_RESISTANCE = 1e-3  # Bullet's rolling-friction coefficient of the table and the clutter (m)
HAND_FRICTION = 1.0  # the hand links' Coulomb coefficient (Bullet multiplies it by the object's)
HAND_ROLLING = 0.0
HAND_SPINNING = 0.001
FINGER_GAIN = 0.3  # Bullet's position gain of the finger joints: the joints behave as springs, stiffer with it
# Soft finger links, as the Gifu hand's skin: a compliant contact (N/m, N s/m) holds where a rigid one slips.
TIP_STIFFNESS = 3000.0
TIP_DAMPING = 30.0
SOLVER_ITERATIONS = 100  # Bullet's solver iterations per step (at 50 a finger oscillates: docs/hand-notes.md)


# The hand is loaded once and the other bodies swapped at each build; Bullet keeps the shapes of removed bodies
# (docs/hand-notes.md), so every this many builds the simulation starts afresh.
RELOAD_EVERY = 100
#: Each link's inertia (diagonal) as Bullet gives the hand's URDF loaded as hulls, per URDF path: a hand
#: simulated with exact cylinders keeps it (HandSpec.link_hulls).
_HULL_INERTIA: dict[str, list] = {}


def quaternion_from_matrix(rot: np.ndarray) -> tuple[float, float, float, float]:
    """A rotation matrix as PyBullet's quaternion (x, y, z, w)."""
    from scipy.spatial.transform import Rotation

    return tuple(float(v) for v in Rotation.from_matrix(np.asarray(rot)).as_quat())


@dataclass(frozen=True)
class Contact:
    """One contact point between a hand link and another body."""

    link: str  # hand link name ("palm", "<finger>_tip", "<finger>_distal", ...)
    other: str  # "object", "table" or "obstacle"
    position: np.ndarray  # on the other body (m)
    normal: np.ndarray  # from the other body toward the hand (unit)
    force: float  # normal force (N)


class World:
    """The hand, the object, the table and the clutter of one environment, in one PyBullet client."""

    def __init__(
        self,
        hand: HandSpec | None = None,
        gui: bool = False,
        time_step: float = 1 / 200,
        substeps: int = 4,
        palm_force: float = 200.0,
        finger_force: float = 2.0,
    ):
        if not (time_step > 0 and int(substeps) == substeps and substeps >= 1):
            raise ValueError(f"time_step must be > 0 and substeps a positive integer, got {time_step}, {substeps}")
        self.hand = hand or HandSpec.three_finger()
        self.time_step, self.substeps = float(time_step), int(substeps)
        self.palm_force, self.finger_force = float(palm_force), float(finger_force)
        self.client = _Client(pybullet.GUI if gui else pybullet.DIRECT)
        self._connected = True
        self._builds = 0
        self._load_hand()
        self.object = None
        self.table = None
        self.obstacles: list[int] = []
        self.scene: Scene | None = None
        self.palm_rotation = np.eye(3)
        self._palm_quat = (0.0, 0.0, 0.0, 1.0)
        self.palm_target = np.zeros(3)
        self.joint_targets = self.hand.open_angles()

    def _load_hand(self):
        """A fresh simulation with the hand in it: at the start, then every ``RELOAD_EVERY`` builds."""
        c = self.client
        c.resetSimulation()
        c.setTimeStep(self.time_step)
        c.setGravity(0, 0, -9.81)
        c.setPhysicsEngineParameter(numSolverIterations=SOLVER_ITERATIONS, deterministicOverlappingPairs=1)
        path = str(urdf_path(self.hand))
        if self.hand.link_hulls:
            self.body = c.loadURDF(path, [0, 0, 0.5], [0, 0, 0, 1], useFixedBase=False)
        else:  # exact cylinders, with the hulls' inertia: see HandSpec.link_hulls
            inertia = _HULL_INERTIA.get(path)
            if inertia is None:  # read once per hand and process, from the hand loaded as hulls
                hulls = c.loadURDF(path, [0, 0, 0.5], [0, 0, 0, 1], useFixedBase=False)
                inertia = [c.getDynamicsInfo(hulls, j)[2] for j in range(c.getNumJoints(hulls))]
                c.removeBody(hulls)
                _HULL_INERTIA[path] = inertia
            flags = pybullet.URDF_USE_IMPLICIT_CYLINDER
            self.body = c.loadURDF(path, [0, 0, 0.5], [0, 0, 0, 1], useFixedBase=False, flags=flags)
            for j, diagonal in enumerate(inertia):
                c.changeDynamics(self.body, j, localInertiaDiagonal=diagonal)
        index = {c.getJointInfo(self.body, j)[1].decode(): j for j in range(c.getNumJoints(self.body))}
        self.link_names = {-1: "palm"} | {
            j: c.getJointInfo(self.body, j)[12].decode() for j in range(c.getNumJoints(self.body))
        }
        self.joints = np.array([[index[n] for n in names] for names in joint_names(self.hand)])  # (F, 4)
        self.tips = np.array([index[f"{f.name}_tip"] for f in self.hand.fingers])
        self.coupling = np.array([f.coupling for f in self.hand.fingers])
        soft = {"contactStiffness": TIP_STIFFNESS, "contactDamping": TIP_DAMPING}
        for j in range(-1, c.getNumJoints(self.body)):
            c.changeDynamics(
                self.body,
                j,
                lateralFriction=HAND_FRICTION,
                spinningFriction=HAND_SPINNING,
                rollingFriction=HAND_ROLLING,
                frictionAnchor=1,
                **(soft if j >= 0 else {}),  # the finger links; the palm (-1) stays rigid
            )
        for j in self.joints.ravel():  # no default velocity motors: position control below replaces them
            c.setJointMotorControl2(self.body, int(j), pybullet.VELOCITY_CONTROL, force=0)
        self.constraint = c.createConstraint(
            self.body, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 0.5]
        )

    # --- building ------------------------------------------------------------------------------------------
    def _shape(self, prim, mass: float, friction: float, colour, rolling: float = 0.0) -> int:
        c = self.client
        if isinstance(prim, Box):
            col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=list(prim.half_extents))
            vis = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=list(prim.half_extents), rgbaColor=colour)
        elif isinstance(prim, Cylinder):
            # A 48-sided convex hull rather than Bullet's cylinder primitive: its contacts with the fingertips
            # persist from step to step, and the grip holds (docs/hand-notes.md). Loaded from a file: a hull
            # given as vertices leaks (urdf.py).
            h = 2 * prim.half_height
            col = c.createCollisionShape(
                pybullet.GEOM_MESH,
                fileName=str(cylinder_hull_path()),
                meshScale=[prim.radius, prim.radius, prim.half_height],
            )
            vis = c.createVisualShape(pybullet.GEOM_CYLINDER, radius=prim.radius, length=h, rgbaColor=colour)
        elif isinstance(prim, Sphere):
            col = c.createCollisionShape(pybullet.GEOM_SPHERE, radius=prim.radius)
            vis = c.createVisualShape(pybullet.GEOM_SPHERE, radius=prim.radius, rgbaColor=colour)
        else:
            raise ValueError(f"cannot build {prim!r} in physics")
        quat = quaternion_from_matrix(prim._rot) if hasattr(prim, "_rot") else (0, 0, 0, 1)
        # Bullet's multibody, not a maximal-coordinate rigid body: the expert grasps more often with it
        # (docs/hand-notes.md).
        body = c.createMultiBody(mass, col, vis, list(prim.centre), quat)
        c.changeDynamics(
            body, -1, lateralFriction=friction, spinningFriction=0.001, rollingFriction=rolling, frictionAnchor=1
        )
        return body

    def build(
        self,
        scene: Scene,
        palm_rotation: np.ndarray,
        palm_position: ArrayLike | None = None,
        angles: ArrayLike | None = None,
    ) -> None:
        """The object, table and clutter of ``scene`` in place of the last episode's, and the hand at rest at
        its start (or at the given palm position and angles). The palm keeps ``palm_rotation`` throughout.

        The hand stays loaded (loading it is the slowest part of a reset; it is reloaded with a fresh
        simulation every ``RELOAD_EVERY`` builds) and every other body is made anew, so each episode starts
        from the same physics state whatever ran before it."""
        c = self.client
        self._builds += 1
        if self._builds % RELOAD_EVERY == 0:
            self._load_hand()  # Bullet keeps a removed body's shapes: start afresh now and then
        else:
            for body in [self.object, self.table, *self.obstacles]:
                if body is not None:
                    c.removeBody(body)
        self.object, self.table, self.obstacles = None, None, []  # Bullet reuses the ids of removed bodies
        self.scene = scene
        obj = scene.object
        self.object = self._shape(obj.primitive(), obj.mass, obj.friction, [0.85, 0.55, 0.2, 1])
        if scene.table_height is not None:
            top = Box((0.0, 0.0, scene.table_height - 0.02), (0.4, 0.4, 0.02))
            # Some rolling resistance: without it Bullet's sphere-box contact sets a ball at rest rolling by itself
            # (docs/hand-notes.md).
            self.table = self._shape(top, 0.0, 0.8, [0.6, 0.6, 0.6, 1], rolling=ROLLING_RESISTANCE)
        self.obstacles = [
            self._shape(p, 0.0, 0.8, [0.4, 0.45, 0.6, 1], rolling=ROLLING_RESISTANCE) for p in scene.obstacles
        ]
        self.palm_rotation = np.asarray(palm_rotation, dtype=float)
        self._palm_quat = quaternion_from_matrix(self.palm_rotation)
        pos = np.asarray(scene.palm_start if palm_position is None else palm_position, dtype=float)
        q = np.asarray(scene.start_angles if angles is None else angles, dtype=float)
        c.resetBasePositionAndOrientation(self.body, pos.tolist(), self._palm_quat)
        c.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0])
        for f in range(self.hand.n_fingers):
            values = (*q[f], self.coupling[f] * q[f, 2])
            for j, v in zip(self.joints[f], values, strict=True):
                c.resetJointState(self.body, int(j), float(v), 0.0)
        self.command(pos, q)

    # --- control -------------------------------------------------------------------------------------------
    def command(self, palm_position: ArrayLike, angles: ArrayLike) -> None:
        """Set the palm's target position (m) and the joint targets (F, 3; rad), coupling applied."""
        self.palm_target = np.asarray(palm_position, dtype=float)
        self.joint_targets = np.asarray(angles, dtype=float)
        c = self.client
        c.changeConstraint(
            self.constraint,
            self.palm_target.tolist(),
            jointChildFrameOrientation=self._palm_quat,
            maxForce=self.palm_force,
        )
        targets = np.concatenate([self.joint_targets, (self.coupling * self.joint_targets[:, 2])[:, None]], axis=1)
        c.setJointMotorControlArray(
            self.body,
            self.joints.ravel().tolist(),
            pybullet.POSITION_CONTROL,
            targetPositions=targets.ravel().tolist(),
            forces=[self.finger_force] * self.joints.size,
            positionGains=[FINGER_GAIN] * self.joints.size,
        )

    def step(self) -> None:
        """Advance one control step (``substeps`` physics steps)."""
        for _ in range(self.substeps):
            self.client.stepSimulation()

    @property
    def dt(self) -> float:
        return self.time_step * self.substeps

    # --- state ---------------------------------------------------------------------------------------------
    def palm_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, quat = self.client.getBasePositionAndOrientation(self.body)
        return np.array(pos), np.array(quat)

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Angles and velocities (F, 3) of the gamma, beta and alpha joints."""
        states = self.client.getJointStates(self.body, self.joints[:, :3].ravel().tolist())
        q = np.array([s[0] for s in states]).reshape(-1, 3)
        dq = np.array([s[1] for s in states]).reshape(-1, 3)
        return q, dq

    def fingertips(self) -> np.ndarray:
        states = self.client.getLinkStates(self.body, self.tips.tolist(), computeForwardKinematics=True)
        return np.array([s[4] for s in states])

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, quat = self.client.getBasePositionAndOrientation(self.object)
        return np.array(pos), np.array(quat)

    def contacts(self) -> list[Contact]:
        """Every contact of the hand with the object, the table and the obstacles."""
        others = {self.object: "object", self.table: "table"} | {b: "obstacle" for b in self.obstacles}
        out = []
        for point in self.client.getContactPoints(bodyA=self.body):
            other = others.get(point[2])
            if other is None:
                continue
            out.append(
                Contact(self.link_names[point[3]], other, np.array(point[6]), np.array(point[7]), float(point[9]))
            )
        return out

    def save(self) -> int:
        """Save the simulation state; returns an id for :meth:`restore`."""
        return self.client.saveState()

    def restore(self, state: int) -> None:
        self.client.restoreState(state)

    # --- rendering -----------------------------------------------------------------------------------------
    def render(
        self,
        width: int = 480,
        height: int = 360,
        target: ArrayLike | None = None,
        distance: float = 0.45,
        yaw: float = 45.0,
        pitch: float = -30.0,
        fov: float = 50.0,
    ) -> np.ndarray:
        """An RGB image (height, width, 3) uint8 from PyBullet's TinyRenderer (no display needed)."""
        c = self.client
        if target is None:
            target = self.object_pose()[0] if self.object is not None else np.zeros(3)
        view = c.computeViewMatrixFromYawPitchRoll(list(np.asarray(target, float)), distance, yaw, pitch, 0, 2)
        proj = c.computeProjectionMatrixFOV(fov, width / height, 0.01, 5.0)
        _, _, rgba, _, _ = c.getCameraImage(width, height, view, proj, renderer=pybullet.ER_TINY_RENDERER)
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3]

    def close(self) -> None:
        """Disconnect the client; safe to call more than once."""
        if self._connected:
            self._connected = False
            try:
                self.client.disconnect()
            except pybullet.error:
                pass

    def __del__(self):  # pragma: no cover - interpreter shutdown order varies
        try:
            self.close()
        except Exception:
            pass
