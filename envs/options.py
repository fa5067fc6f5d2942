"""The environment's options: one frozen dataclass that checks itself, as :class:`fm2gym.planner.PlannerConfig`
does, so that :class:`~fm2gym.envs.grasp_env.FM2GraspEnv` composes parts from values known to be valid.

Units: metres, seconds and radians, except the camera's angles (degrees, as PyBullet takes them) and the
render size (pixels).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from fm2gym.envs.rewards import REWARDS, Reward
from fm2gym.envs.scene_pool import MAX_SCENE_POOL
from fm2gym.envs.tasks import TASKS, Task

from fm2gym.hand import HandSpec, resolve_hand
from fm2gym.layouts import LAYOUTS
from fm2gym.planner import PlannerConfig
from fm2gym.scene import MAX_CLUTTER, OBJECT_KINDS

__all__ = ["EnvOptions", "FEATURES", "MAX_PATCH_SIZE", "MAX_RENDER_SIZE", "RENDER_MODES"]

FEATURES = ("fm2", "none")
MAX_PATCH_SIZE = 15  # cells per side of the observation's velocity-map patch (patch_size**3 values)
MAX_RENDER_SIZE = 4096  # pixels per side of a rendered frame
RENDER_MODES = ("rgb_array", "human")


@dataclass(frozen=True)
class EnvOptions:
    """Every option of :class:`~fm2gym.envs.grasp_env.FM2GraspEnv` (its docstring says what each does).

    ``distance_threshold`` and ``contact_tolerance`` are None for the task's own (its class attributes of those
    names: 0.01 m, 4 mm in Grasp v2). ``task``, ``hand`` and ``reward_type`` accept a registered name or an instance (a
    :class:`~fm2gym.envs.tasks.Task`, a :class:`~fm2gym.hand.HandSpec`, a :class:`~fm2gym.envs.rewards.Reward`);
    :meth:`task_for`, :attr:`hand_spec` and :meth:`reward_for` resolve them for the env's ``version``;
    ``planner`` is None (``PlannerConfig()``), ``"paper_route"`` (:meth:`PlannerConfig.paper_route`), a
    :class:`~fm2gym.planner.PlannerConfig` or a dict of its settings, and :attr:`planner_config` resolves it. A bad
    value raises ``ValueError`` naming the option, the value and what was expected.
    """

    task: str | Task = "grasp"
    object: str = "random"
    hand: str | HandSpec = "three_finger"
    clutter: int = 0
    layout: str = "table"
    features: str = "fm2"
    reward_type: str | Reward = "sparse"
    patch_size: int = 3
    patch_spacing: float = 0.02
    palm_speed: float = 0.2
    joint_step: float = 0.1
    distance_threshold: float | None = None
    palm_tolerance: float = 0.01
    contact_tolerance: float | None = None
    gamma: float = 0.99
    render_mode: str | None = None
    render_width: int = 480
    render_height: int = 360
    camera_distance: float = 0.45
    camera_yaw: float = 45.0
    camera_pitch: float = -30.0
    camera_target: Sequence[float] | None = None
    version: int = 1
    scene_pool: int = 0
    planner: PlannerConfig | dict | str | None = None

    def __post_init__(self):
        self._check_parts()
        self._check_counts()
        self._check_rendering()
        self._check_positive()
        for name in ("patch_spacing", "palm_speed", "joint_step", "palm_tolerance"):
            object.__setattr__(self, name, float(getattr(self, name)))
        for name in ("distance_threshold", "contact_tolerance"):  # None: the task's own
            if getattr(self, name) is not None:
                object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "gamma", float(self.gamma))
        for name in ("clutter", "patch_size", "version", "render_width", "render_height", "scene_pool"):
            object.__setattr__(self, name, int(getattr(self, name)))

    def _check_parts(self) -> None:
        """The task, hand, object, layout, features, reward and planner: names they know, and versions they
        have."""
        if not isinstance(self.task, Task) and not (isinstance(self.task, str) and self.task in TASKS):
            raise ValueError(f"task must be one of {tuple(TASKS)} or a fm2gym.envs.tasks.Task, got {self.task!r}")
        resolve_hand(self.hand)
        if self.object != "random" and self.object not in OBJECT_KINDS:
            raise ValueError(f"object must be one of {OBJECT_KINDS + ('random',)}, got {self.object!r}")
        if self.layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {LAYOUTS}, got {self.layout!r}")
        if self.features not in FEATURES:
            raise ValueError(f"features must be one of {FEATURES}, got {self.features!r}")
        if not isinstance(self.reward_type, Reward) and not (
            isinstance(self.reward_type, str) and self.reward_type in REWARDS
        ):
            raise ValueError(f"reward_type must be one of {tuple(REWARDS)}, got {self.reward_type!r}")
        known = sorted({v for reg in (TASKS, REWARDS) for versions in reg.values() for v in versions})
        if not (_whole(self.version) and self.version in known):
            raise ValueError(f"version must be one of {tuple(known)} (the env's Versions), got {self.version!r}")
        self.task_for(self.version)
        self.reward_for(self.version)
        planner = self.planner
        paper = isinstance(planner, str) and planner == "paper_route"
        if not (planner is None or paper or isinstance(planner, (PlannerConfig, dict))):
            raise ValueError(
                "planner must be None, 'paper_route', a fm2gym.planner.PlannerConfig or a dict of its settings, "
                f"got {planner!r}"
            )
        if isinstance(planner, dict):
            from dataclasses import fields

            known = {f.name for f in fields(PlannerConfig)}
            unknown = sorted(map(repr, set(planner) - known))
            if unknown:
                raise ValueError(f"planner has no setting {unknown[0]}: PlannerConfig's are {sorted(known)}")
        try:
            self.planner_config  # noqa: B018 - PlannerConfig checks the settings' values now
        except (TypeError, ValueError) as err:
            raise ValueError(f"planner: {err}") from None

    def _check_counts(self) -> None:
        """The obstacles, the patch's cells, the scene pool and the discount: whole numbers and a factor within
        their bounds."""
        if not _whole(self.clutter) or not 0 <= self.clutter <= MAX_CLUTTER:
            raise ValueError(f"clutter must be a whole number of obstacles in [0, {MAX_CLUTTER}], got {self.clutter!r}")
        if not _whole(self.patch_size) or not 1 <= self.patch_size <= MAX_PATCH_SIZE:
            raise ValueError(
                f"patch_size must be a whole number of cells in [1, {MAX_PATCH_SIZE}], got {self.patch_size!r}"
            )
        check_scene_pool(self.scene_pool)
        if not (_real(self.gamma) and 0 <= self.gamma <= 1):
            raise ValueError(f"gamma must be a discount factor in [0, 1], got {self.gamma!r}")

    def _check_rendering(self) -> None:
        """The render mode, frame size (pixels) and camera (m, deg), before PyBullet sees them."""
        if self.render_mode is not None and self.render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be one of {list(RENDER_MODES)} or None, got {self.render_mode!r}")
        for name in ("render_width", "render_height"):
            v = getattr(self, name)
            if not _whole(v) or not 1 <= v <= MAX_RENDER_SIZE:
                raise ValueError(f"{name} must be a whole number of pixels in [1, {MAX_RENDER_SIZE}], got {v!r}")
        if not (_real(self.camera_distance) and self.camera_distance > 0):
            raise ValueError(f"camera_distance must be a positive distance (m), got {self.camera_distance!r}")
        for name in ("camera_yaw", "camera_pitch"):
            if not _real(getattr(self, name)):
                raise ValueError(f"{name} must be a finite angle (deg), got {getattr(self, name)!r}")
        target = self.camera_target
        if target is not None and not (np.shape(target) == (3,) and all(map(_real, target))):
            raise ValueError(f"camera_target must be None or three finite coordinates (m), got {target!r}")
        if (
            self.render_mode == "human"
            and sys.platform.startswith("linux")
            and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
        ):
            raise ValueError("render_mode='human' needs a display, and DISPLAY is not set: use 'rgb_array'")

    def _check_positive(self) -> None:
        """The speeds, steps and tolerances (m, m/s, rad): positive finite numbers (None: the task's own)."""
        for name in (
            "patch_spacing",
            "palm_speed",
            "joint_step",
            "distance_threshold",
            "palm_tolerance",
            "contact_tolerance",
        ):
            v = getattr(self, name)
            if v is None and name in ("distance_threshold", "contact_tolerance"):
                continue
            if not (_real(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v!r}")

    @property
    def planner_config(self) -> PlannerConfig:
        """The planner's settings: ``planner`` resolved (its checks are :class:`PlannerConfig`'s)."""
        if self.planner is None:
            return PlannerConfig()
        if isinstance(self.planner, PlannerConfig):
            return self.planner
        if isinstance(self.planner, dict):
            return PlannerConfig(**self.planner)
        return PlannerConfig.paper_route()

    @property
    def hand_spec(self) -> HandSpec:
        """The hand: the registered one of that name, or the spec given."""
        return resolve_hand(self.hand)

    def task_for(self, version: int) -> Task:
        """A fresh task of ``version``; an instance given as ``task`` is used as it is: its class is its version
        (e.g. :class:`~fm2gym.envs.tasks.ApproachV2` for version 2's palm features)."""
        if isinstance(self.task, Task):
            return self.task
        return _of_version(TASKS, "task", self.task, version)()

    def reward_for(self, version: int) -> Reward:
        """The reward of ``version``; an instance given as ``reward_type`` is used as it is (its class is its
        version)."""
        if isinstance(self.reward_type, Reward):
            return self.reward_type
        return _of_version(REWARDS, "reward_type", self.reward_type, version)()


def _of_version(registry: dict[str, dict[int, type]], option: str, name: str, version) -> type:
    """The class of ``registry[name]`` for env ``version``; a version it does not have is a ValueError."""
    versions = registry[name]
    if not (_whole(version) and version in versions):
        raise ValueError(
            f"version must be one of {tuple(versions)} for {option} {name!r} (the env's Versions), got {version!r}"
        )
    return versions[version]


def _whole(v) -> bool:
    """Whether ``v`` is an integer (a bool is not)."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def _real(v) -> bool:
    """Whether ``v`` is a finite real number (a bool is not)."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and bool(np.isfinite(v))


def check_scene_pool(value) -> None:
    """A ValueError unless ``value`` is a whole number of scenes for ``scene_pool``, 0 to :data:`MAX_SCENE_POOL`."""
    if not _whole(value) or not 0 <= value <= MAX_SCENE_POOL:
        raise ValueError(
            f"scene_pool must be a whole number of scenes in [0, {MAX_SCENE_POOL}] (0: a new scene every "
            f"episode), got {value!r}"
        )
