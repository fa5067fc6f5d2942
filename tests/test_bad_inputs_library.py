"""Bad input to the library and the command line (issue 35, points 9, 10 and 12): every bad value named before
the work is done, in a ValueError or a usage error, never a traceback from NumPy, h5py, json or Minari.

- 9: the FM2 core's numeric arguments (``fm2gym.fm2``): a string, a bool or a value it cannot plan with.
- 10: the command line's ``--out``, ``--seed`` and ``--env`` (as subprocesses, with timeouts), and a corrupt
  Minari dataset given to :mod:`fm2gym.demos`.
- 12: a hand whose finger workspaces would exceed ``fm2gym.workspace.MAX_WORKSPACE_CELLS``.
"""

import dataclasses
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

import fm2gym  # noqa: F401 - registers the ids
from fm2gym import fm2
from fm2gym.hand import HandSpec

# ---------------------------------------------------------------------------------------------------------- 9


def _scene():
    occupancy = np.zeros((20, 20), bool)
    occupancy[8:12, 3:17] = True  # a wall between the start and the goal
    return occupancy, (10.0, 1.0), (10.0, 18.0)


@pytest.mark.parametrize("spacing", [1e-200, 1e-30, 1e300, (1.0, 1e-200)])
def test_fm2_refuses_a_spacing_it_cannot_plan_at(spacing):
    occupancy, start, goal = _scene()
    s = np.max(spacing)
    with pytest.raises(ValueError, match=r"spacing must be a cell size in metres in \[1e-09, 1e\+09\] \(SPACING_RANGE"):
        fm2.plan(occupancy, np.multiply(start, s), np.multiply(goal, s), spacing=spacing)
    for call in (fm2.distance_map, fm2.velocity_map):
        with pytest.raises(ValueError, match="spacing must be"):
            call(occupancy, spacing)


@pytest.mark.parametrize("spacing", [1e-9, 1e9])
def test_fm2_plans_the_same_path_at_either_end_of_its_spacing_range(spacing):
    occupancy, start, goal = _scene()
    unit = fm2.plan(occupancy, start, goal)
    scaled = fm2.plan(occupancy, np.multiply(start, spacing), np.multiply(goal, spacing), spacing=spacing)
    assert len(scaled.points) == len(unit.points)
    np.testing.assert_allclose(scaled.points / spacing, unit.points, atol=1e-5)


def test_fm2_plans_with_a_saturation_far_beyond_the_grids_distances():
    occupancy, start, goal = _scene()
    unit = fm2.plan(occupancy, start, goal)  # W = d / d.max(): the shape of every W beyond the largest distance
    for saturation in (1e13, 1e20, 1e60):  # once an "unreachable" goal: skfmm lost the speeds below 1e-12
        far = fm2.plan(occupancy, start, goal, saturation=saturation)
        assert len(far.points) == len(unit.points)
        np.testing.assert_allclose(far.points, unit.points, atol=1e-6)
    with pytest.raises(ValueError, match=r"saturation must be at most 1e\+100 times the largest distance"):
        fm2.plan(occupancy, start, goal, saturation=1e200)


def test_fm2_refuses_an_origin_too_far_from_zero_for_its_cells():
    occupancy, start, goal = _scene()
    far = 1e13  # float64 then places a point to 2e-3 of a cell, and at 1e14 the path changed
    with pytest.raises(ValueError, match=r"origin \(1e\+13, 1e\+13\) puts the grid.s cells up to .*\(MAX_COORDINATE"):
        fm2.plan(occupancy, np.add(start, far), np.add(goal, far), origin=(far, far))


_OCC = np.zeros((10, 10), bool)
_W = fm2.velocity_map(_OCC)
_T = fm2.arrival_time(_W, (8.0, 8.0))


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda v: fm2.velocity_map(_OCC, saturation=v), "saturation"),
        (lambda v: fm2.plan(_OCC, (1, 1), (8, 8), saturation=v), "saturation"),
        (lambda v: fm2.waves(_OCC, (8, 8), saturation=v), "saturation"),
        (lambda v: fm2.grey_level([0.5], v), "saturation"),
        (lambda v: fm2.plan(_OCC, (1, 1), (8, 8), step=v), "step"),
        (lambda v: fm2.waves(_OCC, (8, 8)).path((1, 1), step=v), "step"),
        (lambda v: fm2.descend(_T, (1, 1), step=v), "step"),
        (lambda v: fm2.plan(_OCC, (1, 1), (8, 8), spacing=v), "spacing"),
        (lambda v: fm2.distance_map(_OCC, spacing=v), "spacing"),
        (lambda v: fm2.velocity_map(_OCC, spacing=v), "spacing"),
        (lambda v: fm2.arrival_time(_W, (8, 8), spacing=v), "spacing"),
        (lambda v: fm2.descend(_T, (1, 1), spacing=v), "spacing"),
        (lambda v: fm2.plan(_OCC, (1, 1), (8, 8), origin=(v, v)), "origin"),
        (lambda v: fm2.plan(_OCC, (v, v), (8, 8)), "start"),
        (lambda v: fm2.plan(_OCC, (1, 1), (v, v)), "goal"),
        (lambda v: fm2.arrival_time(_W, (v, v)), "goal"),
        (lambda v: fm2.descend(_T, (1, 1), max_steps=v), "max_steps"),
    ],
)
@pytest.mark.parametrize("value", ["0.5", True])
def test_fm2_numeric_arguments_of_another_type_are_named(call, name, value):
    # once a TypeError naming nothing ('<=' not supported between 'str' and 'float'), or True taken as 1.0
    with pytest.raises(ValueError, match=rf"{name} must be .*, got .*{value!r}"):
        call(value)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: fm2.descend(_T, (1, 1), max_steps=0), r"max_steps must be a whole number of steps of at least 1"),
        (lambda: fm2.descend(_T, (1, 1), max_steps=2.5), r"max_steps must be a whole number"),
        (lambda: fm2.descend(_T, (1, 1), stats="x"), r"stats must be a dict"),
        (lambda: fm2.grey_level([0.5], 0.0), r"saturation must be a positive, finite distance in metres, got 0.0"),
        (lambda: fm2.grey_level([0.5], None), r"saturation must be a positive, finite distance"),
        (lambda: fm2.arrival_time(~_OCC, (8, 8)), r"velocity must be .*got an array of dtype bool"),
        (lambda: fm2.arrival_time(np.full((10, 10), "1"), (8, 8)), r"velocity must be .*dtype <U1"),
        (lambda: fm2.plan(_OCC, (1, 1), (8, 8), distance="manhattan"), r"distance must be one of \('edt'"),
        (lambda: fm2.plan(_OCC, (1, 1), (8, 8), saturation=np.array([1.0, 2.0])), r"saturation must be"),
    ],
)
def test_fm2_other_bad_values_are_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_fm2_numbers_of_numpy_types_still_plan():
    path = fm2.plan(
        _OCC, np.array([1, 1]), (8.0, 8.0), spacing=np.float32(1), saturation=np.int64(2), step=np.float64(0.5)
    )
    np.testing.assert_allclose(path.points[-1], (8, 8))


# --------------------------------------------------------------------------------------------------------- 10


def _cli(*args, cwd=None, timeout=60) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "fm2gym.cli", *args], capture_output=True, text=True, timeout=timeout, cwd=cwd
    )


_WRITERS = [
    ("plan",),
    ("expert", "--episodes", "1"),
    ("collect", "--episodes", "1"),
    ("figures", "fm2"),
    ("demo",),
    ("sweep", "sweep.yml"),
    ("report", "a_sweep"),
]


@pytest.mark.parametrize("command", _WRITERS, ids=lambda c: c[0])
def test_cli_refuses_an_out_that_is_a_file_before_the_work(tmp_path, command):
    out = tmp_path / "a_file"
    out.write_text("not a folder")
    t0 = time.perf_counter()
    done = _cli(*command, "--out", str(out))
    assert done.returncode == 2, done.stderr[-800:]
    assert f"--out {str(out)!r} is an existing file, not a folder" in done.stderr and "Traceback" not in done.stderr
    assert time.perf_counter() - t0 < 30 and out.read_text() == "not a folder"


@pytest.mark.parametrize("command", _WRITERS[:3], ids=lambda c: c[0])
def test_cli_refuses_an_out_it_cannot_make(tmp_path, command):
    (tmp_path / "a_file").write_text("")
    os.symlink(tmp_path / "nowhere", tmp_path / "a_broken_link")
    for out, what in ((tmp_path / "a_file" / "sub", "a file"), (tmp_path / "a_broken_link" / "sub", "a broken link")):
        done = _cli(*command, "--out", str(out))
        assert done.returncode == 2, done.stderr[-800:]
        assert f"--out {str(out)!r} cannot be made" in done.stderr and f"is {what}, not a folder" in done.stderr


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write in any folder")
def test_cli_refuses_an_out_in_a_folder_it_may_not_write(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    try:
        done = _cli("plan", "--out", str(locked / "plan"))
    finally:
        locked.chmod(0o755)
    assert done.returncode == 2 and f"--out {str(locked / 'plan')!r} is not writable" in done.stderr, done.stderr


@pytest.mark.parametrize("command", [("plan",), ("collect", "--episodes", "1")], ids=lambda c: c[0])
def test_cli_refuses_a_negative_seed(tmp_path, command):
    done = _cli(*command, "--seed", "-1", "--out", str(tmp_path / "out"))
    assert done.returncode == 2, done.stderr[-800:]
    assert "--seed must be a non-negative whole number" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("command", ["expert", "collect"])
def test_cli_says_an_env_is_not_an_fm2gym_env(tmp_path, command):
    done = _cli(command, "--env", "CartPole-v1", "--episodes", "1", "--out", str(tmp_path / "out"))
    assert done.returncode == 2, done.stderr[-800:]
    assert "--env 'CartPole-v1' is not an fm2gym environment" in done.stderr and "Traceback" not in done.stderr


def test_collect_says_an_env_is_not_an_fm2gym_env(tmp_path):
    from fm2gym import demos

    assert demos.is_fm2gym_env("fm2gym/Grasp-v1") and not demos.is_fm2gym_env("CartPole-v1")
    with pytest.raises(ValueError, match="env_id 'CartPole-v1' is not an fm2gym environment"):
        demos.collect("CartPole-v1", 1, tmp_path)
    (tmp_path / "a_file").write_text("")
    with pytest.raises(ValueError, match="out_dir .* is an existing file"):
        demos.collect("fm2gym/Grasp-v1", 1, tmp_path / "a_file")


DATASET_ID = "fm2gym/grasp/expert-v1"


@pytest.fixture(scope="module")
def dataset_root(tmp_path_factory):
    from fm2gym import demos

    root = tmp_path_factory.mktemp("datasets")
    demos.collect("fm2gym/Grasp-v1", 1, root, env_kwargs={"object": "box"}, progress=False)
    return root


def _truncate(path):
    with open(path, "r+b") as f:
        f.truncate(path.stat().st_size // 2)


def _edit_metadata(**changes):
    def edit(path):
        metadata = json.loads(path.read_text())
        metadata.update(changes)
        path.write_text(json.dumps(metadata))

    return edit


_CORRUPTIONS = {
    "truncated hdf5": ("main_data.hdf5", _truncate, "not a whole HDF5 file"),
    "empty hdf5": ("main_data.hdf5", lambda p: p.write_bytes(b""), "not a whole HDF5 file"),
    "random hdf5": ("main_data.hdf5", lambda p: p.write_bytes(os.urandom(4096)), "not a whole HDF5 file"),
    "no hdf5": ("main_data.hdf5", lambda p: p.unlink(), "the file is missing"),
    "bad JSON": ("metadata.json", lambda p: p.write_text('{"total_episodes": 1, '), "not JSON"),
    "JSON list": ("metadata.json", lambda p: p.write_text("[1, 2]"), "it holds a JSON list"),
    "no metadata": ("metadata.json", lambda p: p.unlink(), "the file is missing"),
    "bad count": ("metadata.json", _edit_metadata(total_episodes="one"), "TypeError"),
}


@pytest.mark.parametrize("corruption", sorted(_CORRUPTIONS))
def test_a_corrupt_dataset_is_named_with_what_is_wrong(dataset_root, tmp_path, corruption):
    from fm2gym import demos

    name, corrupt, why = _CORRUPTIONS[corruption]
    root = tmp_path / "copy"
    shutil.copytree(dataset_root, root)
    file = root / DATASET_ID / "data" / name
    corrupt(file)
    for load in (lambda: demos.load(DATASET_ID, root), lambda: demos.load_all(root)):
        with pytest.raises(ValueError) as err:
            load()
        assert f"dataset {DATASET_ID!r}: {file} cannot be read: " in str(err.value) and why in str(err.value)


def test_a_dataset_with_a_corrupt_collection_record_is_named(dataset_root, tmp_path):
    from fm2gym import demos

    root = tmp_path / "copy"
    shutil.copytree(dataset_root, root)
    file = root / DATASET_ID / "data" / "metadata.json"
    _edit_metadata(fm2gym="x")(file)
    with pytest.raises(ValueError, match=rf"{file} cannot be read: its 'fm2gym' entry is a str, not a JSON object"):
        demos.collection_info(demos.load(DATASET_ID, root))
    assert demos.collection_info(demos.load(DATASET_ID, dataset_root))["episodes"] == 1  # the intact one reads


# --------------------------------------------------------------------------------------------------------- 12


def _scaled(spec: HandSpec, k: float) -> HandSpec:
    fingers = tuple(dataclasses.replace(f, lengths=tuple(k * v for v in f.lengths)) for f in spec.fingers)
    return dataclasses.replace(spec, fingers=fingers)


def test_the_stock_hands_and_half_as_long_again_fingers_are_within_the_workspace_bound():
    from fm2gym.planning.types import PlannerConfig
    from fm2gym.workspace import MAX_WORKSPACE_CELLS, check_hand, workspace_cells

    spacing = PlannerConfig().grasp_spacing
    for spec in (HandSpec.three_finger(), HandSpec.five_finger()):
        check_hand(spec, spacing)
        check_hand(_scaled(spec, 1.5), spacing)
        assert max(workspace_cells(f, spacing) for f in spec.fingers) < MAX_WORKSPACE_CELLS / 5
        assert max(workspace_cells(f, spacing) for f in _scaled(spec, 1.6).fingers) < MAX_WORKSPACE_CELLS


@pytest.mark.parametrize("k", [2.0, 10 / 0.045])  # twice the stock lengths; 10 m fingers
def test_a_hand_whose_workspace_exceeds_the_bound_is_refused_by_name(tmp_path, monkeypatch, k):
    from fm2gym.workspace import check_hand, finger_workspace

    monkeypatch.setenv("FM2GYM_CACHE", str(tmp_path))
    spec = _scaled(HandSpec.three_finger(), k)
    match = r"finger 'thumb': its workspace at 4 mm cells would take [\d,]+ cells to compute, more than MAX_WORK"
    with pytest.raises(ValueError, match=match):
        check_hand(spec, 0.004)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=match):  # once 220 s (2x) or a MemoryError asking for 265 GiB (10 m)
        finger_workspace(spec, 0, 0.004)
    assert time.perf_counter() - t0 < 1.0
    with pytest.raises(ValueError, match="finger 'index'"):
        finger_workspace(spec, "index", 0.004, cache=False)


_RESET_A_LONG_FINGERED_HAND = """
import dataclasses, gymnasium as gym, fm2gym
from fm2gym.hand import HandSpec
spec = HandSpec.three_finger()
spec = dataclasses.replace(spec, fingers=tuple(dataclasses.replace(f, lengths=tuple(2 * v for v in f.lengths))
                                                for f in spec.fingers))
try:
    env = gym.make("fm2gym/Grasp-v2", hand=spec)
    env.reset(seed=0)
except ValueError as err:
    print("ValueError", err)
"""


def test_an_env_with_a_long_fingered_hand_is_refused_by_name_not_after_minutes(tmp_path):
    done = subprocess.run(
        [sys.executable, "-c", _RESET_A_LONG_FINGERED_HAND],
        capture_output=True,
        text=True,
        timeout=60,  # the first reset once computed its workspaces for 11 minutes
        env=dict(os.environ, FM2GYM_CACHE=str(tmp_path)),
    )
    assert done.stdout.startswith("ValueError finger 'thumb'") and "MAX_WORKSPACE_CELLS" in done.stdout, done.stderr


@pytest.mark.slow
def test_half_as_long_again_fingers_still_compute_their_workspace():
    from fm2gym.workspace import finger_workspace

    spec = _scaled(HandSpec.three_finger(), 1.5)
    t0 = time.perf_counter()
    ws = finger_workspace(spec, 0, 0.004, cache=False)  # 50 s on 2 shared cores, 100 s with a test run beside it
    assert ws.mask.any() and time.perf_counter() - t0 < 300
