"""The kinds of object to grasp, one small type each: sizes, shape, extents and contact candidates.

A scene's :class:`~fm2gym.scene.GraspObject` names its kind by a string (an env option, a JSON value);
:func:`kind` gives the type behind it, which every module asks instead of switching on the string. A new
kind is a subclass of :class:`ObjectKind` and an entry in :data:`KINDS`.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING

import numpy as np

from fm2gym import contacts
from fm2gym.grid import Box, Cylinder, Sphere

if TYPE_CHECKING:
    from fm2gym.grid import Primitive
    from fm2gym.hand import HandSpec

__all__ = [
    "ObjectKind",
    "BoxKind",
    "CylinderKind",
    "SphereKind",
    "KINDS",
    "contact_candidates",
    "kind",
    "is_square",
    "nearest_axes",
]


class ObjectKind:
    """What the code needs of a kind: ``name``, ``size_names`` (its size's values, m), the ranges sizes are
    drawn from in a random scene, and the methods below. Objects stand upright, turned by a yaw.
    ``spread_patterns`` and ``spread_per_pattern`` are the spread search's angle patterns and sets per
    pattern (:func:`fm2gym.contacts.spread_candidates`) for hands of more than three fingers. ``upright``: its
    sides are vertical (a box's, a cylinder's), so that a tilted palm's contacts are slid along them
    (:meth:`contact_candidates`); False (a ball's, and a new kind's unless it says so): a tilted palm keeps
    the sets made in its own axes."""

    name = "object"
    upright = False
    size_names: tuple[str, ...] = ()
    size_ranges: tuple[tuple[float, float], ...] = ()
    spread_patterns: tuple[tuple[float, float, float], ...] = contacts.SPREAD_PATTERNS
    spread_per_pattern: int = 3

    def sample_size(self, rng: np.random.Generator) -> tuple[float, ...]:
        """A random size, rounded to 0.1 mm, each value drawn in turn from its range."""
        size = tuple(rng.uniform(lo, hi) for lo, hi in self.size_ranges)
        return tuple(round(float(s), 4) for s in size)

    def half_height(self, size: Sequence[float]) -> float:
        """Half the vertical extent (m)."""
        return float(size[-1])

    def half_extents(self, size: Sequence[float]) -> np.ndarray:
        """Half extents (m) of the object's own bounding box (its x, y and vertical axes)."""
        raise NotImplementedError

    def primitive(self, position: Sequence[float], size: Sequence[float], rotation: np.ndarray) -> Primitive:
        """The object as a grid primitive (world frame)."""
        raise NotImplementedError

    def contact_candidates(
        self, size: Sequence[float], rotation: np.ndarray, hand: HandSpec
    ) -> Iterator[contacts.Contacts]:
        """Candidate contact sets for ``hand`` in palm axes, best guess first, made as they are asked for;
        ``rotation`` is the object's in palm axes. Three fingers: the kind's own families
        (:meth:`three_finger_candidates`); more: the spread search through the hand's reach
        (:func:`fm2gym.contacts.spread_candidates`, palm stand-offs of 50-110 mm every millimetre). A palm
        tilted from an upright object's axes (:func:`is_square`) gets the three-finger sets of
        :meth:`_tilted_candidates`, and no spread search (its rays assume sides along the approach): none."""
        square = is_square(rotation)
        if hand.n_fingers == 3:
            if square or not self.upright:
                yield from contacts.centred(self.three_finger_candidates(size, rotation))
                return
            yield from self._tilted_candidates(size, rotation, nearest_axes(rotation))
            return
        if not square and self.upright:
            return
        radii = [f.radius for f in hand.fingers]
        found = contacts.spread_candidates(
            lambda theta, dz: self.surface(size, rotation, theta, dz),
            lambda f, tips: hand.reachable(f, tips)[0],
            radii,
            heights=np.arange(0.05, 0.11, 0.001),
            spans=self.contact_heights(size, max(radii)),
            patterns=self.spread_patterns,
            per_pattern=self.spread_per_pattern,
        )
        for c in contacts.centred(found):
            if self.clear_of_edges(size, rotation, c, max(radii)):
                yield c

    def three_finger_candidates(self, size: Sequence[float], rotation: np.ndarray) -> Iterable[contacts.Contacts]:
        """A three-finger hand's candidate contact sets (palm axes), best guess first."""
        raise NotImplementedError

    def _tilted_candidates(self, size, rotation: np.ndarray, axes: np.ndarray) -> Iterator[contacts.Contacts]:
        """The three-finger sets for a palm tilted from the object's ``axes`` (its upright sides no longer along
        the approach): the sets made for the palm square to them, turned with the palm so that they lie on
        the object's sides, and each contact slid along the object's vertical (up to :data:`EDGE_MARGIN`
        from its top and bottom) so that all lie equally deep along the approach, as the fingers' workspaces
        reach them; their barycentre stays at the centre. None where ``axes`` is None or the object's
        vertical leans more than 60 deg from the approach (the sides too near square to it to slide along)."""
        if axes is None:
            return
        tilt = rotation @ axes.T
        up = axes[:, 2]  # the object's vertical, in the squared palm's axes
        lean = float((tilt @ up)[2])
        if abs(lean) < 0.5:
            return
        half = self.half_height(size) - EDGE_MARGIN
        for c in contacts.centred(self.three_finger_candidates(size, axes)):
            depth = c.points @ tilt[2]  # along the approach, once turned
            points = c.points + np.outer((depth.mean() - depth) / lean, up)
            if np.all(np.abs(points @ up) <= half):
                yield contacts.Contacts(points @ tilt.T, c.normals @ tilt.T, c.label, c.ranked)

    def surface(
        self, size: Sequence[float], rotation: np.ndarray, theta: np.ndarray, dz: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Points on the surface (N, 3) and inward normals (N, 3), palm axes about the centre, where a ray
        leaving the approach axis at angle ``theta`` (rad, from the palm's x axis) and height ``dz`` (m)
        meets it."""
        raise NotImplementedError

    def contact_heights(self, size: Sequence[float], tip_radius: float) -> np.ndarray:
        """The heights (m, along the approach about the centre) a contact may take, every millimetre: a
        fingertip of ``tip_radius`` (m) kept 2 mm inside the object's top and bottom."""
        top = self.half_height(size) - tip_radius - 0.002
        return np.linspace(-top, top, 2 * int(top / 0.001) + 1)

    def clear_of_edges(
        self, size: Sequence[float], rotation: np.ndarray, cand: contacts.Contacts, tip_radius: float
    ) -> bool:
        """Whether every contact of ``cand`` lies clear of the object's edges (a fingertip's pad on one face)."""
        return True


#: The least distance (m) of a box contact from the vertical edges of its face, where a contact search
#: (:func:`fm2gym.contacts.spread_candidates`) places them.
EDGE_MARGIN = 0.002


def is_square(rotation: np.ndarray) -> bool:
    """Whether ``rotation`` (an object's axes in the palm's) is a signed permutation, to within 1e-9: the palm
    square to the object's axes, as on the vertical approach."""
    axes = nearest_axes(rotation)
    return axes is not None and float(np.abs(np.asarray(rotation, dtype=float) - axes).max()) <= 1e-9


def nearest_axes(rotation: np.ndarray) -> np.ndarray | None:
    """The signed permutation (3, 3) nearest ``rotation`` (each row's largest entry's sign kept, the others 0):
    the palm's axes squared to the object's, or None where that is not a rotation (a palm turned 45 deg)."""
    rotation = np.asarray(rotation, dtype=float)
    axes = np.zeros((3, 3))
    cols = np.argmax(np.abs(rotation), axis=1)
    axes[np.arange(3), cols] = np.sign(rotation[np.arange(3), cols])
    if len(set(cols.tolist())) < 3 or np.linalg.det(axes) < 0.5:
        return None
    return axes


class BoxKind(ObjectKind):
    """A box. Its spread search (hands of more than three fingers) is the wider one, since on its flat faces
    the default leaves few sets clear of the phalanges (measured: docs/notes.md, ``fm2gym/objects.py``)."""

    name = "box"
    upright = True
    size_names = ("hx", "hy", "hz")
    size_ranges = ((0.012, 0.0175), (0.014, 0.02), (0.02, 0.035))
    spread_patterns = contacts.WIDE_SPREAD_PATTERNS
    spread_per_pattern = 10

    def half_extents(self, size: Sequence[float]) -> np.ndarray:
        return np.asarray(size)

    def primitive(self, position: Sequence[float], size: Sequence[float], rotation: np.ndarray) -> Box:
        return Box(position, size, rotation=rotation)

    def three_finger_candidates(self, size: Sequence[float], rotation: np.ndarray) -> Iterable[contacts.Contacts]:
        # The box's half extents along the palm's axes (the palm may be turned a quarter).
        hx, hy, hz = tuple(np.abs(rotation) @ np.asarray(size))
        return contacts.box_candidates(hx, hy, hz, 3)

    def surface(
        self, size: Sequence[float], rotation: np.ndarray, theta: np.ndarray, dz: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        hx, hy, _ = np.abs(rotation) @ np.asarray(size)
        c, s = np.cos(theta), np.sin(theta)
        with np.errstate(divide="ignore"):
            to_x, to_y = hx / np.abs(c), hy / np.abs(s)
        on_x = to_x <= to_y
        t = np.minimum(to_x, to_y)
        points = np.stack([t * c, t * s, np.asarray(dz, dtype=float)], axis=-1)
        normals = np.zeros_like(points)
        normals[on_x, 0] = -np.sign(c[on_x])
        normals[~on_x, 1] = -np.sign(s[~on_x])
        return points, normals

    def clear_of_edges(
        self, size: Sequence[float], rotation: np.ndarray, cand: contacts.Contacts, tip_radius: float
    ) -> bool:
        # A contact at least EDGE_MARGIN from the vertical edges of its face.
        hx, hy, _ = np.abs(rotation) @ np.asarray(size)
        along = np.where(cand.normals[:, 0] != 0, np.abs(cand.points[:, 1]) - hy, np.abs(cand.points[:, 0]) - hx)
        return bool(np.all(along <= -EDGE_MARGIN))


class CylinderKind(ObjectKind):
    name = "cylinder"
    upright = True
    size_names = ("radius", "half_height")
    size_ranges = ((0.015, 0.022), (0.02, 0.035))

    def half_extents(self, size: Sequence[float]) -> np.ndarray:
        return np.array([size[0], size[0], size[1]])

    def primitive(self, position: Sequence[float], size: Sequence[float], rotation: np.ndarray) -> Cylinder:
        return Cylinder(position, size[0], size[1], rotation=rotation)

    def three_finger_candidates(self, size: Sequence[float], rotation: np.ndarray) -> Iterable[contacts.Contacts]:
        return contacts.round_candidates(size[0], size[1], 3)

    def surface(
        self, size: Sequence[float], rotation: np.ndarray, theta: np.ndarray, dz: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        c, s = np.cos(theta), np.sin(theta)
        points = np.stack([size[0] * c, size[0] * s, np.asarray(dz, dtype=float)], axis=-1)
        return points, -np.stack([c, s, np.zeros_like(c)], axis=-1)


class SphereKind(ObjectKind):
    name = "sphere"
    size_names = ("radius",)
    size_ranges = ((0.018, 0.025),)

    def half_height(self, size: Sequence[float]) -> float:
        return float(size[0])

    def half_extents(self, size: Sequence[float]) -> np.ndarray:
        return np.full(3, size[0])

    def primitive(self, position: Sequence[float], size: Sequence[float], rotation: np.ndarray) -> Sphere:
        return Sphere(position, size[0])

    def three_finger_candidates(self, size: Sequence[float], rotation: np.ndarray) -> Iterable[contacts.Contacts]:
        # Cradled below the equator first, then round the equator (see fm2gym.contacts).
        return list(contacts.cradle_candidates(size[0], 3)) + list(contacts.round_candidates(size[0], size[0], 3))

    def surface(
        self, size: Sequence[float], rotation: np.ndarray, theta: np.ndarray, dz: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        r = size[0]
        dz = np.asarray(dz, dtype=float)
        ring = np.sqrt(np.maximum(r**2 - dz**2, 0.0))
        points = np.stack([ring * np.cos(theta), ring * np.sin(theta), dz], axis=-1)
        return points, -points / r

    def contact_heights(self, size: Sequence[float], tip_radius: float) -> np.ndarray:
        # Within 0.5 radii of the equator: farther, a fingertip's push has more of the approach in it.
        return np.linspace(-0.5 * size[0], 0.5 * size[0], 2 * int(0.5 * size[0] / 0.001) + 1)


#: The kinds by name, in the order a random scene draws from.
KINDS: dict[str, ObjectKind] = {k.name: k for k in (BoxKind(), CylinderKind(), SphereKind())}


def contact_candidates(name: str, size: Sequence[float], hand: HandSpec | None = None) -> list[contacts.Contacts]:
    """Candidate contact sets (a list) for ``hand`` (the three-finger hand by default) on an unturned object of kind
    ``name`` and ``size``, in palm axes, best guess first, each with its barycentre at the object's centre
    (a ball's cradle: on the approach axis through it)."""
    if hand is None:
        from fm2gym.hand import HandSpec

        hand = HandSpec.three_finger()
    return list(kind(name).contact_candidates(size, np.eye(3), hand))


def kind(name: str) -> ObjectKind:
    """The kind called ``name``; a ValueError that lists the kinds otherwise."""
    try:
        return KINDS[name]
    except (KeyError, TypeError):
        raise ValueError(f"object kind must be one of {tuple(KINDS)}, got {name!r}") from None
