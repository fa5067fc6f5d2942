"""The planner's two entry points, the stages put together: :func:`plan_pregrasp` makes stages 1 and 2 (a
:class:`~fm2gym.planning.types.Pregrasp`, what an environment needs at reset) and :func:`plan_grasp` goes
on from there to the whole :class:`~fm2gym.planning.types.Plan`. World frame, metres, radians; plan steps
of ``PlannerConfig.dt`` seconds.
"""

from __future__ import annotations

import time

import numpy as np

from fm2gym.fm2 import NoPathError
from fm2gym.layouts import APPROACH_TILTS
from fm2gym.planning.grasp_choice import choose_palm_rotation
from fm2gym.planning.grasp_phase import grasp_phase, grasp_waves
from fm2gym.planning.laws import approach_laws
from fm2gym.planning.palm_path import palm_route
from fm2gym.planning.plan_metrics import law_metrics, plan_metrics
from fm2gym.planning.types import GraspPlanningError, Plan, PlannerConfig, Pregrasp
from fm2gym.scene import Scene

__all__ = ["approach_axes", "approach_tilts", "plan_grasp", "plan_pregrasp"]


def plan_pregrasp(scene: Scene, config: PlannerConfig | None = None) -> Pregrasp:
    """The contacts, the pre-grasp pose, the approach's FM2 waves and the approach phase of ``scene`` (the
    palm's FM2 path with the formation laws of eqs. 4-7): :func:`plan_grasp` goes on from there.

    Raises :class:`fm2gym.fm2.NoPathError` when the palm cannot reach the object (its start inside an
    obstacle, or the object enclosed), :class:`NoSwitchError` when the grey level at the leader never falls
    before the stop, and :class:`GraspPlanningError` when no contact set is feasible or the laws bring the
    hand into a solid. With several approach axes (:func:`approach_tilts`: the shelf's), the first that plans
    is taken; where none does, the first axis's refusal (the vertical's, of its kind) is raised with every
    axis's reason, ``"tilted N deg: ..."`` joined by ``" || "``, and the refusals in its ``axis_errors``.
    """
    cfg = config or PlannerConfig()
    tilts = approach_tilts(scene, cfg)
    errors = []
    for tilt, axis in zip(tilts, approach_axes(scene, tilts), strict=True):
        try:
            return _along_axis(scene, cfg, None if tilt == 0 else axis)  # untilted: the scene's own palm rotation
        except (NoPathError, GraspPlanningError) as err:
            if len(tilts) == 1:
                raise
            errors.append((err, f"tilted {np.degrees(tilt):.0f} deg: {err}"))
    refusal = type(errors[0][0])(" || ".join(why for _, why in errors))
    refusal.axis_errors = [err for err, _ in errors]
    raise refusal from errors[-1][0]


def approach_tilts(scene: Scene, cfg: PlannerConfig) -> tuple[float, ...]:
    """The tilts (rad) of the approach axes the planner tries for ``scene``, in order: ``cfg.approach_tilts``,
    or the layout's own (:data:`fm2gym.layouts.APPROACH_TILTS`) where that is None."""
    return cfg.approach_tilts if cfg.approach_tilts is not None else APPROACH_TILTS.get(scene.layout, (0.0,))


def approach_axes(scene: Scene, tilts: tuple[float, ...]) -> list[np.ndarray]:
    """The approach axes (unit vectors, world) for ``tilts`` (rad): the scene's approach tilted by each toward
    the palm start's side, along the object's horizontal axis (x or y, either way) nearest the bearing from the
    object's centre to the palm's start, so that the palm's other axis, along which the fingers close, can lie
    across the object's faces (:func:`fm2gym.planning.grasp_choice.choose_palm_rotation`)."""
    a = np.asarray(scene.approach, dtype=float)
    a = a / np.linalg.norm(a)
    to_start = np.asarray(scene.palm_start, dtype=float) - np.asarray(scene.object.position, dtype=float)
    sides = [s - (s @ a) * a for s in (scene.object.rotation[:, 0], scene.object.rotation[:, 1])]
    sides = [s / np.linalg.norm(s) for s in sides if np.linalg.norm(s) > 1e-9]
    if not sides:
        return [a.copy() for _ in tilts]
    side = max(sides, key=lambda s: abs(s @ to_start))
    side = side if side @ to_start >= 0 else -side
    return [np.cos(t) * a - np.sin(t) * side for t in tilts]


def _along_axis(scene: Scene, cfg: PlannerConfig, approach: np.ndarray | None) -> Pregrasp:
    """:func:`plan_pregrasp` along one approach axis (the scene's where None)."""
    spec = scene.hand
    timings: dict[str, float] = {}
    rot, contacts, tip_targets, standoff = choose_palm_rotation(scene, spec, cfg, timings, approach)
    axis = rot[:, 2]
    centre = np.asarray(scene.object.position)
    pregrasp = centre - standoff * axis
    route = palm_route(scene, spec, rot, pregrasp, cfg, timings)
    t0 = time.perf_counter()
    approach_rows = approach_laws(scene, spec, rot, route.grid, route.path, pregrasp, cfg)
    timings["approach_laws"] = time.perf_counter() - t0
    return Pregrasp(
        scene=scene,
        config=cfg,
        palm_rotation=rot,
        contacts=contacts.points,
        normals=contacts.normals,
        tip_targets=tip_targets,
        standoff=float(standoff),
        pregrasp=pregrasp,
        preshape=approach_rows.angles[-1].copy(),
        grid=route.grid,
        distance=route.distance,
        cspace=route.cspace,
        pre_approach=route.pre_approach,
        waves=route.waves,
        approach=approach_rows,
        timings=timings,
        sleeve=route.sleeve,
    )


def plan_grasp(scene: Scene, config: PlannerConfig | None = None, pregrasp: Pregrasp | None = None) -> Plan:
    """Plan the whole grasp of ``scene``: approach with the formation laws, then the precision grasp.

    ``pregrasp``, the first stage already made by :func:`plan_pregrasp` for this scene, is reused, with its
    config unless ``config`` is given (which must then be the same). Raises what :func:`plan_pregrasp`
    raises, and :class:`fm2gym.fm2.NoPathError` when a fingertip cannot reach its contact.
    """
    pre = _first_stage(scene, config, pregrasp)
    cfg = pre.config
    # The grasp: one FM2 path per fingertip inside its workspace, the palm fixed. The waves are the first
    # stage's (grasp_waves): an environment may have made them at reset.
    waves = grasp_waves(pre)
    timings = dict(pre.timings)
    finger_paths, angles, tip_rows = grasp_phase(pre, waves, timings)
    plan = _whole_plan(pre, finger_paths, angles, tip_rows)
    t0 = time.perf_counter()
    plan.metrics = plan_metrics(plan, cfg)
    plan.metrics.update(law_metrics(plan, pre.approach, cfg.approach_spacing), sleeve=pre.sleeve is not None)
    timings["metrics"] = time.perf_counter() - t0
    plan.metrics.update({f"time_{k}": v for k, v in timings.items()})
    plan.metrics["time_total"] = float(sum(timings.values()))
    return plan


def _first_stage(scene: Scene, config: PlannerConfig | None, pregrasp: Pregrasp | None) -> Pregrasp:
    """``pregrasp`` checked against ``scene`` and ``config``, or the first stage planned afresh."""
    if pregrasp is None:
        return plan_pregrasp(scene, config)
    pre = pregrasp
    if pre.scene is not scene and pre.scene != scene:
        raise ValueError("pregrasp was planned for another scene")
    if config is not None and config != pre.config:
        raise ValueError(f"pregrasp was planned with another config: {pre.config}, not {config}")
    return pre


def _whole_plan(pre: Pregrasp, finger_paths: list, grasp_angles: list, tip_rows: list) -> Plan:
    """The approach's rows and the grasp's (the palm at the pre-grasp pose) as one :class:`Plan`."""
    cfg, spec, app = pre.config, pre.scene.hand, pre.approach
    rot, palm_pre = pre.palm_rotation, pre.pregrasp
    n_grasp = len(grasp_angles)
    n_total = len(app.angles) + n_grasp
    palm_all = np.vstack([app.palm_positions, np.repeat(palm_pre[None], n_grasp, axis=0)])
    angles = np.concatenate([app.angles, np.stack(grasp_angles)])
    followers = spec.forward(angles, None, None).points @ rot.T + palm_all[:, None, None, :]
    return Plan(
        first_stage=pre,
        times=np.arange(n_total) * cfg.dt,
        palm_positions=palm_all,
        angles=angles,
        phase=np.concatenate([app.phase, np.full(n_grasp, "grasp")]),
        followers=followers,
        palm_path=app.palm_path,
        finger_paths=finger_paths,
        leader_grey=np.concatenate([app.leader_grey, np.full(n_grasp, app.leader_grey[-1])]),
        leader_grey_gradient=np.concatenate([app.leader_grey_gradient, np.zeros(n_grasp)]),
        tip_grey=np.concatenate([app.tip_grey, np.array(tip_rows)]),
    )
