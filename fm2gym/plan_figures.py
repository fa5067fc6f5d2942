"""The paper's figures 5-10 drawn from a :class:`~fm2gym.planner.Plan`, the grey levels the approach's laws
read, and the plan's metrics as JSON.

``fm2gym plan --object box --seed 3 --out runs/plan`` calls :func:`write_plan_figures`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy import ndimage

from fm2gym import formation
from fm2gym.figures import FINGER_COLOURS, draw_box, draw_sphere, pyplot
from fm2gym.grid import Box, Sphere, VoxelGrid
from fm2gym.metrics import arc_lengths
from fm2gym.planner import Plan
from fm2gym.workspace import finger_workspace

__all__ = ["write_plan_figures"]

PHASE_COLOURS = {"open": "tab:blue", "close": "tab:green", "grasp": "tab:red"}


def _draw_object(ax, plan: Plan, **style):
    obj = plan.scene.object
    prim = obj.primitive()
    style = {"color": "0.45", "alpha": 0.45, "edgecolor": "0.25", "linewidth": 0.3} | style
    if isinstance(prim, Box):
        draw_box(ax, prim, **style)
    elif isinstance(prim, Sphere):
        draw_sphere(ax, prim, **style)
    else:
        r, hh = obj.size
        u, z = np.meshgrid(np.linspace(0, 2 * np.pi, 30), np.linspace(-hh, hh, 2))
        c = np.asarray(obj.position)
        ax.plot_surface(c[0] + r * np.cos(u), c[1] + r * np.sin(u), c[2] + z, **style)
    for extra in plan.scene.obstacles:
        if isinstance(extra, Box):
            draw_box(ax, extra, color="0.7", alpha=0.3, edgecolor="0.4", linewidth=0.3)


def _draw_hand(ax, plan: Plan, k: int, colour="tab:green", alpha=1.0, tips=True):
    fol = plan.followers[k]
    palm = plan.palm_positions[k]
    for f in range(fol.shape[0]):
        ax.plot(*np.vstack([palm, fol[f, 0]]).T, color="0.5", lw=1, alpha=alpha)
        ax.plot(*fol[f].T, color=colour, lw=2, alpha=alpha)
        ax.scatter(*fol[f, :3].T, color="black", s=6, alpha=alpha, depthshade=False)
        if tips:
            ax.scatter(*fol[f, 3], color=FINGER_COLOURS[f % 5], s=14, alpha=alpha, depthshade=False)
    ax.scatter(*palm, color="red", marker="s", s=16, alpha=alpha, depthshade=False)


def _limits(ax, pts, pad=0.02):
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo).max()
    ax.set(
        xlim=(mid[0] - half, mid[0] + half),
        ylim=(mid[1] - half, mid[1] + half),
        zlim=(max(mid[2] - half, -0.005), mid[2] + half),
        xlabel="x (m)",
        ylabel="y (m)",
        zlabel="z (m)",
    )
    ax.set_box_aspect((1, 1, 1))


def _save(fig, out: Path, name: str) -> Path:
    path = out / name
    fig.savefig(path, dpi=100)
    pyplot().close(fig)
    return path


def _holds(plan: Plan) -> tuple[int, np.ndarray]:
    """The switch's step and, per finger, the step at which its closing held: its fingertip's grey level
    passed its local maximum (the paper's red ellipses), or the switch where it never moved."""
    close = np.nonzero(plan.phase == "close")[0]
    switch = int(close[0]) if len(close) else 0
    holds = np.full(plan.scene.hand.n_fingers, switch)
    for f in range(len(holds)):
        moved = np.nonzero(np.abs(np.diff(plan.angles[close, f], axis=0)).max(axis=1) > 0)[0]
        if len(moved):
            holds[f] = close[moved[-1] + 1]
    return switch, holds


def fig5_velocity_slice(plan: Plan, out: Path) -> Path:
    """The laws' map (the grey level that drives eqs. 4-7) sliced through the object parallel to the YZ
    plane, the palm path coloured by stage, the switch and the stop, and the fingertips where each finger's
    closing held at its grey level's local maximum (Fig. 5)."""
    plt = pyplot()
    from matplotlib.patches import Ellipse

    scene, cfg = plan.scene, plan.config
    c = np.asarray(scene.object.position)
    box = plan.first_stage.grid
    lower, upper = (box.lower, box.upper) if box is not None else (c - 0.25, c + 0.35)
    grid = VoxelGrid.from_bounds((c[0], lower[1], lower[2]), (c[0] + 1e-4, upper[1], upper[2]), 0.0025)
    pts = grid.cell_centres().reshape(-1, 3)
    pts[:, 0] = c[0]
    w = formation.laws_map(scene, lower, upper, cfg.laws_saturation, cfg.laws_walls == "box")(pts)
    w = w.reshape(grid.shape)[0]
    fig, ax = plt.subplots(figsize=(8, 6.5), constrained_layout=True)
    ys = grid.origin[1] + grid.spacing[1] * np.arange(grid.shape[1])
    zs = grid.origin[2] + grid.spacing[2] * np.arange(grid.shape[2])
    im = ax.imshow(w.T, origin="lower", extent=(ys[0], ys[-1], zs[0], zs[-1]), cmap="gray", vmin=0, vmax=1)
    fig.colorbar(im, ax=ax, label=f"laws' map W (grey level; saturation {cfg.laws_saturation:.2f} m)")
    for name, label in (("open", "opening stage (eqs. 4-5)"), ("close", "closing stage (eqs. 6-7)")):
        sel = plan.phase == name
        if sel.any():
            ax.plot(*plan.palm_positions[sel][:, 1:].T, ".", color=PHASE_COLOURS[name], ms=3, label=f"palm: {label}")
    switch, holds = _holds(plan)
    last = int(np.nonzero(plan.phase != "grasp")[0][-1])
    ax.plot(*plan.palm_positions[switch, 1:], "*", color="yellow", mec="black", ms=14, label="switch (dW < 0)")
    ax.plot(*plan.palm_positions[last, 1:], "s", color="orange", mec="black", ms=9, label="stop (pre-grasp pose)")
    for f, k in enumerate(holds):
        tip = plan.followers[k, f, -1]
        ax.add_patch(Ellipse(tip[1:], 0.02, 0.014, fill=False, color="red", lw=1.5))
        ax.plot(*tip[1:], ".", color=FINGER_COLOURS[f % 5], ms=6)
    ax.plot([], [], "o", mfc="none", color="red", label="fingertip at its grey level's maximum")
    tips = plan.followers[-1, :, -1]
    ax.plot(tips[:, 1], tips[:, 2], "o", color="tab:red", ms=4, label="fingertips at the grasp")
    ax.set(
        xlabel="y (m)",
        ylabel="z (m)",
        title=f"Fig. 5: the laws' map at x = {c[0]:.3f} m and the palm path (projected)",
        aspect="equal",
    )
    ax.legend(loc="upper right", fontsize=7)
    return _save(fig, out, "fig5_velocity_slice.png")


def fig_grey_levels(plan: Plan, out: Path) -> Path:
    """What the laws read along the approach: the grey level at the leader and its gradient against the
    palm's path length, the switch and the stop marked; each fingertip's grey level during closing."""
    plt = pyplot()
    approach = plan.phase != "grasp"
    arc = arc_lengths(plan.palm_positions[approach])  # the palm's path length (m) at every approach step
    switch, holds = _holds(plan)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 7), sharex=True, constrained_layout=True)
    top.plot(arc, plan.leader_grey[approach], color="black", label="W at the leader")
    top.set_ylabel("grey level W")
    grad = top.twinx()
    grad.plot(arc, plan.leader_grey_gradient[approach], color="tab:purple", lw=1, label="dW/ds (1/m)")
    grad.axhline(0.0, color="tab:purple", lw=0.5, ls=":")
    grad.set_ylabel("gradient along the motion (1/m)", color="tab:purple")
    for ax in (top, bottom):
        ax.axvline(arc[switch], color="tab:green", ls="--", label="switch: first dW < 0")
        ax.axvline(arc[-1], color="orange", ls="--", label="stop: W at the pre-grasp pose")
        ax.axvspan(0, arc[switch], color=PHASE_COLOURS["open"], alpha=0.08)
        ax.axvspan(arc[switch], arc[-1], color=PHASE_COLOURS["close"], alpha=0.08)
    lines = top.get_legend_handles_labels()[0] + grad.get_legend_handles_labels()[0]
    top.legend(lines, [line.get_label() for line in lines], loc="lower left", fontsize=8)
    top.set_title("The grey level at the leader drives the opening (blue), the switch and the closing (green)")
    close = np.arange(switch, len(arc))
    for f, finger in enumerate(plan.scene.hand.fingers):
        colour = FINGER_COLOURS[f % 5]
        style = ("-", "--", ":", "-.", "-")[f % 5]  # the index and middle fingers' lines often coincide
        bottom.plot(arc[close], plan.tip_grey[close, f], style, color=colour, label=f"{finger.name}'s fingertip")
        bottom.plot(arc[holds[f]], plan.tip_grey[holds[f], f], "o", mfc="none", color="red", ms=9)
    bottom.plot([], [], "o", mfc="none", color="red", label="finger holds: its grey level's maximum")
    bottom.set(xlabel="palm path length (m)", ylabel="fingertip grey level")
    bottom.legend(loc="lower left", fontsize=8)
    return _save(fig, out, "fig_grey_levels.png")


def fig6_7_approach(plan: Plan, out: Path) -> Path:
    """The hand opening along the approach, then closing near the object (Figs. 6-7), and each finger's
    angles against the plan step."""
    plt = pyplot()
    fig = plt.figure(figsize=(14, 10), constrained_layout=True)
    gs = fig.add_gridspec(2, 6, height_ratios=(1.6, 1))
    approach = plan.phase != "grasp"
    path = plan.palm_positions[approach]
    for i, (stage, title) in enumerate((("open", "Fig. 6: opening"), ("close", "Fig. 7: closing"))):
        ax = fig.add_subplot(gs[0, 3 * i : 3 * i + 3], projection="3d")
        _draw_object(ax, plan)
        idx = np.nonzero(plan.phase == stage)[0]
        done = idx[-1] if len(idx) else 0
        ax.plot(*path[: done + 1].T, color="tab:red", lw=1.5, label="covered path")
        ax.plot(*path[done:].T, color="tab:blue", lw=1.5, label="remaining path")
        picks = idx[np.linspace(0, len(idx) - 1, min(5, len(idx))).astype(int)] if len(idx) else []
        for j, k in enumerate(picks):
            _draw_hand(ax, plan, k, alpha=0.35 + 0.65 * (j + 1) / len(picks), tips=False)
        _limits(ax, np.vstack([path, plan.followers[approach].reshape(-1, 3)]))
        ax.view_init(elev=15, azim=-60)
        deg = np.degrees(plan.angles[picks[-1]]) if len(picks) else np.zeros((1, 3))
        ax.set_title(
            f"{title}; last pose: β {deg[:, 1].round(0).tolist()}°, α {deg[:, 2].round(0).tolist()}°", fontsize=9
        )
        ax.legend(loc="upper left", fontsize=8)
    switch, _ = _holds(plan)
    steps = np.arange(int(approach.sum()))
    for j, (col, name) in enumerate(((2, "α (flexion)"), (1, "β (knuckle)"), (0, "γ (abduction)"))):
        ax = fig.add_subplot(gs[1, 2 * j : 2 * j + 2])
        for f, finger in enumerate(plan.scene.hand.fingers):
            ax.plot(steps, np.degrees(plan.angles[approach, f, col]), color=FINGER_COLOURS[f % 5], label=finger.name)
        ax.axvline(switch, color="tab:green", ls="--", label="switch")
        ax.axvspan(0, switch, color=PHASE_COLOURS["open"], alpha=0.08)
        ax.set(xlabel="approach step", ylabel=f"{name} (deg)", title=name)
        if j == 0:
            ax.legend(fontsize=8)
    fig.suptitle("The approach: the hand's poses (top) and its angles per step (bottom; blue: opening)")
    return _save(fig, out, "fig6_7_approach.png")


def fig8_workspace_walls(plan: Plan, out: Path) -> Path:
    """Each finger's workspace around the object at the pre-grasp pose, and the contact triangle (Fig. 8)."""
    plt = pyplot()
    spec, rot, palm = plan.scene.hand, plan.palm_rotation, plan.pregrasp
    fig = plt.figure(figsize=(8, 7), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    _draw_object(ax, plan, alpha=0.15)
    for f, finger in enumerate(spec.fingers):
        ws = finger_workspace(spec, f, 0.004)
        wall = ws.mask & ~ndimage.binary_erosion(ws.mask)  # the workspace's surface: the grasp phase's wall
        pts = ws.grid.cell_centres()[wall] @ rot.T + palm
        near = np.linalg.norm(pts - plan.contacts[f], axis=1) < 0.035
        colour = FINGER_COLOURS[f % 5]
        ax.scatter(*pts[near].T, s=9, alpha=0.55, color=colour, label=f"{finger.name}'s workspace wall")
        ax.plot(*plan.finger_paths[f].T, color=colour, lw=2)
    tri = np.vstack([plan.contacts, plan.contacts[:1]])
    ax.plot(*tri.T, color="black", lw=2.5, label="contact triangle")
    ax.scatter(*np.asarray(plan.scene.object.position), color="black", marker="x", s=40, label="centre of mass")
    _limits(ax, np.vstack([plan.contacts, np.asarray(plan.scene.object.position)[None]]), pad=0.04)
    ax.set_title("Fig. 8: the fingers' workspace walls (within 35 mm of each contact), paths and contacts")
    ax.legend(loc="upper left", fontsize=8, markerscale=4)
    return _save(fig, out, "fig8_workspace_walls.png")


def fig9_10_grasp(plan: Plan, out: Path) -> Path:
    """The fingertips' FM2 paths to the contacts and the final grasp, from two views (Figs. 9-10)."""
    plt = pyplot()
    fig = plt.figure(figsize=(13, 6.5), constrained_layout=True)
    grasp = np.nonzero(plan.phase == "grasp")[0]
    for i, (elev, azim) in enumerate(((15, -60), (60, 30))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        _draw_object(ax, plan, alpha=0.3)
        for f, path in enumerate(plan.finger_paths):
            ax.plot(*path.T, color=FINGER_COLOURS[f % 5], lw=1.5)
            trail = plan.followers[grasp, f, -1]
            ax.scatter(*trail.T, color=FINGER_COLOURS[f % 5], s=4)
        for k in grasp[:: max(1, len(grasp) // 4)]:
            _draw_hand(ax, plan, k, colour="0.6", alpha=0.3, tips=False)
        _draw_hand(ax, plan, grasp[-1])
        ax.plot(*np.vstack([plan.contacts, plan.contacts[:1]]).T, color="tab:green", lw=1.5)
        _limits(ax, np.vstack([plan.followers[grasp].reshape(-1, 3), plan.pregrasp[None]]))
        ax.view_init(elev=elev, azim=azim)
        ax.set_title("Fig. 9: fingertip paths to the contacts" if i == 0 else "Fig. 10: the final grasp")
    return _save(fig, out, "fig9_10_grasp.png")


def write_plan_figures(plan: Plan, out_dir: str | Path) -> list[Path]:
    """Write Figs. 5-10, the grey levels' figure and ``metrics.json`` for ``plan`` into ``out_dir``; returns
    the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = (fig5_velocity_slice, fig_grey_levels, fig6_7_approach, fig8_workspace_walls, fig9_10_grasp)
    paths = [f(plan, out) for f in figures]
    metrics = {
        k: v if isinstance(v, str) else (None if not np.isfinite(v) else float(v)) for k, v in plan.metrics.items()
    }
    info = {"object": plan.scene.object.kind, "seed": plan.scene.seed, "size": list(plan.scene.object.size)}
    if plan.scene.layout != "table":
        info["layout"] = plan.scene.layout
    path = out / "metrics.json"
    path.write_text(json.dumps({"scene": info, "metrics": metrics}, indent=2) + "\n")
    return paths + [path]
