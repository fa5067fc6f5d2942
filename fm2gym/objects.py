"""The kinds of object to grasp, one small type each: sizes, shape, extents and contact candidates.

A scene's :class:`~fm2gym.scene.GraspObject` names its kind by a string (an env option, a JSON value);
:func:`kind` gives the type behind it, which every module asks instead of switching on the string. A new
kind is a subclass of :class:`ObjectKind` and an entry in :data:`KINDS`.
"""

from __future__ import annotations

import numpy as np

from fm2gym import contacts
from fm2gym.grid import Box, Cylinder, Sphere

__all__ = ["ObjectKind", "BoxKind", "CylinderKind", "SphereKind", "KINDS", "contact_candidates", "kind"]


class ObjectKind:
    """What the code needs of a kind: ``name``, ``size_names`` (its size's values, m), the ranges sizes are
    drawn from in a random scene, and the methods below. Objects stand upright, turned by a yaw."""

    name = "object"
    size_names: tuple[str, ...] = ()
    size_ranges: tuple[tuple[float, float], ...] = ()

    def sample_size(self, rng: np.random.Generator) -> tuple[float, ...]:
        """A random size, rounded to 0.1 mm, each value drawn in turn from its range."""
        size = tuple(rng.uniform(lo, hi) for lo, hi in self.size_ranges)
        return tuple(round(float(s), 4) for s in size)

    def half_height(self, size) -> float:
        """Half the vertical extent (m)."""
        return float(size[-1])

    def half_extents(self, size) -> np.ndarray:
        """Half extents (m) of the object's own bounding box (its x, y and vertical axes)."""
        raise NotImplementedError

    def primitive(self, position, size, rotation: np.ndarray):
        """The object as a grid primitive (world frame)."""
        raise NotImplementedError

    def contact_candidates(self, size, rotation: np.ndarray, n_fingers: int) -> list[contacts.Contacts]:
        """Candidate contact sets in palm axes, best guess first; ``rotation`` is the object's in palm axes."""
        raise NotImplementedError


class BoxKind(ObjectKind):
    name = "box"
    size_names = ("hx", "hy", "hz")
    size_ranges = ((0.012, 0.0175), (0.014, 0.02), (0.02, 0.035))

    def half_extents(self, size):
        return np.asarray(size)

    def primitive(self, position, size, rotation):
        return Box(position, size, rotation=rotation)

    def contact_candidates(self, size, rotation, n_fingers):
        # The box's half extents along the palm's axes (the palm may be turned a quarter).
        hx, hy, hz = tuple(np.abs(rotation) @ np.asarray(size))
        return contacts.centred(contacts.box_candidates(hx, hy, hz, n_fingers))


class CylinderKind(ObjectKind):
    name = "cylinder"
    size_names = ("radius", "half_height")
    size_ranges = ((0.015, 0.022), (0.02, 0.035))

    def half_extents(self, size):
        return np.array([size[0], size[0], size[1]])

    def primitive(self, position, size, rotation):
        return Cylinder(position, size[0], size[1], rotation=rotation)

    def contact_candidates(self, size, rotation, n_fingers):
        return contacts.centred(contacts.round_candidates(size[0], size[1], n_fingers))


class SphereKind(ObjectKind):
    name = "sphere"
    size_names = ("radius",)
    size_ranges = ((0.018, 0.025),)

    def half_height(self, size):
        return float(size[0])

    def half_extents(self, size):
        return np.full(3, size[0])

    def primitive(self, position, size, rotation):
        return Sphere(position, size[0])

    def contact_candidates(self, size, rotation, n_fingers):
        # Cradled below the equator first, then round the equator (see fm2gym.contacts).
        cands = list(contacts.cradle_candidates(size[0], n_fingers))
        return contacts.centred(cands + list(contacts.round_candidates(size[0], size[0], n_fingers)))


#: The kinds by name, in the order a random scene draws from.
KINDS: dict[str, ObjectKind] = {k.name: k for k in (BoxKind(), CylinderKind(), SphereKind())}


def contact_candidates(name: str, size, n_fingers: int = 3) -> list[contacts.Contacts]:
    """Candidate contact sets for an unturned object of kind ``name`` and ``size``, in palm axes, best guess
    first, each with its barycentre at the object's centre (a ball's cradle: on the approach axis through it)."""
    return kind(name).contact_candidates(size, np.eye(3), n_fingers)


def kind(name: str) -> ObjectKind:
    """The kind called ``name``; a ValueError that lists the kinds otherwise."""
    try:
        return KINDS[name]
    except (KeyError, TypeError):
        raise ValueError(f"object kind must be one of {tuple(KINDS)}, got {name!r}") from None
