"""Figures of the FM2 core: the paper's Figs. 1-2 (FM against FM2 in 2-D) and Fig. 3 (a 3-D FM2 path).

Each function plans on a fixed demo scene, draws with matplotlib's Agg backend (no display needed), writes a
PNG into ``out_dir`` and returns its path.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fm2gym import fm2
from fm2gym.grid import Box, Sphere, VoxelGrid

if TYPE_CHECKING:
    from types import ModuleType

    from matplotlib.axes import Axes
    from mpl_toolkits.mplot3d import Axes3D

    from fm2gym.hand import HandSpec

__all__ = [
    "FINGER_COLOURS",
    "LAYOUT_SCENES",
    "demo_scene_2d",
    "demo_scene_3d",
    "draw_box",
    "draw_sphere",
    "fm2_2d",
    "fm2_3d",
    "layout_routes",
    "pyplot",
]


def demo_scene_2d() -> tuple[VoxelGrid, np.ndarray, np.ndarray, np.ndarray]:
    """A 10 m x 6 m room at 5 cm: a wall with a doorway, two pillars, walls around.

    Returns ``(grid, occupancy, start, goal)`` with start and goal in metres.
    """
    grid = VoxelGrid.from_bounds((0.0, 0.0), (10.0, 6.0), 0.05)
    obstacles = [
        Box((4.0, 1.9), (0.25, 1.9)),  # wall from the bottom ...
        Box((4.0, 5.3), (0.25, 0.7)),  # ... and from the top, leaving a 0.8 m doorway
        Sphere((6.8, 2.2), 0.9),
        Box((7.6, 4.8), (0.6, 0.35), rotation=0.5),
        Box((1.8, 4.2), (0.8, 0.3), rotation=-0.3),
    ]
    occupancy = grid.rasterize(obstacles, border=1)
    return grid, occupancy, np.array([0.8, 0.8]), np.array([9.2, 5.2])


def demo_scene_3d() -> tuple[VoxelGrid, np.ndarray, np.ndarray, np.ndarray, list[Box | Sphere]]:
    """A 1.6 m cube at 2.5 cm with a box, a ball and a slab to fly around.

    Returns ``(grid, occupancy, start, goal, primitives)``.
    """
    grid = VoxelGrid.from_bounds((0.0, 0.0, 0.0), (1.6, 1.6, 1.6), 0.025)
    prims = [
        Box((0.8, 0.8, 0.6), (0.25, 0.5, 0.6)),
        Sphere((0.45, 1.15, 1.1), 0.25),
        Box((1.2, 0.45, 1.05), (0.3, 0.3, 0.08), rotation=(0.0, 0.0, 0.3826834, 0.9238795)),
    ]
    occupancy = grid.rasterize(prims, border=1)
    return grid, occupancy, np.array([0.2, 0.2, 0.25]), np.array([1.4, 1.4, 1.2]), prims


def pyplot() -> ModuleType:
    """matplotlib's pyplot on the Agg backend (files only, no display): the drawing helpers' one entry."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_png(fig, out_dir: str | Path, name: str, dpi: int) -> Path:
    """Write ``fig`` as ``out_dir/name`` (the folder made if need be) at ``dpi``, close it, and return the path."""
    out = Path(out_dir) / name
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    pyplot().close(fig)
    return out


def _extent(grid: VoxelGrid):
    (x0, y0), (x1, y1) = grid.lower, grid.upper
    hx, hy = 0.5 * np.asarray(grid.spacing)
    return (x0 - hx, x1 + hx, y0 - hy, y1 + hy)


def fm2_2d(out_dir: str | Path) -> Path:
    """FM and FM2 paths over the map, their arrival times and the velocity map (paper Figs. 1-2)."""
    plt = pyplot()
    grid, occ, start, goal = demo_scene_2d()
    paths = {m: fm2.plan(occ, start, goal, grid.spacing, grid.origin, method=m) for m in ("fm", "fm2")}
    velocity = fm2.velocity_map(occ, grid.spacing)
    times = {
        "fm": fm2.arrival_time((~occ).astype(float), goal, grid.spacing, grid.origin),
        "fm2": fm2.arrival_time(velocity, goal, grid.spacing, grid.origin),
    }
    colours = {"fm": "tab:orange", "fm2": "tab:red"}
    ext = _extent(grid)
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.6), constrained_layout=True)

    def show(ax: Axes, image: np.ndarray, title: str, cmap: str, label: str) -> None:
        im = ax.imshow(image.T, origin="lower", extent=ext, cmap=cmap)
        fig.colorbar(im, ax=ax, shrink=0.85, label=label)
        ax.set_title(title)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")

    def draw(ax: Axes, method: str) -> None:
        m = paths[method].metrics()
        ax.plot(
            *paths[method].points.T,
            color=colours[method],
            lw=2,
            label=f"{method.upper()}: {m['length']:.2f} m, min clearance {m['min_clearance']:.2f} m",
        )

    show(axes[0, 0], occ.astype(float), "Map with the FM and FM2 paths", "gray_r", "occupied")
    draw(axes[0, 0], "fm")
    draw(axes[0, 0], "fm2")
    axes[0, 0].legend(loc="lower right", fontsize=8)
    show(axes[0, 1], velocity, "FM2 velocity map W (first wave)", "gray", "W")
    draw(axes[0, 1], "fm2")
    for ax, method in ((axes[1, 0], "fm"), (axes[1, 1], "fm2")):
        t = times[method]
        show(
            ax,
            t.filled(np.nan),
            f"{method.upper()} arrival time T from the goal",
            "viridis",
            "T (s at 1 m/s)",
        )
        ax.contour(
            *np.meshgrid(*[grid.lower[a] + grid.spacing[a] * np.arange(grid.shape[a]) for a in (0, 1)], indexing="ij"),
            t.filled(np.nan),
            levels=25,
            colors="white",
            linewidths=0.4,
        )
        draw(ax, method)
    for ax in axes.flat:
        ax.plot(*start, "go", ms=8)
        ax.plot(*goal, "b*", ms=12)
    return save_png(fig, out_dir, "fm2_2d.png", dpi=110)


def draw_box(ax: Axes3D, box: Box, **kw) -> None:
    """``box`` (a possibly rotated :class:`~fm2gym.grid.Box`, m) as six faces on 3-D axes (``kw``: their style)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    corners = np.asarray(box.centre) + (signs * np.asarray(box.half_extents)) @ box._rot.T
    faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    ax.add_collection3d(Poly3DCollection([corners[f] for f in faces], **kw))


def draw_solid(ax: Axes3D, solid, **kw) -> None:
    """A box, or a cylinder or ball drawn as its bounding box (m), on 3-D axes (``kw``: the faces' style)."""
    from fm2gym.grid import Box

    if not isinstance(solid, Box):
        r = solid.radius
        half = (r, r, getattr(solid, "half_height", r))
        solid = Box(solid.centre, half, rotation=getattr(solid, "_rot", None))
    draw_box(ax, solid, **kw)


def draw_sphere(ax: Axes3D, sphere: Sphere, **kw) -> None:
    """``sphere`` (m) as a surface on 3-D axes; ``kw`` to ``plot_surface``."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 30), np.linspace(0, np.pi, 15))
    c, r = np.asarray(sphere.centre), sphere.radius
    ax.plot_surface(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v), c[2] + r * np.cos(v), **kw)


def fm2_3d(out_dir: str | Path) -> Path:
    """A 3-D FM2 path around obstacles, with the FM path for comparison (paper Fig. 3)."""
    plt = pyplot()
    grid, occ, start, goal, prims = demo_scene_3d()
    paths = {m: fm2.plan(occ, start, goal, grid.spacing, grid.origin, method=m) for m in ("fm", "fm2")}
    fig = plt.figure(figsize=(12, 6), constrained_layout=True)
    for i, (elev, azim) in enumerate(((25, -60), (70, -120))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        for prim in prims:
            style = dict(color="0.6", alpha=0.35, edgecolor="0.3", linewidth=0.3)
            (draw_box if isinstance(prim, Box) else draw_sphere)(ax, prim, **style)
        for method, colour in (("fm", "tab:orange"), ("fm2", "tab:red")):
            m = paths[method].metrics()
            ax.plot(
                *paths[method].points.T,
                color=colour,
                lw=2.5,
                label=f"{method.upper()}: {m['length']:.2f} m, min clearance {m['min_clearance']:.3f} m",
            )
        ax.scatter(*start, color="green", s=40)
        ax.scatter(*goal, color="blue", marker="*", s=90)
        lo, hi = grid.lower, grid.upper
        ax.set(
            xlim=(lo[0], hi[0]),
            ylim=(lo[1], hi[1]),
            zlim=(lo[2], hi[2]),
            xlabel="x (m)",
            ylabel="y (m)",
            zlabel="z (m)",
        )
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elev, azim=azim)
        if i == 0:
            ax.legend(loc="upper left", fontsize=8)
    fig.suptitle("FM2 in 3-D: the path keeps clear of the obstacles and turns smoothly")
    return save_png(fig, out_dir, "fm2_3d.png", dpi=110)


# --- the hand ---------------------------------------------------------------------------------------------
FINGER_COLOURS = ("tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange")


def hand_poses(spec: HandSpec) -> dict[str, np.ndarray]:
    """Open (the paper's), half-closed and closed configurations of ``spec``, (n_fingers, 3) each, radians."""
    from fm2gym.hand import DEG

    open_ = spec.open_angles()
    closed = open_.copy()
    closed[:, 0] *= 0.5
    closed[:, 1] = 60 * DEG
    closed[:, 2] = 60 * DEG
    return {"open": open_, "half-closed": 0.5 * (open_ + closed), "closed": closed}


def _draw_palm(ax, spec, colour="0.5"):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    hx, hy, _ = spec.palm_half_extents
    corners = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]])
    ax.add_collection3d(Poly3DCollection([corners], color=colour, alpha=0.3, edgecolor="0.3"))


def _draw_formation(ax, spec, angles):
    """The hand as the paper's formation: links as green lines, followers as black dots, the leader red."""
    points = spec.forward(angles).points
    for f in range(spec.n_fingers):
        ax.plot([0, points[f, 0, 0]], [0, points[f, 0, 1]], [0, points[f, 0, 2]], color="0.6", lw=1, ls="--")
        ax.plot(*points[f].T, color="tab:green", lw=3)
        ax.scatter(*points[f, :3].T, color="black", s=18, depthshade=False)
        ax.scatter(*points[f, 3], color=FINGER_COLOURS[f % 5], s=40, depthshade=False)
    ax.scatter(0, 0, 0, color="red", s=60, marker="s", depthshade=False)


def _hand_axes(ax, spec, title):
    r = max(f.reach for f in spec.fingers) + 0.01
    ax.set(xlim=(-r, r), ylim=(-r, r), zlim=(-0.02, 2 * r - 0.02), xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax.set_box_aspect((1, 1, 1))
    ax.set_title(title)
    ax.view_init(elev=18, azim=-35)


def hand_stick(out_dir: str | Path, spec: HandSpec | None = None) -> Path:
    """The hand as a stick-figure formation in open, half-closed and closed poses (paper Fig. 4)."""
    from fm2gym.hand import HandSpec

    plt = pyplot()
    spec = spec or HandSpec.three_finger()
    poses = hand_poses(spec)
    fig = plt.figure(figsize=(14, 5), constrained_layout=True)
    for i, (name, angles) in enumerate(poses.items()):
        ax = fig.add_subplot(1, 3, i + 1, projection="3d")
        _draw_palm(ax, spec)
        _draw_formation(ax, spec, angles)
        deg = np.degrees(angles)
        label = "\n".join(
            f"{f.name}: γ {g:+.0f}°  β {b:.0f}°  α {a:.0f}°" for f, (g, b, a) in zip(spec.fingers, deg, strict=True)
        )
        _hand_axes(ax, spec, name)
        ax.text2D(0.0, 0.9, label, transform=ax.transAxes, fontsize=8, family="monospace")
        # The joints of one finger named: gamma and beta at its knuckle, alpha and its coupled distal joint.
        joints = spec.forward(angles).points[1]
        for point, text in zip(joints[:3], ("γ, β", "α", "α (coupled)"), strict=True):
            ax.text(*point, f"  {text}", color="black", fontsize=9, weight="bold")
    fig.suptitle(f"{spec.name}: leader (red square) at the palm centre, followers (dots) at the joints")
    return save_png(fig, out_dir, f"hand_{spec.name}.png", dpi=100)


def hand_workspaces(out_dir: str | Path, spec: HandSpec | None = None, spacing: float = 0.005) -> Path:
    """Each finger's workspace mask around the open hand: its surface voxels in 3-D, and its extent seen
    along the palm's x axis (the y-z plane in which the thumb opposes the fingers)."""
    from scipy import ndimage

    from fm2gym.hand import HandSpec
    from fm2gym.workspace import finger_workspace

    plt = pyplot()
    spec = spec or HandSpec.three_finger()
    fig = plt.figure(figsize=(13, 6), constrained_layout=True)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    side = fig.add_subplot(1, 2, 2)
    _draw_palm(ax, spec)
    _draw_formation(ax, spec, spec.open_angles())
    hx, hy, hz = spec.palm_half_extents
    side.add_patch(plt.Rectangle((-hy, -2 * hz), 2 * hy, 2 * hz, color="0.6", alpha=0.6))
    for f, finger in enumerate(spec.fingers):
        ws = finger_workspace(spec, f, spacing)
        colour = FINGER_COLOURS[f % 5]
        surface = ws.mask & ~ndimage.binary_erosion(ws.mask)
        pts = ws.grid.cell_centres()[surface]
        ax.scatter(*pts.T, s=4, alpha=0.25, color=colour, label=f"{finger.name}: {ws.mask.sum()} voxels")
        extent = ws.mask.any(axis=0)  # seen along x
        g = ws.grid
        ys = g.origin[1] + g.spacing[1] * np.arange(g.shape[1])
        zs = g.origin[2] + g.spacing[2] * np.arange(g.shape[2])
        side.contourf(ys, zs, extent.T.astype(float), levels=[0.5, 1.5], colors=[colour], alpha=0.2)
        side.contour(ys, zs, extent.T.astype(float), levels=[0.5], colors=[colour])
        tip = spec.forward(spec.open_angles()).points[f]
        side.plot(tip[:, 1], tip[:, 2], "o-", color=colour, lw=2, label=finger.name)
    _hand_axes(ax, spec, f"surface voxels ({spacing * 1000:.0f} mm) of each finger's workspace")
    ax.legend(loc="upper left", fontsize=8, markerscale=3)
    side.set(
        xlabel="y (m)",
        ylabel="z (m, along the palm normal)",
        aspect="equal",
        title="workspaces seen along x; the open fingers drawn",
    )
    side.legend(fontsize=8)
    fig.suptitle("Finger workspaces in the palm frame: the walls of the grasp phase")
    return save_png(fig, out_dir, f"workspaces_{spec.name}.png", dpi=100)


# --- the layouts -------------------------------------------------------------------------------------------
#: The scene drawn per layout by :func:`layout_routes`: (seed, object, clutter boxes); seed 40015's routes turn
#: sharply at the approach sleeve's mouth by default (docs/planner-notes.md); in the shelf, seed 40008's cylinder
#: is approached on an axis tilted 30 deg toward the opening.
LAYOUT_SCENES = {
    "table": (40015, "box", 3),
    "clutter_near": (40015, "box", 0),
    "bin": (40015, "box", 0),
    "shelf": (40008, "cylinder", 0),
}


def layout_routes(out_dir: str | Path) -> Path:
    """One scene per layout (:data:`LAYOUT_SCENES`) with the palm's route to the pre-grasp pose planned three
    ways: FM2 (the default), plain FM, and the paper's route (:meth:`fm2gym.planner.PlannerConfig.paper_route`),
    each labelled with its sharpest turn and least clearance to the obstacles (where the routes coincide, the
    paper's dashed over FM2's); above in perspective, below from above (the shelf from its side, under its
    top)."""
    from fm2gym.layouts import LAYOUTS
    from fm2gym.metrics import path_metrics
    from fm2gym.planner import PlannerConfig, plan_pregrasp
    from fm2gym.scene import sample_scene

    plt = pyplot()
    planners = {
        "FM2": (PlannerConfig(), dict(color="tab:red", lw=3.5)),
        "FM": (PlannerConfig(path_method="fm"), dict(color="tab:orange", lw=2)),
        "FM2, the paper's route": (PlannerConfig.paper_route(), dict(color="tab:green", lw=1.6, ls="--")),
    }
    fig = plt.figure(figsize=(6 * len(LAYOUTS), 11.5), constrained_layout=True)
    for i, layout in enumerate(LAYOUTS):
        seed, kind, clutter = LAYOUT_SCENES[layout]
        scene = sample_scene(seed, kind, clutter=clutter, layout=layout)
        routes = {name: plan_pregrasp(scene, cfg).approach.palm_positions for name, (cfg, _) in planners.items()}
        pts = np.vstack([np.asarray(scene.palm_start)[None], np.asarray(scene.object.position)[None], *routes.values()])
        lo, hi = pts.min(axis=0) - 0.06, pts.max(axis=0) + 0.02
        half, mid = 0.5 * (hi - lo).max(), 0.5 * (lo + hi)
        to_start = np.asarray(scene.palm_start) - np.asarray(scene.object.position)
        side = float(np.degrees(np.arctan2(to_start[1], to_start[0]))) - 90.0
        for row, view in enumerate(((22, -60), (0, side) if layout == "shelf" else (90, -90))):
            ax = fig.add_subplot(2, len(LAYOUTS), row * len(LAYOUTS) + i + 1, projection="3d")
            draw_solid(ax, scene.object.primitive(), color="0.35", alpha=0.6, edgecolor="0.2", linewidth=0.3)
            for solid in scene.obstacles:
                draw_box(ax, solid, color="0.7", alpha=0.25, edgecolor="0.4", linewidth=0.3)
            for name, rows in routes.items():
                turn = np.degrees(path_metrics(rows)["max_turning_angle"])
                clear = min(o.signed_distance(rows).min() for o in scene.obstacles) if scene.obstacles else np.inf
                label = f"{name}: sharpest turn {turn:.0f} deg, clearance {clear * 1000:.0f} mm"
                ax.plot(*rows.T, label=label, **planners[name][1])
            ax.scatter(*scene.palm_start, color="black", s=30, depthshade=False)
            ax.set(
                xlim=(mid[0] - half, mid[0] + half),
                ylim=(mid[1] - half, mid[1] + half),
                zlim=(scene.table_height, scene.table_height + 2 * half),
                xlabel="x (m)",
                ylabel="y (m)",
                zlabel="z (m)",
            )
            ax.set_box_aspect((1, 1, 1))
            ax.view_init(elev=view[0], azim=view[1])
            if row == 1 and layout != "shelf":
                ax.set(zticks=[], zlabel="")
            if row == 0:
                ax.set_title(f"{layout} (seed {seed}, {kind}" + (f", {clutter} clutter boxes)" if clutter else ")"))
                ax.legend(loc="upper left", fontsize=7.5)
    fig.suptitle("The palm's route in each layout: FM2, plain FM, and the paper's route (turns bounded)")
    return save_png(fig, out_dir, "layout_routes.png", dpi=80)
