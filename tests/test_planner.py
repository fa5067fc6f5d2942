"""The two-phase FM2 grasp planner on seeded scenes: planned, collision-free, precise, deterministic."""

import dataclasses
import time

import numpy as np
import pytest

from fm2gym.contacts import force_closure
from fm2gym.fm2 import NoPathError
from fm2gym.grid import Box
from fm2gym.planner import GraspPlanningError, PlannerConfig, hand_points, plan_grasp
from fm2gym.scene import GraspObject, sample_scene


def _check(plan):
    """Every acceptance point of one plan; returns whether the grasp is reported successful."""
    spec, scene = plan.scene.hand, plan.scene
    # No hand point (centre lines every 2 mm, palm faces) inside a solid at any step.
    pts, _, _ = hand_points(spec, plan.followers, plan.palm_positions, plan.palm_rotation, link_step=0.002)
    assert scene.signed_distance(pts.reshape(-1, 3)).min() > 0
    # Each fingertip ends within 2 mm of its contact target.
    assert np.linalg.norm(plan.followers[-1, :, -1] - plan.tip_targets, axis=1).max() <= 0.002
    # The palm stays fixed while the fingers grasp.
    grasp = plan.phase == "grasp"
    assert grasp.any()
    np.testing.assert_array_equal(plan.palm_positions[grasp], np.broadcast_to(plan.pregrasp, (grasp.sum(), 3)))
    # Open (within 5 deg of the open angles) before the closing stage, closed after.
    close = np.nonzero(plan.phase == "close")[0]
    assert len(close), "the approach never reached its closing stage"
    before = plan.angles[close[0] - 1]
    assert np.degrees(np.abs(before - spec.open_angles()).max()) <= 5.0
    assert np.abs(plan.angles[-1] - spec.open_angles()).max() > np.abs(before - spec.open_angles()).max()
    # The phases come in order: open, close, grasp.
    order = {"open": 0, "close": 1, "grasp": 2}
    assert np.all(np.diff([order[p] for p in plan.phase]) >= 0)
    success = bool(plan.metrics["success"])
    if success:
        assert plan.metrics["epsilon"] > 0
        assert force_closure(plan.contacts, plan.normals, scene.object.position, scene.object.friction)
    return success


def _rate(kind, seeds, clutter=0):
    ok = 0
    for seed in seeds:
        try:
            ok += _check(plan_grasp(sample_scene(seed, kind, clutter=clutter)))
        except (NoPathError, GraspPlanningError):
            pass
    return ok / len(seeds)


@pytest.mark.parametrize("kind", ["box", "cylinder", "sphere"])
def test_planner_plans_and_grasps_seeded_scenes(kind):
    assert _rate(kind, range(10)) >= 0.9


def test_planner_with_clutter():
    assert _rate("random", range(5), clutter=3) >= 0.8


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["box", "cylinder", "sphere"])
def test_planner_95_percent_of_50_scenes(kind):
    assert _rate(kind, range(50)) >= 0.95


@pytest.mark.slow
def test_planner_95_percent_of_20_cluttered_scenes():
    assert _rate("random", range(20), clutter=3) >= 0.95


def test_same_seed_same_plan():
    a, b = (plan_grasp(sample_scene(7, "cylinder", clutter=2)) for _ in range(2))
    np.testing.assert_array_equal(a.palm_positions, b.palm_positions)
    np.testing.assert_array_equal(a.angles, b.angles)
    np.testing.assert_array_equal(a.phase, b.phase)
    by_seed, by_rng = sample_scene(7, "box"), sample_scene(np.random.default_rng(7), "box")
    assert by_seed.seed == 7 and by_rng.seed is None
    assert dataclasses.replace(by_rng, seed=7) == by_seed


def test_planning_time_is_reported_by_stage():
    scene = sample_scene(3, "box")
    start = time.perf_counter()
    m = plan_grasp(scene).metrics
    wall = time.perf_counter() - start
    stages = ["contacts", "approach_grid", "approach_waves", "approach_descent", "approach_laws"]
    stages += ["grasp_waves", "grasp_descent", "grasp_ik", "metrics"]
    assert sorted(k[5:] for k in m if k.startswith("time_") and k != "time_total") == sorted(stages)
    assert all(m[f"time_{s}"] > 0 for s in stages)
    # Each stage timed once, none twice: the stages' sum is no more than the call's own wall time.
    assert m["time_total"] == pytest.approx(sum(m[f"time_{s}"] for s in stages)) and m["time_total"] <= wall


def test_start_inside_an_obstacle_raises_no_path_error():
    scene = sample_scene(1, "box")
    wall = Box(scene.palm_start, (0.03, 0.03, 0.03))
    with pytest.raises(NoPathError, match="start"):
        plan_grasp(dataclasses.replace(scene, obstacles=(wall,)))


def test_enclosed_object_raises_no_path_error():
    scene = sample_scene(2, "sphere")
    x, y, _ = scene.object.position
    walls = (  # four walls and a roof around the object, 18 cm inside: room for the hand, no way in
        Box((x + 0.1, y, 0.17), (0.01, 0.11, 0.17)),
        Box((x - 0.1, y, 0.17), (0.01, 0.11, 0.17)),
        Box((x, y + 0.1, 0.17), (0.11, 0.01, 0.17)),
        Box((x, y - 0.1, 0.17), (0.11, 0.01, 0.17)),
        Box((x, y, 0.35), (0.11, 0.11, 0.01)),
    )
    outside = (x + 0.3, y, 0.3)
    with pytest.raises(NoPathError, match="goal .* unreachable"):
        plan_grasp(dataclasses.replace(scene, obstacles=walls, palm_start=outside))


def test_fingertips_that_would_touch_each_other_are_no_grasp():
    scene = sample_scene(0, "cylinder")
    thin = dataclasses.replace(scene.object, size=(0.001, scene.object.size[1]))  # 2 mm across
    with pytest.raises(GraspPlanningError, match="the fingertips would touch each other"):
        plan_grasp(dataclasses.replace(scene, object=thin))


def test_too_big_an_object_raises_grasp_planning_error():
    scene = sample_scene(4, "box")
    big = GraspObject("box", (0.06, 0.06, 0.03), (0.0, 0.0, 0.03))
    with pytest.raises(GraspPlanningError, match="no feasible precision grasp"):
        plan_grasp(dataclasses.replace(scene, object=big))


def test_bad_planner_config_and_scene_input():
    with pytest.raises(ValueError, match="approach_spacing"):
        PlannerConfig(approach_spacing=0.0)
    with pytest.raises(ValueError, match="tip_step"):
        PlannerConfig(tip_step=0.0)
    with pytest.raises(ValueError, match="k1"):
        PlannerConfig(k1=-1.0)
    with pytest.raises(ValueError, match="sleeve_length"):
        PlannerConfig(sleeve_length=float("nan"))
    with pytest.raises(ValueError, match="object must be one of"):
        sample_scene(0, "teapot")
    with pytest.raises(ValueError, match="size"):
        GraspObject("cylinder", (0.02,), (0, 0, 0))
    with pytest.raises(ValueError, match="start_angles"):
        dataclasses.replace(sample_scene(0, "box"), start_angles=((0.0, 3.0, 0.0),) * 3)
    assert PlannerConfig().standoff_step == pytest.approx(0.0005)


def test_pregrasp_is_the_plans_first_stage_and_carries_its_waves():
    from fm2gym.planner import plan_pregrasp

    scene = sample_scene(5, "cylinder", clutter=1)
    pre = plan_pregrasp(scene)
    plan = plan_grasp(scene, pregrasp=pre)
    fresh = plan_grasp(scene)
    assert plan.first_stage is pre  # held, not copied
    for name in ("palm_positions", "angles", "tip_targets", "contacts", "pregrasp"):
        np.testing.assert_array_equal(getattr(plan, name), getattr(fresh, name))
    np.testing.assert_array_equal(plan.first_stage.preshape, fresh.first_stage.preshape)
    np.testing.assert_array_equal(plan.palm_path.points, pre.waves.path(scene.palm_start).points)
    assert plan.angles[plan.phase != "grasp"][-1] == pytest.approx(pre.preshape)
    start = pre.grid.nearest_index(np.asarray(scene.palm_start))
    assert not pre.waves.arrival.mask[tuple(start)]  # the waves reach the palm's start: a path exists
    with pytest.raises(ValueError, match="another scene"):
        plan_grasp(sample_scene(6, "box"), pregrasp=pre)
    with pytest.raises(ValueError, match="another config"):
        plan_grasp(scene, PlannerConfig(tip_step=0.0016), pregrasp=pre)
    custom = plan_pregrasp(scene, PlannerConfig(tip_step=0.0016))
    n_custom = (plan_grasp(scene, pregrasp=custom).phase == "grasp").sum()
    assert n_custom < (plan.phase == "grasp").sum()  # the pregrasp's config, kept: longer fingertip steps


def test_finger_gaps_tell_fingers_that_pass_through_each_other():
    from fm2gym.hand import HandSpec
    from fm2gym.planner import _closed_hand, _finger_gaps

    spec = HandSpec.three_finger()
    at = np.zeros((1, 3)), np.eye(3)
    assert _finger_gaps(spec, _closed_hand(spec, *at, spec.open_angles()[None]))[0] > 0.01  # open hand: 12.7 mm
    q = np.random.default_rng(0).uniform(spec.lower(), spec.upper(), (2000, 3, 3))
    gaps = _finger_gaps(spec, _closed_hand(spec, np.zeros((2000, 3)), np.eye(3), q))
    worst = q[np.argmin(gaps)]
    assert gaps.min() < 0  # some joint angles within the limits put one finger through another
    # The same gap from the fingers' centre lines sampled ten times finer, link radii subtracted.
    fk = spec.forward(worst[None], None, None).points[0]  # (F, 4, 3)
    s = np.linspace(0, 1, 101)[:, None]
    lines = [np.concatenate([a + s * (b - a) for a, b in zip(f[:-1], f[1:], strict=True)]) for f in fk]
    fine = min(
        np.linalg.norm(lines[i][:, None] - lines[j][None], axis=-1).min()
        - spec.fingers[i].radius
        - spec.fingers[j].radius
        for i in range(3)
        for j in range(i + 1, 3)
    )
    assert gaps.min() == pytest.approx(fine, abs=0.001)


def test_every_refusal_names_its_reason():
    from fm2gym.hand import HandSpec

    def too_big(kind, size, hand):  # an object wider than the hand spans
        scene = sample_scene(0, kind, hand=hand)
        position = (*scene.object.position[:2], size[-1])
        return dataclasses.replace(scene, object=dataclasses.replace(scene.object, size=size, position=position))

    with pytest.raises(
        GraspPlanningError,
        match=r"no contact set of a box of size \(0.045, 0.045, 0.03\) within the "
        "reach of the 5 fingers of five_finger_hand",
    ):
        plan_grasp(too_big("box", (0.045, 0.045, 0.03), HandSpec.five_finger()))
    with pytest.raises(
        GraspPlanningError, match=r"no feasible precision grasp: ball cradle .+: no stand-off reaches every contact"
    ):
        plan_grasp(too_big("sphere", (0.06,), HandSpec.three_finger()))


def _five_finger_plans(kind: str, seeds) -> int:
    from fm2gym.hand import HandSpec

    hand, ok = HandSpec.five_finger(), 0
    for seed in seeds:
        plan = plan_grasp(sample_scene(np.random.default_rng(seed), kind, hand=hand))
        m = plan.metrics
        assert plan.angles.shape[1] == 5 and m["contact_error_max"] <= 0.002 and m["epsilon"] > 0
        ok += bool(m["success"])
    return ok


@pytest.mark.parametrize("kind", ["box", "cylinder", "sphere"])
def test_the_five_finger_hand_plans_a_precision_grasp(kind):
    assert _five_finger_plans(kind, range(40000, 40003)) == 3


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["box", "cylinder", "sphere"])
def test_the_five_finger_hand_plans_95_percent_of_50_scenes(kind):
    ok = 0
    for seed in range(40000, 40050):
        try:
            ok += _five_finger_plans(kind, [seed])
        except GraspPlanningError:
            pass
    assert ok >= 48


def _laws_step_by_step(pre):
    """The approach's laws as the paper reads them, one plan step at a time (the planner reads them in
    batches): the leader's step along its route, W there, eqs. (4)-(5) or (6)-(7), each fingertip's grey level
    after the step, and the finger that passed its maximum held."""
    from fm2gym import formation
    from fm2gym.metrics import arc_lengths

    scene, cfg, spec, rot = pre.scene, pre.config, pre.scene.hand, pre.palm_rotation
    path = pre.approach.palm_path.points
    route = np.vstack([path, pre.pregrasp[None]])
    arc = arc_lengths(route)
    w_leader = formation.laws_map(scene, pre.grid.lower, pre.grid.upper, cfg.laws_saturation)
    radii = np.array([f.radius for f in spec.fingers])
    stop = float(w_leader(pre.pregrasp))
    seg = pre.pregrasp - path[-1]
    stretch = pre.pregrasp - np.outer(np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(seg) / 0.005) + 1)), seg)
    grey = formation.tip_map(scene, stretch[:, None, :], rot, radii, cfg.tip_saturation)

    def tips_of(q):
        return grey(stretch[:, None, :] + spec.fingertips(q, np.zeros(3), rot)[None]).min(axis=0)

    q, s, stage = np.asarray(scene.start_angles, dtype=float), 0.0, "open"
    w, tips, active = float(w_leader(route[0])), tips_of(q), np.ones(spec.n_fingers, bool)
    rows, switch = [(route[0], q, w, 0.0, tips, stage)], None
    while s < arc[-1] and not (stage == "close" and w <= stop + 1e-12):
        ds = min(cfg.palm_step if stage == "open" else cfg.close_step, arc[-1] - s)
        s += ds
        p = np.array([np.interp(s, arc, route[:, k]) for k in range(3)])
        w_new = float(w_leader(p))
        dw = w_new - w
        if stage == "open" and dw / ds < -1e-9:
            stage, switch = "close", len(rows)
        if stage == "open":
            q = formation.opening_step(spec, q, w_new)
            tips = tips_of(q)
        else:
            q_new = formation.closing_step(spec, q, dw, cfg.k1, cfg.k2, active)
            tips_new = tips_of(q_new)
            passed = active & formation.tip_past_maximum(tips_new - tips)
            if passed.any():
                active &= ~passed
                q_new[passed] = q[passed]
                tips_new = tips_of(q_new)
            q, tips = q_new, tips_new
        w = w_new
        rows.append((p, q.copy(), w, dw / ds, tips, stage))
    return rows, switch


@pytest.mark.parametrize(
    "kind,seed,hand",
    [
        ("box", 3, "three"),
        ("cylinder", 11, "three"),
        ("sphere", 7, "three"),
        ("random", 40, "three"),
        ("cylinder", 12, "five"),
    ],
)
def test_the_batched_laws_give_the_step_by_step_rows(kind, seed, hand):
    from fm2gym.hand import HandSpec
    from fm2gym.planner import plan_pregrasp

    spec = HandSpec.five_finger() if hand == "five" else None
    pre = plan_pregrasp(sample_scene(seed, kind, clutter=2 if kind == "random" else 0, hand=spec))
    rows, switch = _laws_step_by_step(pre)
    app = pre.approach
    assert app.switch_step == switch and app.stop_step == len(rows) - 1
    assert list(app.phase) == [r[5] for r in rows]
    assert (app.phase == "close").sum() > 1 and (app.phase == "open").sum() > 1
    # Bit for bit: the batched queries keep each point's (and each angle set's) products as a step's.
    for k, got in enumerate((app.palm_positions, app.angles, app.leader_grey, app.leader_grey_gradient, app.tip_grey)):
        np.testing.assert_array_equal(got, np.array([r[k] for r in rows]))


def _imported_modules(path) -> set[str]:
    """Every module ``path`` imports, at its top, inside functions and under ``if TYPE_CHECKING:`` alike."""
    import ast

    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found.update(f"{node.module}.{a.name}" for a in node.names)
    return found


def test_the_planning_package_has_no_import_circle_and_imports_neither_fields_nor_planner():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "fm2gym"
    modules = {f"fm2gym.planning.{f.stem}": f for f in (root / "planning").glob("*.py") if f.stem != "__init__"}
    graph = {name: _imported_modules(path) for name, path in modules.items()}
    for name, deps in graph.items():
        assert not deps & {"fm2gym.fields", "fm2gym.planner", "fm2gym.planning"}, f"{name} imports {deps}"
    graph = {name: deps & set(modules) - {name} for name, deps in graph.items()}
    done: set[str] = set()

    def walk(name, stack):  # depth first: a module met again on the stack closes a circle
        for dep in sorted(graph[name]):
            assert dep not in stack, "import circle: " + " -> ".join([*stack, dep])
            if dep not in done:
                walk(dep, [*stack, dep])
        done.add(name)

    for name in sorted(graph):
        walk(name, [name])
    # fields builds on the planner at run time: no annotation-only import of it.
    fields = _imported_modules(root / "fields.py")
    assert "fm2gym.planning.grasp_phase" in fields and "fm2gym.planner" not in fields


def test_plain_fm_plans_the_same_scene_and_the_routes_sharpest_turn_is_reported():
    scene = sample_scene(1000, "random", clutter=4)
    fm2_plan = plan_grasp(scene)
    fm_plan = plan_grasp(scene, PlannerConfig(path_method="fm"))
    for plan in (fm2_plan, fm_plan):
        assert plan.metrics["success"] == 1.0
        assert plan.metrics["max_turn_deg"] == pytest.approx(np.degrees(plan.metrics["palm_max_turning_angle"]))
    # Plain FM's waves run at uniform speed in free space; FM2's slow near the obstacles.
    v_fm, v_fm2 = fm_plan.first_stage.waves.velocity, fm2_plan.first_stage.waves.velocity
    free = v_fm > 0
    assert np.all(v_fm[free] == 1.0) and np.any(v_fm2[free] < 1.0)
    assert not np.array_equal(fm_plan.palm_positions, fm2_plan.palm_positions)
    with pytest.raises(ValueError, match="path_method must be one of"):
        PlannerConfig(path_method="astar")
