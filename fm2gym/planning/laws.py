"""Stage 2's formation laws (the paper's section III-B, eqs. 4-7): the fingers driven along the leader's route.

The leader (the palm centre) follows its route, the FM2 path (:mod:`fm2gym.planning.palm_path`) and then
the approach axis straight down onto the pre-grasp pose, and the laws of :mod:`fm2gym.formation` move the
fingers from the grey level ``W`` of the laws' map at the leader (the scene's solids and the environment's
walls): :func:`opening` applies eqs. (4)-(5) while ``W`` does not fall; the first negative gradient (the
switch) hands over to :func:`closing`, eqs. (6)-(7), which closes each finger until its fingertip's grey
level passes its maximum; :func:`stop_row` ends the approach where ``W`` at the leader reaches its value at
the pre-grasp pose (the stand-off of the workspace analysis): the route's end, or with
``PlannerConfig.stop="grey_level"`` the crossing (:func:`crossing`) on a route that runs on toward the object;
:func:`check_stop` refuses an approach that never switched or stopped away from the pose. Lengths in
metres, angles in radians, grey levels in [0, 1].

The rows are read in batches, row for row what a step-by-step reading gives (the same arithmetic per point):
the leader's route and grey level do not depend on the fingers, so each stage's are read at once; while
closing, the rows up to the next fingertip that passes its maximum are read at once.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fm2gym import formation
from fm2gym.hand import HandSpec
from fm2gym.metrics import arc_lengths
from fm2gym.planning.hand_clearance import hand_clearance
from fm2gym.planning.types import Approach, GraspPlanningError, NoSwitchError, PlannerConfig

__all__ = [
    "LeaderRoute",
    "Rows",
    "approach_laws",
    "check_stop",
    "closing",
    "crossing",
    "leader_route",
    "opening",
    "stop_row",
]


@dataclass(eq=False)
class LeaderRoute:
    """The leader's route and the maps the laws read along it: ``points`` (R, 3) the FM2 path and the
    pre-grasp pose (and, with ``PlannerConfig.stop="grey_level"``, the object's centre the route runs on to),
    ``arc`` (R,) their arc lengths (m), ``end`` the last and ``pose_arc`` the pose's; ``w_leader`` the laws' map and
    ``stop_grey`` its value at the pre-grasp pose; ``stretch`` (S, 3) palm poses along the final straight
    stretch (5 mm apart or a little more) and ``final_grey`` the fingertips' map there, for the hand ``spec``
    turned by ``rot``."""

    spec: HandSpec
    rot: np.ndarray
    points: np.ndarray
    arc: np.ndarray
    end: float
    w_leader: Callable[[np.ndarray], np.ndarray]
    stop_grey: float
    stretch: np.ndarray
    final_grey: Callable[[np.ndarray], np.ndarray]
    pose_arc: float

    def leader(self, s: float, step: float):
        """From arc length ``s`` to the route's end, ``step`` (m) at a time: the steps, their arc lengths, the
        leader's points and ``W`` there."""
        ds, s_rows = [], []
        while s < self.end:
            ds.append(min(step, self.end - s))
            s += ds[-1]
            s_rows.append(s)
        ds, s_rows = np.array(ds), np.array(s_rows)
        pts = np.stack([np.interp(s_rows, self.arc, self.points[:, k]) for k in range(3)], axis=-1).reshape(-1, 3)
        return ds, s_rows, pts, self.w_leader(pts)

    def point(self, s: float) -> np.ndarray:
        """The route's point at arc length ``s`` (m)."""
        return np.array([np.interp(s, self.arc, self.points[:, k]) for k in range(3)])

    def tip_grey(self, qs: np.ndarray) -> np.ndarray:
        """Each fingertip's least grey level over the stretch's palm poses, for angles (K, F, 3): (K, F)."""
        tips = self.spec.fingertips(qs, np.zeros(3), self.rot)[:, None] + self.stretch[None, :, None, :]  # (K, S, F, 3)
        return self.final_grey(tips).min(axis=1)  # each angle set's (S, F) fingertips, one query each


@dataclass(eq=False)
class Rows:
    """The approach's rows as the laws make them: the leader's points ``p``, the angles ``q``, the stage, ``W``
    at the leader and its gradient along the motion (1/m), and each fingertip's grey level ``tips``."""

    p: list
    q: list
    stage: list
    w: list
    grad: list
    tips: list = field(default_factory=list)


def leader_route(scene, spec, rot, grid, palm_path, pregrasp, cfg: PlannerConfig) -> LeaderRoute:
    """The leader's route (the FM2 path, then the approach axis to the pre-grasp pose, and on to the object's
    centre with ``PlannerConfig.stop="grey_level"``) with the laws' map on
    ``grid``'s box and the fingertips' map along the final straight stretch. Raises
    :class:`GraspPlanningError` when the route is not finite."""
    route = np.vstack([palm_path.points, pregrasp[None]])
    if cfg.stop == "grey_level":  # on past the pose toward the object: the grey level says where to stop
        route = np.vstack([route, np.asarray(scene.object.position, dtype=float)[None]])
    arc = arc_lengths(route)
    w_leader = formation.laws_map(scene, grid.lower, grid.upper, cfg.laws_saturation, cfg.laws_walls == "box")
    radii = np.array([f.radius for f in spec.fingers])
    stop_grey = float(w_leader(pregrasp))

    # The fingertips' grey level is read where the fingertips will be at the stop, with the palm at the
    # pre-grasp pose: closing climbs toward each fingertip's local maximum there, so the pre-shape the palm
    # carries down is safe where the approach ends (see fm2gym.formation).
    # Along the final straight stretch too (palm poses 5 mm apart or a little more), where the fingertips pass
    # the object's widest part.
    seg = pregrasp - palm_path.points[-1]
    stretch = pregrasp - np.outer(np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(seg) / 0.005) + 1)), seg)
    final_grey = formation.tip_map(scene, stretch[None, :, None, :], rot, radii, cfg.tip_saturation)

    end = float(arc[-1])
    if not np.isfinite(end):
        raise GraspPlanningError(f"the leader's route is not finite (length {end}): no approach to follow")
    pose_arc = float(arc[len(palm_path.points)])  # the pre-grasp pose's, the end or (grey_level) before it
    return LeaderRoute(spec, rot, route, arc, end, w_leader, stop_grey, stretch, final_grey, pose_arc)


def approach_laws(scene, spec, rot, grid, palm_path, pregrasp, cfg) -> Approach:
    """The leader along its route (the FM2 path, then the approach axis to the pre-grasp pose) with the
    formation laws: eqs. (4)-(5) while the grey level at the leader does not fall, eqs. (6)-(7) from the
    first step at which it falls, each finger until its fingertip's grey level passes its maximum, and the
    stop where the grey level at the leader reaches its value at the pre-grasp pose (the workspace
    analysis's stand-off)."""
    route = leader_route(scene, spec, rot, grid, palm_path, pregrasp, cfg)
    q = np.asarray(scene.start_angles, dtype=float)
    w0 = float(route.w_leader(route.points[0]))
    rows = Rows([route.points[0]], [q], ["open"], [w0], [0.0])
    switch_step = None
    q, switch = opening(route, spec, cfg, rows, q)
    if cfg.stop == "grey_level" and switch is not None and switch[0] > route.pose_arc:  # past the pose: too late
        switch = None
    if switch is not None:
        switch_step = len(rows.p)
        closing(route, spec, cfg, rows, q, switch)
    stop_error = check_stop(rows, switch_step, route.stop_grey, pregrasp, rot[:, 2], cfg)
    pos, ang, ph, wl, gl, tg = map(np.array, (rows.p, rows.q, rows.stage, rows.w, rows.grad, rows.tips))
    clear = hand_clearance(spec, scene, pos, rot, ang)
    if clear.min() <= 0:
        k = int(np.argmin(clear))
        raise GraspPlanningError(
            f"the approach's laws bring the hand {-clear[k] * 1000:.1f} mm into a solid at step {k} ({ph[k]} stage)"
        )
    return Approach(
        pos, ang, ph, wl, gl, tg, int(switch_step), len(rows.p) - 1, route.stop_grey, palm_path, stop_error=stop_error
    )


def opening(route: LeaderRoute, spec: HandSpec, cfg: PlannerConfig, rows: Rows, q: np.ndarray):
    """Opening, eqs. (4)-(5), ``palm_step`` at a time from the route's start, until the first negative
    gradient of ``W`` along the motion (the switch): the rows appended to ``rows`` with their fingertips'
    grey levels. Returns the angles at the last opening row and the switch's step (its arc length, leader
    point (1, 3), ``W``, gradient and the arc length of the row before it), or None where ``W`` never falls."""
    ds, s_open, p_open, w_open = route.leader(0.0, cfg.palm_step)
    if not len(s_open):
        rows.tips = list(route.tip_grey(q[None]))
        return q, None
    grads = np.diff(np.concatenate([[rows.w[0]], w_open])) / ds
    falls = np.nonzero(grads < -1e-9)[0]
    n_open = int(falls[0]) if len(falls) else len(s_open)
    for k in range(n_open):
        q = formation.opening_step(spec, q, float(w_open[k]))
        rows.p.append(p_open[k])
        rows.q.append(q)
        rows.stage.append("open")
        rows.w.append(float(w_open[k]))
        rows.grad.append(float(grads[k]))
    rows.tips = list(route.tip_grey(np.array(rows.q)))
    if not len(falls):
        return q, None
    k = n_open
    return q, (float(s_open[k]), p_open[k : k + 1], w_open[k], grads[k], float(s_open[k - 1]) if k else 0.0)


def closing(route: LeaderRoute, spec: HandSpec, cfg: PlannerConfig, rows: Rows, q: np.ndarray, switch) -> None:
    """Closing, eqs. (6)-(7): the switch's step (at the opening's step length), then ``close_step`` steps
    until ``W`` at the leader reaches the stop (:func:`stop_row`); each finger closes until its fingertip's
    grey level passes its maximum, then holds. The rows appended to ``rows``."""
    s_k, p_k, w_k, g_k, s_before = switch
    ds_c, s_close, p_close, w_close = route.leader(s_k, cfg.close_step)
    p_c = np.vstack([p_k, p_close])
    w_c = np.concatenate([[w_k], w_close])
    g_c = np.concatenate([[g_k], np.diff(w_c) / ds_c])
    n_close = stop_row(w_c, route.stop_grey)
    i = n_close - 1  # the stop row
    s_rows, w_before = np.r_[s_before, s_k, s_close], (w_c[i - 1] if i else rows.w[-1])
    if cfg.stop == "grey_level" and w_c[i] < route.stop_grey < w_before:
        # The crossing lies within the stop row's step (the switch's own, if the stop is there): there, on the
        # route, where W reaches the stop value.
        s_cross = crossing(route, float(s_rows[i]), float(s_rows[i + 1]))
        p_c[i] = route.point(s_cross)
        w_c[i] = float(route.w_leader(p_c[i : i + 1])[0])
        g_c[i] = (w_c[i] - w_before) / (s_cross - s_rows[i])
    dws = np.diff(np.concatenate([[rows.w[-1]], w_c[:n_close]]))
    active = np.ones(spec.n_fingers, bool)
    j = 0
    while j < n_close:
        q, m = _close_to_next_pass(route, spec, cfg, rows, q, dws[j:n_close], active)
        for i in range(j, j + m):
            rows.p.append(p_c[i])
            rows.stage.append("close")
            rows.w.append(float(w_c[i]))
            rows.grad.append(float(g_c[i]))
        j += m


def _close_to_next_pass(route, spec, cfg, rows: Rows, q, dws, active) -> tuple[np.ndarray, int]:
    """The closing rows from angles ``q`` over the leader's changes of ``W`` ``dws`` with the ``active``
    fingers as they are, up to and with the first at which a fingertip's grey level passes its maximum (that
    finger then holds: ``active`` is updated). Their angles and fingertips' grey levels are appended to
    ``rows``; returns the last row's angles and how many rows were made."""
    qs, qj = [], q
    for dw in dws:
        qj = formation.closing_step(spec, qj, float(dw), cfg.k1, cfg.k2, active)
        qs.append(qj)
    tg = route.tip_grey(np.array(qs))
    change = np.diff(np.vstack([rows.tips[-1][None], tg]), axis=0)
    passed = active[None] & formation.tip_past_maximum(change)
    hit = np.nonzero(passed.any(axis=1))[0]
    m = int(hit[0]) if len(hit) else len(qs)
    for i in range(m):  # the rows before the pass, as read
        rows.q.append(qs[i])
        rows.tips.append(tg[i])
    q = qs[m - 1] if m else q
    if m < len(qs):  # a finger whose fingertip's grey level falls has passed its maximum: it holds
        gone = passed[m]
        active &= ~gone
        q_new = qs[m].copy()
        q_new[gone] = q[gone]
        q = q_new
        rows.q.append(q)
        rows.tips.append(route.tip_grey(q[None])[0])
        m += 1
    return q, m


def stop_row(w_c: np.ndarray, stop_grey: float) -> int:
    """How many of the closing stage's rows (``W`` at the leader ``w_c``) there are: up to and with the first at
    which ``W`` reaches ``stop_grey``, or all of them."""
    stops = np.nonzero(w_c <= stop_grey + 1e-12)[0]
    return int(stops[0]) + 1 if len(stops) else len(w_c)


def crossing(route: LeaderRoute, s0: float, s1: float, iterations: int = 60) -> float:
    """The arc length (m) in [``s0``, ``s1``] at which ``W`` at the leader reaches the route's stop value,
    ``W`` above it at ``s0`` and not above it at ``s1``: bisection to within 1e-9 m or ``iterations`` halvings."""
    for _ in range(iterations):
        if s1 - s0 <= 1e-9:
            break
        mid = 0.5 * (s0 + s1)
        if route.w_leader(route.point(mid)[None])[0] <= route.stop_grey:
            s1 = mid
        else:
            s0 = mid
    return s1


def check_stop(
    rows: Rows, switch_step: int | None, stop_grey: float, pregrasp: np.ndarray, axis: np.ndarray, cfg: PlannerConfig
) -> float:
    """The stop's signed distance past the pre-grasp pose along the approach ``axis`` (m). Raises
    :class:`NoSwitchError` where the grey level at the leader never fell, and :class:`GraspPlanningError`
    where the stop fired away from the pre-grasp pose (beyond 1e-6 m on a route that ends there,
    ``PlannerConfig.stop="pregrasp"``; beyond one ``close_step`` with ``"grey_level"``)."""
    p, w = rows.p[-1], rows.w[-1]
    if switch_step is None:
        raise NoSwitchError(
            f"the grey level at the leader never fell before the stop (W from {rows.w[0]:.3f} to {w:.3f}): "
            "no switch from opening to closing"
        )
    off = float(np.linalg.norm(p - pregrasp))
    if off > (cfg.close_step if cfg.stop == "grey_level" else 1e-6):
        # A route that ends at the pose stops before it; one that runs on, past it where it went down the axis.
        where = "past" if cfg.stop == "grey_level" and float((p - pregrasp) @ axis) > 0 else "before"
        raise GraspPlanningError(
            f"the stop (grey level {stop_grey:.3f} at the leader) fired {off * 1000:.1f} mm {where} the pre-grasp pose"
        )
    return float((p - pregrasp) @ axis) if cfg.stop == "grey_level" else 0.0
