"""The paper's figures 5-10 drawn from a :class:`~fm2gym.planner.Plan`, and its metrics as JSON.

``fm2gym plan --object box --seed 3 --out runs/plan`` calls :func:`write_plan_figures`.
"""

from __future__ import annotations

import json
from pathlib import Path as FilePath

import numpy as np

from fm2gym.figures import FINGER_COLOURS, _draw_box, _draw_sphere, _plt
from fm2gym.grid import Box, Sphere, VoxelGrid
from fm2gym.planner import Plan

__all__ = ["write_plan_figures"]

PHASE_COLOURS = {"open": "tab:blue", "close": "tab:green", "grasp": "tab:red"}


def _draw_object(ax, plan: Plan, **style):
    obj = plan.scene.object
    prim = obj.primitive()
    style = {"color": "0.45", "alpha": 0.45, "edgecolor": "0.25", "linewidth": 0.3} | style
    if isinstance(prim, Box):
        _draw_box(ax, prim, **style)
    elif isinstance(prim, Sphere):
        _draw_sphere(ax, prim, **style)
    else:
        r, hh = obj.size
        u, z = np.meshgrid(np.linspace(0, 2 * np.pi, 30), np.linspace(-hh, hh, 2))
        c = np.asarray(obj.position)
        ax.plot_surface(c[0] + r * np.cos(u), c[1] + r * np.sin(u), c[2] + z, **style)
    for extra in plan.scene.obstacles:
        if isinstance(extra, Box):
            _draw_box(ax, extra, color="0.7", alpha=0.3, edgecolor="0.4", linewidth=0.3)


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


def _save(fig, out: FilePath, name: str) -> FilePath:
    path = out / name
    fig.savefig(path, dpi=100)
    _plt().close(fig)
    return path


def fig5_velocity_slice(plan: Plan, out: FilePath) -> FilePath:
    """The velocity map's slice through the object parallel to the YZ plane, with the palm path (Fig. 5)."""
    plt = _plt()
    scene = plan.scene
    c = np.asarray(scene.object.position)
    grid = VoxelGrid.from_bounds(c + (0.0, -0.2, -c[2]), c + (0.0001, 0.2, 0.35 - c[2]), 0.0025)
    pts = grid.cell_centres().reshape(-1, 3)
    pts[:, 0] = c[0]
    w = np.clip(scene.signed_distance(pts) / 0.15, 0, 1).reshape(grid.shape)[0]
    fig, ax = plt.subplots(figsize=(8, 6.5), constrained_layout=True)
    ys = grid.origin[1] + grid.spacing[1] * np.arange(grid.shape[1])
    zs = grid.origin[2] + grid.spacing[2] * np.arange(grid.shape[2])
    im = ax.imshow(w.T, origin="lower", extent=(ys[0], ys[-1], zs[0], zs[-1]), cmap="gray", vmin=0, vmax=1)
    fig.colorbar(im, ax=ax, label="velocity map W (grey level)")
    for name, colour in PHASE_COLOURS.items():
        sel = plan.phase == name
        if sel.any() and name != "grasp":
            ax.plot(
                plan.palm_positions[sel, 1],
                plan.palm_positions[sel, 2],
                ".",
                color=colour,
                ms=3,
                label=f"palm path: {'opening' if name == 'open' else 'closing'} stage",
            )
    tips = plan.followers[-1, :, -1]
    ax.plot(tips[:, 1], tips[:, 2], "o", color="tab:red", label="fingertips at the grasp")
    ax.set(
        xlabel="y (m)",
        ylabel="z (m)",
        title=f"Velocity-map slice at x = {c[0]:.3f} m and the palm path (projected)",
        aspect="equal",
    )
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, out, "fig5_velocity_slice.png")


def fig6_7_approach(plan: Plan, out: FilePath) -> FilePath:
    """The hand opening along the approach, then closing near the object (Figs. 6-7)."""
    plt = _plt()
    fig = plt.figure(figsize=(13, 6.5), constrained_layout=True)
    path = plan.palm_positions[plan.phase != "grasp"]
    for i, (stage, title) in enumerate((("open", "Fig. 6: opening"), ("close", "Fig. 7: closing"))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        _draw_object(ax, plan)
        idx = np.nonzero(plan.phase == stage)[0]
        done = idx[-1] if len(idx) else 0
        ax.plot(*path[: done + 1].T, color="tab:red", lw=1.5, label="covered path")
        ax.plot(*path[done:].T, color="tab:blue", lw=1.5, label="remaining path")
        picks = idx[np.linspace(0, len(idx) - 1, min(5, len(idx))).astype(int)] if len(idx) else []
        for j, k in enumerate(picks):
            _draw_hand(ax, plan, k, alpha=0.35 + 0.65 * (j + 1) / len(picks), tips=False)
        _limits(ax, np.vstack([path, plan.followers[plan.phase != "grasp"].reshape(-1, 3)]))
        ax.view_init(elev=15, azim=-60)
        deg = np.degrees(plan.angles[picks[-1]]) if len(picks) else np.zeros((1, 3))
        ax.set_title(
            f"{title}; last pose: β {deg[:, 1].round(0).tolist()}°, α {deg[:, 2].round(0).tolist()}°", fontsize=9
        )
        ax.legend(loc="upper left", fontsize=8)
    return _save(fig, out, "fig6_7_approach.png")


def fig8_workspace_walls(plan: Plan, out: FilePath) -> FilePath:
    """Each finger's workspace around the object at the pre-grasp pose, and the contact triangle (Fig. 8)."""
    plt = _plt()
    spec, rot, palm = plan.scene.hand, plan.palm_rotation, plan.pregrasp
    fig = plt.figure(figsize=(8, 7), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    _draw_object(ax, plan, alpha=0.15)
    for f, finger in enumerate(spec.fingers):
        ws = spec.workspace(f, 0.004)
        pts = ws.grid.cell_centres()[ws.mask] @ rot.T + palm
        near = np.linalg.norm(pts - plan.contacts[f], axis=1) < 0.03
        ax.scatter(*pts[near].T, s=5, alpha=0.3, color=FINGER_COLOURS[f % 5], label=f"{finger.name} workspace")
    tri = np.vstack([plan.contacts, plan.contacts[:1]])
    ax.plot(*tri.T, color="black", lw=2.5, label="contact triangle")
    ax.scatter(*np.asarray(plan.scene.object.position), color="black", marker="x", s=40, label="centre of mass")
    _limits(ax, np.vstack([plan.contacts, np.asarray(plan.scene.object.position)[None]]), pad=0.04)
    ax.set_title("Fig. 8: the fingers' workspaces (the grasp phase's walls) and the contacts")
    ax.legend(loc="upper left", fontsize=8, markerscale=4)
    return _save(fig, out, "fig8_workspace_walls.png")


def fig9_10_grasp(plan: Plan, out: FilePath) -> FilePath:
    """The fingertips' FM2 paths to the contacts and the final grasp, from two views (Figs. 9-10)."""
    plt = _plt()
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


def write_plan_figures(plan: Plan, out_dir) -> list[FilePath]:
    """Write Figs. 5-10 and ``metrics.json`` for ``plan`` into ``out_dir``; returns the paths."""
    out = FilePath(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [f(plan, out) for f in (fig5_velocity_slice, fig6_7_approach, fig8_workspace_walls, fig9_10_grasp)]
    metrics = {
        k: v if isinstance(v, str) else (None if not np.isfinite(v) else float(v)) for k, v in plan.metrics.items()
    }
    info = {"object": plan.scene.object.kind, "seed": plan.scene.seed, "size": list(plan.scene.object.size)}
    path = out / "metrics.json"
    path.write_text(json.dumps({"scene": info, "metrics": metrics}, indent=2) + "\n")
    return paths + [path]
