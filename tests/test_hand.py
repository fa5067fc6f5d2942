"""The hand: spec validation, FK/IK round trips, limits and coupling, workspaces, stand-offs, the URDF."""

import dataclasses

import numpy as np
import pytest

from fm2gym.hand import DEG, HandSpec
from fm2gym.urdf import asset_path, cylinder_hull_obj, cylinder_hull_path, hand_urdf, joint_names
from fm2gym.workspace import finger_workspace, standoff_range

SPECS = {"three": HandSpec.three_finger(), "five": HandSpec.five_finger()}


@pytest.fixture(params=sorted(SPECS), ids=sorted(SPECS))
def spec(request):
    return SPECS[request.param]


def test_three_finger_hand_is_the_default_and_the_open_pose_is_the_papers():
    spec = HandSpec.three_finger()
    assert [f.name for f in spec.fingers] == ["thumb", "index", "middle"]
    open_ = spec.open_angles()
    np.testing.assert_allclose(open_[:, 1], 90 * DEG)  # beta = 90 deg
    np.testing.assert_allclose(open_[:, 2], 0.0)  # alpha = 0
    np.testing.assert_allclose(np.abs(open_[1:, 0]), 10 * DEG)  # gamma = +-10 deg
    tips = spec.fingertips(open_)
    # Open: every finger straight along the palm normal, so the tips stand a full finger length above the bases.
    for f, tip in zip(spec.fingers, tips, strict=True):
        assert tip[2] == pytest.approx(f.base[2] + f.reach * np.cos(f.open[0]))
    assert HandSpec.five_finger().n_fingers == 5


def test_fk_then_ik_round_trips_within_half_a_millimetre(spec):
    rng = np.random.default_rng(0)
    q = spec.sample_angles(rng, 1000)
    palm_pos, palm_quat = (
        np.array([0.3, -0.1, 0.5]),
        np.array([0.2, -0.3, 0.1, 0.9]) / np.linalg.norm([0.2, -0.3, 0.1, 0.9]),
    )
    tips = spec.fingertips(q, palm_pos, palm_quat)
    worst = 0.0
    for b in range(len(q)):
        for f in range(spec.n_fingers):
            res = spec.inverse(f, tips[b, f], palm_pos, palm_quat)
            assert res.reachable
            assert np.all(res.angles >= spec.fingers[f].lower()) and np.all(res.angles <= spec.fingers[f].upper())
            worst = max(worst, res.residual)
            # The solution's own FK (with the coupled distal joint) lands on the target.
            sol = spec.open_angles()
            sol[f] = res.angles
            np.testing.assert_allclose(spec.fingertips(sol, palm_pos, palm_quat)[f], tips[b, f], atol=5e-4)
    assert worst < 5e-4


def test_forward_and_fingertips_agree_and_coupling_is_applied(spec):
    rng = np.random.default_rng(1)
    q = spec.sample_angles(rng, (4, 7))
    fk = spec.forward(q)
    assert fk.points.shape == (4, 7, spec.n_fingers, 4, 3)
    np.testing.assert_allclose(fk.fingertips, spec.fingertips(q), atol=1e-12)
    # Link lengths are constant (the formation's fixed links), whatever the angles.
    links = np.linalg.norm(np.diff(fk.points, axis=-2), axis=-1)
    np.testing.assert_allclose(links, np.broadcast_to([f.lengths for f in spec.fingers], links.shape), atol=1e-12)
    # The distal phalanx bends by coupling * alpha relative to the intermediate one.
    seg = np.diff(fk.points, axis=-2)
    cos = np.einsum("...i,...i", seg[..., 1, :], seg[..., 2, :]) / (links[..., 1] * links[..., 2])
    coupling = np.array([f.coupling for f in spec.fingers])
    np.testing.assert_allclose(np.arccos(np.clip(cos, -1, 1)), coupling * q[..., 2], atol=1e-6)
    frames = fk.tip_frames
    np.testing.assert_allclose(
        frames @ np.swapaxes(frames, -1, -2), np.broadcast_to(np.eye(3), frames.shape), atol=1e-12
    )


def test_unreachable_target_gives_closest_configuration_and_a_flag():
    spec = HandSpec.three_finger()
    far = spec.inverse("thumb", (0.0, 0.0, 0.5))
    assert not far.reachable
    assert far.residual == pytest.approx(0.5 - spec.fingers[0].reach - 0.0, abs=0.02)
    assert spec.within_limits(np.where(np.arange(3)[:, None] == 0, far.angles, spec.open_angles()))
    behind = spec.inverse("index", (0.0, 0.0, -0.2))  # behind the palm
    assert not behind.reachable and np.isfinite(behind.residual)
    with pytest.raises(ValueError, match="target"):
        spec.inverse(0, (np.nan, 0, 0))
    with pytest.raises(ValueError, match="unknown finger 'pinky'"):
        spec.inverse("pinky", (0, 0, 0.1))


def _with_finger(spec, **changes):
    finger = dataclasses.replace(spec.fingers[0], **changes)
    return lambda: dataclasses.replace(spec, fingers=(finger,) + spec.fingers[1:])


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(lengths=(0.04, 0.0, 0.02)), "lengths"),
        (dict(lengths=(0.04, -0.01, 0.02)), "lengths"),
        (dict(limits=((0.2, -0.2), (0, 1), (0, 1))), "gamma limits"),
        (dict(limits=((-0.2, 0.2), (1.0, 1.0), (0, 1))), "beta limits"),
        (dict(coupling=2.5), "coupling"),
        (dict(coupling=-0.1), "coupling"),
        (dict(closing=(0.0, 0.0, 1.0)), "closing"),
        (dict(open=(0.0, 3.0, 0.0)), "open beta"),
    ],
)
def test_bad_specs_raise_value_error(change, match):
    with pytest.raises(ValueError, match=match):
        _with_finger(HandSpec.three_finger(), **change)()


def test_bad_hand_level_specs():
    spec = HandSpec.three_finger()
    with pytest.raises(ValueError, match="unique"):
        dataclasses.replace(spec, fingers=(spec.fingers[0], spec.fingers[0]))
    with pytest.raises(ValueError, match="palm_half_extents"):
        dataclasses.replace(spec, palm_half_extents=(0.04, 0.0, 0.01))
    with pytest.raises(ValueError, match="angles must have shape"):
        spec.forward(np.zeros((2, 3)))


@pytest.mark.parametrize("name", sorted(SPECS))
def test_workspace_holds_every_reachable_point_and_nothing_farther_than_a_voxel(name, tmp_path, monkeypatch):
    monkeypatch.setenv("FM2GYM_CACHE", str(tmp_path))
    spec = SPECS[name]
    spacing = 0.005
    rng = np.random.default_rng(2)
    fingers = range(spec.n_fingers) if name == "three" else (0, 4)
    for f in fingers:
        ws = finger_workspace(spec, f, spacing)
        tips = spec.fingertips(spec.sample_angles(rng, 20000))[:, f]
        assert ws.contains(tips).all(), "a reachable fingertip point falls outside the mask"
        centres = ws.grid.cell_centres()[ws.mask]
        pick = centres[rng.choice(len(centres), 150, replace=False)]
        distance = np.array([spec.inverse(f, c).residual for c in pick])  # distance to the reachable set
        assert distance.max() <= spacing * 1.0001, "a mask voxel lies farther than one voxel from the reach"
        # Voxels clearly out of reach are not in the mask.
        assert not ws.contains([[0.0, 0.0, -0.2]])[0]


def test_workspace_is_cached_in_memory_and_on_disk(tmp_path, monkeypatch):
    monkeypatch.setenv("FM2GYM_CACHE", str(tmp_path))
    spec = HandSpec.three_finger()
    a = finger_workspace(spec, 1, 0.006)
    assert finger_workspace(spec, 1, 0.006) is a
    files = list((tmp_path / "workspaces").glob(f"{spec.key()}_index_*.npz"))
    assert len(files) == 1
    from fm2gym import workspace

    workspace._cached.cache_clear()
    b = finger_workspace(spec, 1, 0.006)
    assert b is not a and np.array_equal(a.mask, b.mask) and a.grid == b.grid
    with pytest.raises(ValueError, match="spacing"):
        finger_workspace(spec, 1, 0.0)


def test_the_shipped_workspaces_are_the_current_specs_and_load_without_computing(tmp_path, monkeypatch):
    from fm2gym import workspace
    from fm2gym.planner import PlannerConfig

    monkeypatch.setenv("FM2GYM_CACHE", str(tmp_path))  # an empty user cache
    spec, spacing = HandSpec.three_finger(), PlannerConfig().grasp_spacing
    for f in range(spec.n_fingers):
        shipped = workspace.shipped_dir() / workspace.file_name(spec, f, spacing)
        assert shipped.is_file(), "run `python scripts/make_workspaces.py` and commit fm2gym/assets/workspaces/"
    workspace._cached.cache_clear()
    monkeypatch.setattr(workspace, "_compute", lambda *a: pytest.fail("a shipped workspace was computed"))
    masks = [finger_workspace(spec, f, spacing) for f in range(spec.n_fingers)]
    assert all(ws.mask.any() for ws in masks) and not (tmp_path / "workspaces").exists()
    workspace._cached.cache_clear()


@pytest.mark.slow
def test_the_shipped_workspaces_equal_a_fresh_computation():
    from fm2gym import workspace
    from fm2gym.planner import PlannerConfig

    spec, spacing = HandSpec.three_finger(), PlannerConfig().grasp_spacing
    for f in range(spec.n_fingers):
        shipped = finger_workspace(spec, f, spacing)
        fresh = workspace._compute(spec, f, spacing)
        assert shipped.grid == fresh.grid and np.array_equal(shipped.mask, fresh.mask)


def test_standoff_range_makes_every_contact_reachable():
    spec = HandSpec.three_finger()
    # Fingertip centres on a box 40 mm across: the thumb on its -y face, the fingers on its +-x faces.
    contacts = np.array([[0.0, -0.027, 0.0], [0.021, 0.009, 0.0], [-0.021, 0.009, 0.0]])
    lo, hi = standoff_range(spec, contacts)
    assert 0 < lo < hi
    for h in np.arange(lo, hi + 1e-9, 0.001):
        assert all(spec.inverse(i, contacts[i] + (0, 0, h)).reachable for i in range(3)), h
    assert not spec.inverse(0, contacts[0] + (0, 0, hi + 0.02)).reachable
    assert standoff_range(spec, contacts * 10) is None  # a 40 cm object cannot be grasped
    bad = contacts.copy()
    bad[2, 0] = np.nan  # the last finger's: asked only if the others reach, checked first
    with pytest.raises(ValueError, match="contacts must be finite"):
        standoff_range(spec, bad * np.array([[10.0], [1.0], [1.0]]))


@pytest.mark.parametrize("name", ["three_finger", "five_finger"])
def test_standoff_range_is_the_longest_run_of_the_full_scan(name):
    # standoff_range asks each finger only at the stand-offs every finger before it reaches: the same range
    # as asking every finger at every scanned stand-off.
    from fm2gym.planner import plan_pregrasp
    from fm2gym.scene import sample_scene

    spec = getattr(HandSpec, name)()
    rng = np.random.default_rng(8)
    pre = plan_pregrasp(sample_scene(4, "box", hand=spec))
    base = (pre.tip_targets - pre.scene.object.position) @ pre.palm_rotation  # fingertip centres, palm axes
    found = 0
    for k in range(12):
        contacts = base * (1 + 0.01 * k) + rng.normal(0, 0.0002 * k, base.shape)
        step = 0.0005
        top = max(f.reach for f in spec.fingers) + float(np.abs(contacts[:, 2]).max())
        heights = np.arange(0.0, top + step, step)
        ok = np.all([spec.reachable(i, contacts[i] + np.outer(heights, (0, 0, 1)))[0] for i in range(len(base))], 0)
        got = standoff_range(spec, contacts, step=step)
        if not ok.any():
            assert got is None
            continue
        found += 1
        runs = np.split(np.arange(len(ok)), np.nonzero(np.diff(ok.astype(int)))[0] + 1)
        best = max((r for r in runs if ok[r[0]]), key=len)
        assert got == (heights[best[0]], heights[best[-1]])
    assert found >= 4  # feasible sets among them, and infeasible ones


def test_committed_urdfs_match_the_generated_ones(spec):
    committed = asset_path(spec).read_text()
    assert committed == hand_urdf(spec), "run `python scripts/make_urdf.py` and commit fm2gym/assets/"


def test_committed_cylinder_hull_is_the_generated_prism():
    assert cylinder_hull_path().read_text() == cylinder_hull_obj(), "run `python scripts/make_urdf.py`"
    vertices = np.array(
        [line.split()[1:] for line in cylinder_hull_obj().splitlines() if line.startswith("v ")], dtype=float
    )
    assert vertices.shape == (96, 3)
    np.testing.assert_allclose(np.hypot(vertices[:, 0], vertices[:, 1]), 1.0)
    assert sorted(set(vertices[:, 2])) == [-1.0, 1.0]


def test_urdf_loads_in_pybullet_and_agrees_with_forward_kinematics(spec):
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

    client = BulletClient(pybullet.DIRECT)
    try:
        pos = np.array([0.1, -0.2, 0.3])
        quat = np.array([0.1, 0.2, 0.3, 0.9]) / np.linalg.norm([0.1, 0.2, 0.3, 0.9])
        body = client.loadURDF(str(asset_path(spec)), pos, quat, useFixedBase=True)
        index = {client.getJointInfo(body, j)[1].decode(): j for j in range(client.getNumJoints(body))}
        rng = np.random.default_rng(3)
        for _ in range(50):
            q = spec.sample_angles(rng)
            for f, names in enumerate(joint_names(spec)):
                values = (*q[f], spec.fingers[f].coupling * q[f, 2])
                for name, value in zip(names, values, strict=True):
                    client.resetJointState(body, index[name], value)
            fk = spec.forward(q, pos, quat)
            for f, finger in enumerate(spec.fingers):
                for k, joint in ((0, "gamma"), (1, "alpha"), (2, "distal"), (3, "tip")):
                    state = client.getLinkState(body, index[f"{finger.name}_{joint}"], computeForwardKinematics=True)
                    assert np.linalg.norm(np.array(state[4]) - fk.points[f, k]) < 1e-3
                tip = client.getLinkState(body, index[f"{finger.name}_tip"], computeForwardKinematics=True)
                frame = np.array(client.getMatrixFromQuaternion(tip[5])).reshape(3, 3)
                np.testing.assert_allclose(frame, fk.tip_frames[f], atol=1e-6)
        # Sane masses: positive, and a hand of a few hundred grams.
        free = client.loadURDF(str(asset_path(spec)), pos, quat, useFixedBase=False)
        masses = [client.getDynamicsInfo(free, j)[0] for j in range(-1, client.getNumJoints(free))]
        assert all(m > 0 for m in masses) and 0.3 < sum(masses) < 1.5
    finally:
        client.disconnect()


def test_reachable_for_many_targets_agrees_with_one_inverse_per_target():
    spec = HandSpec.three_finger()
    rng = np.random.default_rng(3)
    for f, finger in enumerate(spec.fingers):
        q = rng.uniform(finger.lower(), finger.upper(), (200, 3))
        on = np.array(
            [spec.forward(np.where(np.arange(3)[:, None] == f, qi, spec.open_angles())).fingertips[f] for qi in q]
        )
        around = spec.forward(spec.open_angles()).fingertips[f] + rng.normal(0, 0.05, (200, 3))
        pts = np.vstack([on, on + rng.normal(0, 0.01, on.shape), around])
        ok, angles = spec.reachable(f, pts)
        single = [spec.inverse(f, p, closest=False) for p in pts]
        np.testing.assert_array_equal(ok, [s.reachable for s in single])
        np.testing.assert_allclose(angles, [s.angles for s in single], atol=1e-9)
        assert ok[:200].all() and not ok.all()  # every point of the finger's own reach, and not the rest
        # At the joint limits, where the chain's length is flat in alpha, the angles may differ; both reach.
        lo, hi = np.array(finger.lower()), np.array(finger.upper())
        q_lim = lo + (hi - lo) * rng.integers(0, 2, (100, 3))
        at = np.array(
            [spec.forward(np.where(np.arange(3)[:, None] == f, qi, spec.open_angles())).fingertips[f] for qi in q_lim]
        )
        ok, angles = spec.reachable(f, at)
        np.testing.assert_array_equal(ok, [spec.inverse(f, p, closest=False).reachable for p in at])
        full = np.broadcast_to(spec.open_angles(), (100, 3, 3)).copy()
        full[:, f] = angles
        assert ok.sum() > 50 and np.linalg.norm(spec.fingertips(full)[:, f] - at, axis=1)[ok].max() <= 1e-6
    with pytest.raises(ValueError, match="targets must be finite"):
        spec.reachable(0, [[np.nan, 0.0, 0.1]])
    with pytest.raises(ValueError, match="palm_position"):
        spec.reachable(0, [[0.0, 0.0, 0.1]], palm_position=(0.0, 0.0))


def test_link_hulls_is_physics_only_and_checked():
    three, five = HandSpec.three_finger(), HandSpec.five_finger()
    assert three.link_hulls and not five.link_hulls
    # The workspaces' cache key is the kinematics': how the physics simulates the links leaves it.
    assert dataclasses.replace(five, link_hulls=True).key() == five.key()
    with pytest.raises(ValueError, match="link_hulls must be True or False, got 'yes'"):
        dataclasses.replace(three, link_hulls="yes")


def test_the_stock_hands_by_name_and_resolve_hand():
    from fm2gym.hand import HANDS, resolve_hand

    assert tuple(HANDS) == ("three_finger", "five_finger")
    assert resolve_hand("five_finger") == HandSpec.five_finger()
    custom = dataclasses.replace(HandSpec.three_finger(), name="my_hand")
    assert resolve_hand(custom) is custom
    for bad in ("six_finger", 3, None):
        message = f"hand must be one of ('three_finger', 'five_finger') or a fm2gym.hand.HandSpec, got {bad!r}"
        with pytest.raises(ValueError) as err:
            resolve_hand(bad)
        assert str(err.value) == message


def test_the_hand_module_does_not_import_the_workspaces():
    import ast
    from pathlib import Path

    import fm2gym.hand

    tree = ast.parse(Path(fm2gym.hand.__file__).read_text())
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert "fm2gym.workspace" not in imported and not hasattr(HandSpec, "workspace")
