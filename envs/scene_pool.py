"""A pool of training scenes, as Procgen's ``num_levels``: an env made with ``scene_pool=N`` draws each
episode's scene from N fixed scenes, each with the first stage of its FM2 plan and its FM2 feature maps made
once, so that a reset after the first draw of a scene costs its physics and observation only.

Scene ``i`` of a pool comes from its own generator, :func:`pool_rng` (``i``): the same N scenes in every env,
process and run with the same object kind, clutter and hand. Its bit generator is SFC64, not the PCG64 that
Gymnasium seeds ``np_random`` with, so that no integer seed (``env.reset(seed=s)`` without a pool) draws a
pool's scene and held-out evaluation seeds stay unseen (with PCG64, ``default_rng([POOL_ENTROPY, i])`` is the
generator of the integer seed ``POOL_ENTROPY + i * 2**32``).
The episode's own draws (which scene, Grasp v2's jittered start) come from the env's ``np_random`` as ever:
the same seed gives the same episode.

Entries are made on first draw (or all at once by :meth:`ScenePool.fill`) and kept in the env's process (no
disk); the FM2 maps are made with the entry, from its plan alone (the task's ``palm_arrival`` and fingertip
goals, which read the plan and nothing of an episode): about 4.7 MB each with the FM2 maps
(three fingers, measured on Grasp-v2 and ApproachGrasp-v3; 3.6 MB on Approach-v2), so ``N`` is bounded by
:data:`MAX_SCENE_POOL`. Evaluate without a pool: :mod:`fm2gym.baselines.evaluate` drops the option.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fm2gym.planner import Pregrasp
from fm2gym.scene import Scene

__all__ = ["MAX_SCENE_POOL", "POOL_ENTROPY", "PoolEntry", "ScenePool", "pool_rng"]

#: The most scenes a pool holds (about 4.7 GB of FM2 maps per env at this bound).
MAX_SCENE_POOL = 1000
#: The entropy of the pool's scenes' generators (:func:`pool_rng`).
POOL_ENTROPY = 0x5CE2E


def pool_rng(i: int) -> np.random.Generator:
    """The generator of a pool's scene ``i``: SFC64 from the seed sequence ``[POOL_ENTROPY, i]``."""
    return np.random.Generator(np.random.SFC64(np.random.SeedSequence([POOL_ENTROPY, int(i)])))


@dataclass(eq=False)
class PoolEntry:
    """One scene of a pool, the first stage of its plan and (made on first use) its FM2 feature maps."""

    scene: Scene
    pregrasp: Pregrasp
    fields: Any = None


class ScenePool:
    """``size`` scenes made by ``make(rng) -> (scene, pregrasp)`` from each scene's own generator, on first draw,
    with ``fields(pregrasp)`` (the env's FM2 maps) where given."""

    def __init__(
        self,
        size: int,
        make: Callable[[np.random.Generator], tuple[Scene, Pregrasp]],
        fields: Callable[[Pregrasp], Any] | None = None,
    ):
        self.size = int(size)
        self._make = make
        self._fields = fields
        self._entries: dict[int, PoolEntry] = {}

    def __len__(self) -> int:
        """How many of the pool's scenes have been made so far (0 before the first draw)."""
        return len(self._entries)

    def entry(self, i: int) -> PoolEntry:
        """Scene ``i`` (made now if it has not been)."""
        if not 0 <= i < self.size:
            raise IndexError(f"scene {i} is outside the pool of {self.size}")
        if i not in self._entries:
            scene, pre = self._make(pool_rng(i))
            self._entries[i] = PoolEntry(scene, pre, self._fields(pre) if self._fields else None)
        return self._entries[i]

    def draw(self, rng: np.random.Generator) -> PoolEntry:
        """A scene of the pool, uniformly drawn with ``rng`` (the env's ``np_random``)."""
        return self.entry(int(rng.integers(self.size)))

    def fill(self) -> None:
        """Make every scene of the pool now (before a timed run, say), rather than on first draw."""
        for i in range(self.size):
            self.entry(i)
