"""Bad input gets a Python exception that names the option; nothing aborts the interpreter, hangs or prints.

The cases that once killed the process (PyBullet's ``std::bad_alloc`` in ``render()``, its GUI's exit without a
display) run in a child interpreter, so that a regression fails this test instead of ending the test run.
The property-based cases (hypothesis) throw arbitrary actions, option values and FM2 inputs at the code.
"""

import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fm2gym  # noqa: F401 - registers the ids
from fm2gym import fm2

_TRY_IN_A_CHILD = """
import sys, gymnasium as gym, fm2gym
kwargs = eval(sys.argv[1], {"inf": float("inf"), "nan": float("nan")})
try:
    env = gym.make("fm2gym/Grasp-v0", **kwargs)
    env.reset(seed=0)
    env.render()
except (ValueError, TypeError) as err:
    print(type(err).__name__, err)
else:
    print("no error")
"""


def _in_a_child(kwargs: dict, env=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", _TRY_IN_A_CHILD, repr(kwargs)], capture_output=True, text=True, timeout=120, env=env
    )


@pytest.mark.parametrize(
    "kwargs, option",
    [
        (dict(render_mode="rgb_array", render_width=-100), "render_width"),
        (dict(render_mode="rgb_array", render_width=10**6, render_height=10**6), "render_width"),
        (dict(render_mode="rgb_array", render_height=0), "render_height"),
        (dict(render_mode="rgb_array", camera_distance=float("inf")), "camera_distance"),
    ],
)
def test_rendering_options_that_aborted_the_interpreter_raise_in_python(kwargs, option):
    out = _in_a_child(kwargs)
    assert out.returncode == 0, f"the interpreter died ({out.returncode}): {out.stderr[-500:]}"
    assert out.stdout.startswith("ValueError") and option in out.stdout, out.stdout


def test_human_rendering_without_a_display_raises_in_python():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    out = _in_a_child(dict(render_mode="human"), env=env)
    assert out.returncode == 0, f"the interpreter died ({out.returncode}): {out.stderr[-500:]}"
    assert "render_mode='human' needs a display" in out.stdout, out.stdout


def test_an_episode_prints_nothing():
    """No PyBullet banner, no "argv[0]=" per connection, no warning: a user's own output stays theirs."""
    code = (
        "import gymnasium as gym, fm2gym\n"
        "for env_id in ('fm2gym/ApproachGrasp-v3', 'fm2gym/GraspDense-v2'):\n"
        "    env = gym.make(env_id, object='random', render_mode='rgb_array', render_width=32, render_height=24)\n"
        "    env.reset(seed=0); env.step(env.action_space.sample()); env.render(); env.close()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert (out.stdout, out.stderr) == ("", "")


@pytest.fixture(scope="module")
def grasp_env():
    env = gym.make("fm2gym/Grasp-v0", object="box")
    env.reset(seed=0)
    yield env
    env.close()


_floats = st.floats(allow_nan=True, allow_infinity=True, width=32)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(action=st.lists(_floats, min_size=9, max_size=9))
def test_any_action_steps_or_is_refused_by_name(grasp_env, action):
    a = np.array(action, dtype=np.float32)
    if not np.isfinite(a).all():
        with pytest.raises(ValueError, match="action must be finite"):
            grasp_env.step(a)
        return
    obs, reward, terminated, truncated, info = grasp_env.step(a)  # out-of-range values are clipped
    assert all(np.isfinite(v).all() for v in obs.values()) and np.isfinite(reward)
    if terminated or truncated:
        grasp_env.reset()


_option_values = st.one_of(
    st.integers(-(10**9), 10**9), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5), st.none()
)


@settings(max_examples=60, deadline=None)
@given(
    option=st.sampled_from(
        ["clutter", "patch_size", "gamma", "render_width", "camera_distance", "object", "scene_pool"]
    ),
    value=_option_values,
)
def test_any_option_value_builds_an_env_or_is_refused_by_name(option, value):
    try:
        env = gym.make("fm2gym/Grasp-v0", **{option: value})
    except (ValueError, TypeError) as err:
        assert option in str(err), str(err)
        return
    try:
        obs, _ = env.reset(seed=0)
        assert all(np.isfinite(v).all() for v in obs.values())
    finally:
        env.close()


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    ndim=st.integers(1, 4),
    step=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just(0.5)),
    saturation=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.none()),
)
def test_any_fm2_input_plans_or_is_refused_by_name(seed, ndim, step, saturation):
    rng = np.random.default_rng(seed)
    shape = {1: (40,), 2: (20, 20), 3: (10, 10, 10), 4: (6, 6, 6, 6)}[ndim]
    occupancy = rng.random(shape) < 0.15
    start, goal = (tuple(int(i) for i in rng.integers(0, s)) for s in [shape, shape])
    occupancy[start] = occupancy[goal] = False
    kwargs = {} if saturation is None else {"saturation": saturation}
    try:
        path = fm2.plan(occupancy, start, goal, step=step, **kwargs)
    except fm2.NoPathError:
        return  # the paper's completeness: no path, said so
    except ValueError as err:
        assert any(name in str(err) for name in ("step", "saturation")), str(err)
        return
    assert np.isfinite(path.points).all() and (path.clearance > 0).all()
    np.testing.assert_allclose(path.points[0], start, atol=1e-9)
    np.testing.assert_allclose(path.points[-1], goal, atol=1e-9)


def test_a_closed_env_refuses_reset_step_and_render_by_name():
    env = gym.make("fm2gym/Grasp-v1", render_mode="rgb_array").unwrapped
    env.reset(seed=0)
    env.close()
    env.close()  # closing twice is fine
    for call in (lambda: env.reset(seed=0), lambda: env.step(np.zeros(9)), env.render):
        with pytest.raises(RuntimeError, match=r"after close\(\)"):
            call()


def test_a_reset_that_raises_leaves_the_env_to_be_reset():
    from fm2gym.envs.tasks import Grasp

    class Failing(Grasp):
        name = "failing"
        fail = True

        def start(self, ctx):
            if self.fail:
                raise RuntimeError("the task could not start")
            return super().start(ctx)

    env = gym.make("fm2gym/Grasp-v1").unwrapped
    try:
        env.reset(seed=0)
        env.step(np.zeros(9))
        env._task.__class__ = Failing
        with pytest.raises(RuntimeError, match="could not start"):
            env.reset(seed=1)
        with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
            env.step(np.zeros(9))
        Failing.fail = False
        env.reset(seed=1)
        env.step(np.zeros(9))
    finally:
        env.close()


def test_a_complex_action_is_refused(grasp_env):
    with pytest.raises(ValueError, match="action must be real"):
        grasp_env.step(np.zeros(9) + 0.1j)


@pytest.mark.parametrize(
    "option", ["palm_speed", "patch_spacing", "joint_step", "distance_threshold", "contact_tolerance"]
)
@pytest.mark.parametrize("value", ["fast", True, None])
def test_float_options_given_as_other_types_are_named(option, value):
    if value is None and option in ("distance_threshold", "contact_tolerance"):
        value = "0.01"  # None is theirs: the task's own threshold
    with pytest.raises(ValueError, match=f"{option} must be positive, got {value!r}"):
        gym.make("fm2gym/Grasp-v1", **{option: value})
