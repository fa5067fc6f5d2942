"""The planner's data: its settings, its refusals and what each stage hands on; lengths in metres, angles
in radians, times in seconds.

:class:`PlannerConfig` holds the settings; :class:`Approach` is the approach phase as the formation laws
made it, :class:`Pregrasp` the first stage (contacts, pre-grasp pose, the approach's grid, waves and laws)
and :class:`Plan` the whole grasp, one row per step. :class:`GraspPlanningError` and :class:`NoSwitchError`
are the planner's refusals. The bottom of :mod:`fm2gym.planning`: it imports none of the package's other
modules.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import numpy as np

from fm2gym import fm2
from fm2gym.grid import VoxelGrid
from fm2gym.scene import Scene

__all__ = [
    "LAWS_WALLS",
    "MAX_APPROACH_TILTS",
    "PAPER_ROUTE_TURN",
    "PATH_METHODS",
    "PHASES",
    "STOPS",
    "Approach",
    "GraspPlanningError",
    "NoSwitchError",
    "Plan",
    "PlannerConfig",
    "Pregrasp",
]

#: The plan's phases, in order: the approach's two stages and the grasp.
PHASES = ("open", "close", "grasp")
#: The palm's path planners of :class:`PlannerConfig` (``path_method``): the paper's FM2 and plain FM.
PATH_METHODS = ("fm2", "fm")
#: The approach's stops of :class:`PlannerConfig` (``stop``): the route's end at the pre-grasp pose, or the
#: grey level's crossing of the stop value along a route that runs on toward the object.
STOPS = ("pregrasp", "grey_level")
#: The walls of the laws' map of :class:`PlannerConfig` (``laws_walls``): the approach grid's box's, or the
#: scene's own solids alone.
LAWS_WALLS = ("box", "scene")
#: The bound on the turns of :meth:`PlannerConfig.paper_route` (rad, 25 deg between 4 mm pieces): it keeps the
#: palm's rows within 45 deg (BENCHMARKS.md, "The route's turns").
PAPER_ROUTE_TURN = float(np.radians(25))
#: The most approach axes :class:`PlannerConfig` (``approach_tilts``) may have the planner try: each costs a
#: first stage's planning where the ones before it fail.
MAX_APPROACH_TILTS = 8


class GraspPlanningError(ValueError):
    """No feasible precision grasp: no contact set is reachable from a collision-free palm stand-off."""


class NoSwitchError(GraspPlanningError):
    """The paper's switch never fired: the grey level at the leader did not fall before the stop."""


def _real(v) -> bool:
    """Whether ``v`` is a real number (a bool is not)."""
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


@dataclass(frozen=True)
class PlannerConfig:
    """Planner settings; lengths in metres, angles in radians.

    ``approach_spacing`` and ``grasp_spacing`` are the cell sizes of the approach grid and of the fingers'
    grids; ``saturation`` the distance beyond which the palm path's velocity map is 1. ``laws_saturation``
    is the same for the laws' map (:func:`fm2gym.formation.laws_map`, the grey level at the leader that
    drives eqs. 4-7), and ``tip_saturation`` for the fingertips' map (:func:`fm2gym.formation.tip_map`,
    whose grey level stops each finger's closing). ``k1`` and ``k2`` are the closing gains of eqs. (6)-(7)
    (rad per unit of grey level). ``palm_step`` and ``close_step`` are the palm's advance per plan step
    while the hand opens and while it closes, and ``dt`` the time of one step. ``grasp_saturation`` is the
    saturation of the fingertips' FM2 maps in the grasp phase, ``tip_step`` the longest fingertip's advance
    per grasp step (the others arrive with it) and ``contact_tol`` the fingertip gap to the object (m) at
    which the grey level says a contact is reached. ``standoff_step`` is the resolution of the stand-off
    scan (the thumb's feasible stand-offs can span under a millimetre) and ``margin`` the room around the
    scene. ``sleeve_length`` is the length of the approach sleeve above the palm's FM2 goal (0: none), a tube
    of walls around the approach axis, open at its far end, that the palm's FM2 path enters and follows so
    that it meets the final straight stretch to the pre-grasp pose at a small turn (see
    :func:`fm2gym.planning.palm_path.sleeve_walls`). ``feature_spacing`` and ``feature_extent`` are the cell size
    and half width (m) of the fingertips' grid of the environments' FM2 fields (:mod:`fm2gym.fields`),
    centred on the object. ``path_method`` is the palm's path planner: ``"fm2"`` (the paper's, the default)
    or ``"fm"`` (plain Fast Marching, the same grid at uniform speed: the shortest path, for comparisons; the
    laws' and the fingertips' maps are the same either way). ``route_max_turn`` (rad, in (0, pi), or None:
    the default, no bound) bounds the turn between successive ``palm_step``-long pieces of the palm's FM2
    path, relaxing it where it turns more sharply (:mod:`fm2gym.planning.route_turns`); 25 deg keeps every
    turn of the palm's rows within 45 deg on the layouts' scenes (BENCHMARKS.md, "The route's turns"). The bound
    is kept where the relaxation can keep it within free cells and ``MAX_RELAX_SWEEPS`` sweeps (about 1 ms a
    plan at 25 deg; seconds for a bound of a fraction of a degree); ``plan.metrics["max_turn_deg"]`` says what
    the rows turn.
    ``stop`` is how the approach ends: ``"pregrasp"`` (the default) the leader's route ends at the pre-grasp
    pose, where the laws' grey level equals the stop value, so the stop is the route's last row;
    ``"grey_level"`` (the paper's reading) the route runs on past it along the approach axis to the object's
    centre and the approach stops where the grey level at the leader first reaches the stop value, located
    within its step (:func:`fm2gym.planning.laws.crossing`), its distance from the pre-grasp pose
    ``Approach.stop_error`` (m); a stop further than one ``close_step`` from the pose is refused, and the
    grasp phase starts from the pose itself (the palm's last row moves by the stop's error).
    ``laws_walls`` is what the laws' map measures the distance to besides the scene's solids: ``"box"`` (the
    default) also the floor and sides of the approach grid's box, which the palm's start bounds
    (:func:`fm2gym.formation.laws_map`; docs/planner-notes.md, "The laws' map and its walls"); ``"scene"`` the
    scene's own solids alone (the table, the layout's walls, the clutter and the object).
    ``approach_tilts`` (rad, each in [0, pi/2), at most :data:`MAX_APPROACH_TILTS`) are the approach axes the
    planner tries in order, the first whose grasp, route and laws are all feasible taken: the scene's approach
    (vertical) tilted by each toward the palm start's side
    (:func:`fm2gym.planning.pipeline.approach_axes`); None (the default) takes the layout's own,
    :data:`fm2gym.layouts.APPROACH_TILTS` (the vertical approach alone, the paper's, on every layout but the
    shelf).
    """

    approach_spacing: float = 0.015
    grasp_spacing: float = 0.004
    saturation: float = 0.06
    laws_saturation: float = 0.15
    tip_saturation: float = 0.04
    k1: float = 1.0
    k2: float = 1.0
    palm_step: float = 0.004
    close_step: float = 0.002
    dt: float = 0.02
    grasp_saturation: float = 0.02
    tip_step: float = 0.0008
    contact_tol: float = 0.0005
    standoff_step: float = 0.0005
    margin: float = 0.05
    sleeve_length: float = 0.06
    feature_spacing: float = 0.008
    feature_extent: float = 0.1
    path_method: str = "fm2"
    route_max_turn: float | None = None
    stop: str = "pregrasp"
    laws_walls: str = "box"
    approach_tilts: tuple[float, ...] | None = None

    @classmethod
    def paper_route(cls, **settings) -> PlannerConfig:
        """The settings with the palm's route as the paper draws it (and ``settings`` besides): its turns bounded
        (``route_max_turn``, :data:`PAPER_ROUTE_TURN`), the stop read on the grey level (``stop``) and the laws'
        map made from the scene's own solids (``laws_walls``)."""
        return cls(**{"route_max_turn": PAPER_ROUTE_TURN, "stop": "grey_level", "laws_walls": "scene", **settings})

    def __post_init__(self):
        positive = (
            "approach_spacing",
            "grasp_spacing",
            "saturation",
            "laws_saturation",
            "tip_saturation",
            "palm_step",
            "close_step",
            "grasp_saturation",
            "tip_step",
            "contact_tol",
            "standoff_step",
            "feature_spacing",
            "feature_extent",
        )
        for name in positive + ("dt", "margin"):
            v = getattr(self, name)
            if not (_real(v) and np.isfinite(v) and v > 0):
                raise ValueError(f"PlannerConfig.{name} must be positive, got {v!r}")
        if not (_real(self.sleeve_length) and np.isfinite(self.sleeve_length) and self.sleeve_length >= 0):
            raise ValueError(f"PlannerConfig.sleeve_length must be a length >= 0 (m), got {self.sleeve_length!r}")
        for name in ("k1", "k2"):
            v = getattr(self, name)
            if not (_real(v) and np.isfinite(v) and v >= 0):
                raise ValueError(f"PlannerConfig.{name} must be a non-negative gain (rad per unit W), got {v!r}")
        turn = self.route_max_turn
        if turn is not None and not (_real(turn) and 0 < turn < np.pi):
            raise ValueError(
                f"PlannerConfig.route_max_turn must be an angle in (0, pi) rad, or None for no bound, got {turn!r}"
            )
        if not (isinstance(self.laws_walls, str) and self.laws_walls in LAWS_WALLS):
            raise ValueError(f"PlannerConfig.laws_walls must be one of {LAWS_WALLS}, got {self.laws_walls!r}")
        if not (isinstance(self.stop, str) and self.stop in STOPS):
            raise ValueError(f"PlannerConfig.stop must be one of {STOPS}, got {self.stop!r}")
        tilts = self.approach_tilts
        if tilts is not None:
            if isinstance(tilts, list):
                object.__setattr__(self, "approach_tilts", tilts := tuple(tilts))  # hashable, as every setting
            if not (
                isinstance(tilts, tuple)
                and 1 <= len(tilts) <= MAX_APPROACH_TILTS
                and all(_real(t) and 0 <= t < np.pi / 2 for t in tilts)
            ):
                raise ValueError(
                    f"PlannerConfig.approach_tilts must be None (the layout's own) or 1 to {MAX_APPROACH_TILTS} "
                    f"angles in [0, pi/2) rad, got {tilts!r}"
                )
        if not (isinstance(self.path_method, str) and self.path_method in PATH_METHODS):
            raise ValueError(f"PlannerConfig.path_method must be one of {PATH_METHODS}, got {self.path_method!r}")


@dataclass(eq=False)
class Approach:
    """The approach phase as the formation laws made it, one row per plan step: ``palm_positions`` (N, 3),
    ``angles`` (N, F, 3; rad), ``phase`` (N,) "open" or "close", ``leader_grey`` (N,) and
    ``leader_grey_gradient`` (N,; 1/m) the laws' map at the leader and its gradient along the motion,
    ``tip_grey`` (N, F) the fingertips' map at each fingertip, at the row's angles and the least over the
    final straight stretch's palm poses (where the fingertips will be). ``switch_step`` is the first "close" row (the
    paper's rule: the first negative gradient) and ``stop_step`` the last row (the grey level at the leader
    reached ``stop_grey``, the stop the workspace analysis gives), ``stop_error`` (m) the stop's signed
    distance past the pre-grasp pose along the approach axis (0 where the route ends there: ``PlannerConfig.stop``)
    and ``palm_path`` the leader's FM2 path."""

    palm_positions: np.ndarray
    angles: np.ndarray
    phase: np.ndarray
    leader_grey: np.ndarray
    leader_grey_gradient: np.ndarray
    tip_grey: np.ndarray
    switch_step: int
    stop_step: int
    stop_grey: float
    palm_path: fm2.PlannedPath
    stop_error: float = 0.0


@dataclass(eq=False)
class Pregrasp:
    """The plan's first stage and the approach phase: what an environment needs at reset.

    ``palm_rotation`` (3, 3) the palm's fixed orientation; ``contacts`` and ``normals`` (F, 3, world; normals
    inward), ``tip_targets`` (F, 3) the fingertip centres at contact, ``pregrasp`` the palm's pre-grasp
    position, ``standoff`` (m) its distance behind the object's centre and ``preshape`` (F, 3; rad) the angles
    the approach's laws end at. ``grid`` is the scene grid of the approach with ``distance`` (m) to the scene's
    solids and ``cspace`` the open hand's configuration-space obstacles; ``waves`` the FM2 waves on it toward
    ``pre_approach``, the palm's FM2 goal above the pre-grasp pose; ``approach`` the laws' rows
    (:class:`Approach`), made with the approach ``sleeve``'s walls added to ``cspace`` (None where the route
    goes without: the palm starts in them or they wall it off). ``config`` is the planner's settings and
    ``timings`` the seconds per stage. ``grasp_waves`` holds the grasp phase's fingertip waves
    (:func:`fm2gym.planning.grasp_phase.grasp_waves`, made on first use: by the environment's features or by
    :func:`fm2gym.planner.plan_grasp`).
    """

    scene: Scene
    config: PlannerConfig
    palm_rotation: np.ndarray
    contacts: np.ndarray
    normals: np.ndarray
    tip_targets: np.ndarray
    standoff: float
    pregrasp: np.ndarray
    preshape: np.ndarray
    grid: VoxelGrid
    distance: np.ndarray
    cspace: np.ndarray
    pre_approach: np.ndarray
    waves: fm2.Waves
    approach: Approach
    timings: dict[str, float] = field(default_factory=dict)
    sleeve: np.ndarray | None = None
    grasp_waves: list | None = None


@dataclass
class Plan:
    """A kinematic grasp plan, one row per step of ``dt`` seconds, and the first stage it went on from.

    ``palm_positions`` (N, 3); ``angles`` (N, F, 3) in radians; ``phase`` (N,) of "open", "close" (the
    approach's two stages) and "grasp"; ``followers`` (N, F, 4, 3) every joint and fingertip in the world.
    What the laws read: ``leader_grey`` (N,) the grey level at the leader on the laws' map,
    ``leader_grey_gradient`` (N,; 1/m) its gradient along the leader's motion (0 where the palm stands
    still), ``tip_grey`` (N, F) each fingertip's on the fingertips' map (the approach: at the step's angles,
    the least over the final straight stretch's palm poses, where the fingertips will be) and on its
    contact's map (the grasp). ``first_stage`` is the :class:`Pregrasp` it was planned from (the scene, the
    settings, the contacts and the pre-grasp pose, the approach's grid, maps and waves), whose scene,
    ``config``, ``palm_rotation``, ``contacts``, ``normals`` (inward), ``tip_targets``, ``pregrasp`` and
    ``standoff`` the plan shows as its own. ``metrics`` holds the path and grasp measures and the planning
    time per stage (s).
    """

    first_stage: Pregrasp
    times: np.ndarray
    palm_positions: np.ndarray
    angles: np.ndarray
    phase: np.ndarray
    followers: np.ndarray
    palm_path: fm2.PlannedPath
    finger_paths: list[np.ndarray]
    leader_grey: np.ndarray | None = None
    leader_grey_gradient: np.ndarray | None = None
    tip_grey: np.ndarray | None = None
    metrics: dict[str, float | str | bool] = field(default_factory=dict)

    # The first stage's results, as the plan's own.
    scene = property(lambda self: self.first_stage.scene)
    config = property(lambda self: self.first_stage.config)
    palm_rotation = property(lambda self: self.first_stage.palm_rotation)
    contacts = property(lambda self: self.first_stage.contacts)
    normals = property(lambda self: self.first_stage.normals)
    tip_targets = property(lambda self: self.first_stage.tip_targets)
    pregrasp = property(lambda self: self.first_stage.pregrasp)
    standoff = property(lambda self: self.first_stage.standoff)

    @property
    def n_steps(self) -> int:
        return len(self.times)

    def phase_slice(self, name: str) -> slice:
        idx = np.nonzero(self.phase == name)[0]
        return slice(int(idx[0]), int(idx[-1]) + 1) if len(idx) else slice(0, 0)
