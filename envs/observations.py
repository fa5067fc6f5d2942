"""The terms of the ``observation`` vector, each declared once: its name, its size and how it is read.

The env builds both its observation and its ``obs_layout`` (name -> slice) from one list of
:class:`ObsTerm`, as robosuite's observables do: adding a term is adding an entry (a subclass of
:class:`~fm2gym.envs.grasp_env.FM2GraspEnv` with ``obs_terms = FM2GraspEnv.obs_terms + (ObsTerm(...),)``),
with no offsets kept in step by hand. A term reads an :class:`ObsView` of the step.

The FM2 terms (``features="fm2"``) sample the episode's fields (:class:`fm2gym.fields.EpisodeFields`) at the
palm and each fingertip, :data:`FM2_CHANNELS` per point, and the velocity map on a patch around the palm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fm2gym.fields import row_norms

if TYPE_CHECKING:
    from fm2gym.fields import EpisodeFields
    from fm2gym.hand import HandSpec

__all__ = ["ObsTerm", "ObsView", "FM2Sampler", "BASE_TERMS", "FM2_TERMS", "FM2_CHANNELS", "layout"]

#: The channels of each FM2 point (the palm, then each fingertip): the velocity map W, its gradient (per m),
#: the FM2 descent direction (a unit vector, or 0 where the arrival time is flat) and the arrival time T (s).
FM2_CHANNELS = ("W", "dW/dx", "dW/dy", "dW/dz", "descent_x", "descent_y", "descent_z", "T")
_W, _DESCENT, _T = slice(0, 4), slice(4, 7), 7  # W with its gradient; the descent direction; T
# The samplers' rows (fm2gym.fields.EpisodeFields.sample): W, its gradient, T, its gradient.
_SAMPLED_W, _SAMPLED_T, _SAMPLED_GRAD_T = slice(0, 4), 4, slice(5, 8)


class FM2Sampler:
    """The FM2 features of a step in one gather: the palm with its ``patch_size``-cubed patch of cells
    ``patch_spacing`` (m) apart, and the fingertips; :meth:`__call__` gives the (1 + F, 8) points' channels
    and the patch's W values."""

    def __init__(self, patch_size: int, patch_spacing: float):
        offsets = (np.arange(patch_size) - (patch_size - 1) / 2) * patch_spacing
        self.patch_offsets = np.stack(np.meshgrid(offsets, offsets, offsets, indexing="ij"), -1).reshape(-1, 3)
        self._palm_points = np.empty((1 + len(self.patch_offsets), 3))  # the palm and its patch, filled per step

    def __call__(self, fields: EpisodeFields, palm: np.ndarray, tips: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(tips)
        pts = self._palm_points
        np.add(palm, self.patch_offsets, out=pts[1:])
        pts[0] = palm
        # One gather: the palm with its patch on the scene grid (W, grad W, T, grad T), the fingertips on
        # theirs (W, grad W), and each fingertip's T and grad T on its finger's grasp-phase wave (none while
        # approaching).
        palm_s, tip_s, own = fields.sample(pts, tips)
        rows = np.empty((1 + n, 8))  # W, grad W, T, grad T
        rows[0] = palm_s[0]
        rows[1:, _SAMPLED_W] = tip_s
        rows[1:, _SAMPLED_T:] = own if own is not None else 0.0
        grad_t = rows[:, _SAMPLED_GRAD_T]
        norm = row_norms(grad_t)[:, None]
        out = np.empty((1 + n, len(FM2_CHANNELS)))
        out[:, _W] = rows[:, _SAMPLED_W]
        out[:, _DESCENT] = 0.0
        np.divide(-grad_t, norm, out=out[:, _DESCENT], where=norm > 0)
        out[:, _T] = rows[:, _SAMPLED_T]
        return out, palm_s[1:, 0]


@dataclass
class ObsView:
    """One step as the observation terms read it: what the hand sensed (:meth:`HandRobot.get_obs`: palm
    position and quaternion, joint angles and velocities, fingertips, object pose, contacts), the hand, and
    the episode's FM2 fields with their sampler (None without features). The FM2 gather is made once, on first
    use by a term."""

    sensed: dict
    hand: HandSpec
    fields: EpisodeFields | None = None
    sampler: FM2Sampler | None = None
    _fm2: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    def fm2(self) -> tuple[np.ndarray, np.ndarray]:
        """The FM2 points' channels (1 + F, 8) and the palm patch's W values (:class:`FM2Sampler`)."""
        if self._fm2 is None:
            self._fm2 = self.sampler(self.fields, self.sensed["palm_position"], self.sensed["fingertips"])
        return self._fm2


@dataclass(frozen=True)
class ObsTerm:
    """A term of ``observation``: ``name`` (its key in ``obs_layout``), ``size(hand, patch_size)`` its length,
    ``read(view)`` its values (any float array of that many values, raveled), and ``fm2``: whether it is a
    feature of the FM2 fields (left out with ``features="none"``)."""

    name: str
    size: Callable[[HandSpec, int], int]
    read: Callable[[ObsView], np.ndarray]
    fm2: bool = False


def _tip_contacts(view: ObsView) -> np.ndarray:
    touching = {c.link for c in view.sensed["contacts"] if c.other == "object"}
    return np.array([f"{f.name}_tip" in touching for f in view.hand.fingers], dtype=float)


def _sensed(key: str) -> Callable[[ObsView], np.ndarray]:
    return lambda view: view.sensed[key].ravel()


def _fingers(k: int) -> Callable[[HandSpec, int], int]:
    return lambda hand, patch: k * hand.n_fingers


def _fixed(k: int) -> Callable[[HandSpec, int], int]:
    return lambda hand, patch: k


#: The hand, the object and the contacts, in ``observation``'s order.
BASE_TERMS = (
    ObsTerm("palm_position", _fixed(3), _sensed("palm_position")),
    ObsTerm("palm_quaternion", _fixed(4), _sensed("palm_quaternion")),
    ObsTerm("joint_angles", _fingers(3), _sensed("joint_angles")),
    ObsTerm("joint_velocities", _fingers(3), _sensed("joint_velocities")),
    ObsTerm("fingertips", _fingers(3), _sensed("fingertips")),
    ObsTerm("object_position", _fixed(3), _sensed("object_position")),
    ObsTerm("object_quaternion", _fixed(4), _sensed("object_quaternion")),
    ObsTerm("tip_contacts", _fingers(1), _tip_contacts),
)
#: The FM2 features: per point (the palm, then each fingertip) its :data:`FM2_CHANNELS`, then the palm patch.
FM2_TERMS = (
    ObsTerm(
        "fm2_points", lambda hand, patch: (1 + hand.n_fingers) * len(FM2_CHANNELS), lambda v: v.fm2()[0].ravel(), True
    ),
    ObsTerm("fm2_patch", lambda hand, patch: patch**3, lambda v: v.fm2()[1], True),
)


def layout(terms: tuple[ObsTerm, ...], hand: HandSpec, patch_size: int) -> dict[str, slice]:
    """Where each term lies in ``observation``: name -> slice."""
    out, start = {}, 0
    for term in terms:
        size = int(term.size(hand, patch_size))
        out[term.name] = slice(start, start + size)
        start += size
    return out
