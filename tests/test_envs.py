"""The Gymnasium environments: API checks, determinism, robustness, vectorisation, rendering, rewards."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from fm2gym.envs import ENV_IDS, FIVE_FINGER_IDS, V1_IDS, V2_IDS, V3_IDS, latest_ids
from gymnasium.utils.env_checker import check_env as gym_check_env

import fm2gym  # noqa: F401 - registers the ids
from fm2gym.planner import plan_grasp, plan_pregrasp
from fm2gym.scene import sample_scene


@pytest.fixture(scope="module")
def envs():
    made = {}
    yield made
    for env in made.values():
        env.close()


def _env(envs, env_id, **kwargs):
    key = (env_id, tuple(sorted(kwargs.items())))
    if key not in envs:
        envs[key] = gym.make(env_id, **kwargs)
    return envs[key]


def test_every_id_is_registered():
    assert set(ENV_IDS) == {f"fm2gym/{t}{d}-v0" for t in ("Approach", "Grasp", "ApproachGrasp") for d in ("", "Dense")}
    assert FIVE_FINGER_IDS == [i.replace("fm2gym/", "fm2gym/FiveFinger") for i in ENV_IDS]
    assert all(env_id in gym.registry for env_id in ENV_IDS + FIVE_FINGER_IDS)
    assert all(gym.spec(i).kwargs["hand"] == "five_finger" for i in FIVE_FINGER_IDS)
    assert V1_IDS == [i.replace("-v0", "-v1") for i in ENV_IDS + FIVE_FINGER_IDS]
    assert all(gym.spec(i).kwargs["version"] == 1 for i in V1_IDS)
    assert all(gym.spec(i).kwargs["version"] == 0 for i in ENV_IDS + FIVE_FINGER_IDS)
    assert V2_IDS == [i.replace("-v1", "-v2") for i in V1_IDS] and len(V2_IDS) == 12
    assert all(gym.spec(i).kwargs["version"] == 2 for i in V2_IDS)
    assert V3_IDS == [i.replace("-v2", "-v3") for i in V2_IDS if "ApproachGrasp" in i] and len(V3_IDS) == 4
    assert all(gym.spec(i).kwargs["version"] == 3 for i in V3_IDS)
    assert len(latest_ids()) == 12 and all(i in V2_IDS + V3_IDS for i in latest_ids())
    assert "fm2gym/Grasp-v3" not in gym.registry and "fm2gym/Approach-v3" not in gym.registry


def test_the_hand_option_takes_a_name_or_a_spec_and_names_a_bad_one():
    from fm2gym.hand import HandSpec

    env = gym.make("fm2gym/Grasp-v0", hand=HandSpec.five_finger(), features="none")
    try:
        assert env.action_space.shape == (15,) and env.unwrapped.hand.n_fingers == 5
    finally:
        env.close()
    with pytest.raises(ValueError, match=r"hand must be one of \('three_finger', 'five_finger'\).*'six_finger'"):
        gym.make("fm2gym/Grasp-v0", hand="six_finger")


# The five-finger ids' resets search their contact sets (about 0.4 s each): two in the default run, all six in
# the slow one.
FIVE_FINGER_CHECKED = ["fm2gym/FiveFingerGrasp-v0", "fm2gym/FiveFingerApproachDense-v0"]


#: The newest ids the default run checks (the others: -m slow).
CHECKED_NEWEST = ("fm2gym/ApproachDense-v2", "fm2gym/GraspDense-v2", "fm2gym/ApproachGraspDense-v3")


# The observation Box is unbounded, as panda-gym's and Gymnasium-Robotics' are (arrival times have no upper
# bound); the checker's advice about it is expected.
@pytest.mark.filterwarnings("ignore:.*observation space (minimum|maximum) value is:UserWarning")
@pytest.mark.parametrize(
    "env_id",
    ENV_IDS
    + [i if i in FIVE_FINGER_CHECKED else pytest.param(i, marks=pytest.mark.slow) for i in FIVE_FINGER_IDS]
    + [i if "FiveFinger" not in i else pytest.param(i, marks=pytest.mark.slow) for i in V1_IDS]
    + [i if i in CHECKED_NEWEST else pytest.param(i, marks=pytest.mark.slow) for i in V2_IDS + V3_IDS],
)
def test_gymnasium_and_sb3_env_checkers_pass(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    try:
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ["fm2gym/Grasp-v0", "fm2gym/ApproachGraspDense-v0"])
def test_same_seed_same_episode_even_after_other_steps(envs, env_id):
    env = _env(envs, env_id)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (25, *env.action_space.shape)).astype(np.float32)

    def rollout():
        obs, info = env.reset(seed=123)
        out = [obs["observation"].copy(), info["prev_achieved_goal"].copy()]
        rewards = []
        for a in actions:
            obs, r, term, trunc, _ = env.step(a)
            out.append(obs["observation"].copy())
            rewards.append(r)
            if term or trunc:
                break
        return np.concatenate(out), np.array(rewards)

    first = rollout()
    env.reset(seed=7)  # other steps in between
    for _ in range(10):
        env.step(env.action_space.sample())
    second = rollout()
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])


def test_same_episode_across_a_fresh_simulation(monkeypatch):
    """The hand is loaded once and the other bodies swapped at each reset, and the simulation starts afresh
    every ``RELOAD_EVERY`` resets: an episode in contact with the object is the same either way."""
    import fm2gym.sim
    from fm2gym.expert import FM2Expert

    monkeypatch.setattr(fm2gym.sim, "RELOAD_EVERY", 3)
    env = gym.make("fm2gym/Grasp-v0", features="none", clutter=2)
    try:
        obs, _ = env.reset(seed=11)  # build 1: nothing to swap yet
        expert, actions, first = FM2Expert(env), [], [obs["observation"]]
        for _ in range(50):  # the expert's actions close the fingers on the object
            a, _ = expert.predict(obs)
            obs, *_ = env.step(a)
            actions.append(a)
            first.append(obs["observation"])
        assert env.unwrapped.world.contacts()  # the replay below is in contact
        for seed in range(4):
            env.reset(seed=seed)  # builds 2-5: bodies swapped, and a fresh simulation at build 3
        again = [env.reset(seed=11)[0]["observation"]]  # build 6: a fresh simulation again
        again += [env.step(a)[0]["observation"] for a in actions]
        np.testing.assert_array_equal(np.concatenate(first), np.concatenate(again))
        env.reset(seed=0)  # build 7
        swapped = [env.reset(seed=11)[0]["observation"]]  # build 8: bodies swapped, no reload
        swapped += [env.step(a)[0]["observation"] for a in actions]
        np.testing.assert_array_equal(np.concatenate(first), np.concatenate(swapped))
        assert env.unwrapped.world._builds == 8
    finally:
        env.close()


def test_a_scene_without_a_whole_plan_gives_none_and_a_still_expert(monkeypatch):
    """Rare: with heavy clutter a fingertip's path can be walled off (seed 170 with clutter=5 did, before the
    hand's placements changed); here the fingertip planner is made to find no path."""
    import fm2gym.planning.grasp_phase
    from fm2gym.expert import FM2Expert

    env = gym.make("fm2gym/ApproachGrasp-v0", features="none")
    try:
        obs, _ = env.reset(seed=170)
        u = env.unwrapped

        def walled_off(*args, **kwargs):
            raise fm2gym.fm2.NoPathError("goal is unreachable from start: no free corridor joins them")

        with monkeypatch.context() as m:
            m.setattr(fm2gym.planning.grasp_phase, "finger_wave", walled_off)
            assert u.plan is None and isinstance(u.plan_error, fm2gym.fm2.NoPathError)
        with pytest.warns(UserWarning, match="no plan for this episode"):
            action, _ = FM2Expert(env).predict(obs)
        np.testing.assert_array_equal(action, np.zeros(env.action_space.shape))
        env.step(action)
        env.reset(seed=0)
        assert u.plan_error is None and u.plan is not None
    finally:
        env.close()


@pytest.mark.parametrize("features", ["fm2", "none"])
def test_obs_layout_tiles_the_observation_and_names_its_parts(envs, features):
    env = _env(envs, "fm2gym/ApproachGrasp-v0", features=features)
    obs, _ = env.reset(seed=2)
    layout, w = env.unwrapped.obs_layout, env.unwrapped.world
    ends = [(sl.start, sl.stop) for sl in layout.values()]
    assert ends[0][0] == 0 and ends[-1][1] == env.observation_space["observation"].shape[0]
    assert all(a[1] == b[0] for a, b in zip(ends[:-1], ends[1:], strict=True))  # contiguous, nothing left over
    assert ("fm2_points" in layout) == (features == "fm2")
    o = obs["observation"]
    np.testing.assert_allclose(o[layout["palm_position"]], w.palm_pose()[0], atol=1e-6)
    np.testing.assert_allclose(o[layout["fingertips"]], w.fingertips().ravel(), atol=1e-6)
    np.testing.assert_allclose(o[layout["object_position"]], w.object_pose()[0], atol=1e-6)


def test_the_whole_plan_is_made_only_when_asked_for(envs):
    env = _env(envs, "fm2gym/ApproachGrasp-v0")
    obs, _ = env.reset(seed=4)
    u = env.unwrapped
    assert u._plan is None  # a reset pays for the observations only
    plan = u.plan
    assert plan is u.plan and plan.scene is u.scene
    np.testing.assert_allclose(plan.tip_targets.ravel(), obs["desired_goal"], atol=1e-6)
    env.reset(seed=5)
    assert u._plan is None and u.plan is not plan


def _random_steps(env, n, seed):
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    assert "is_success" in info
    for _ in range(n):
        for part, space in env.observation_space.spaces.items():
            assert obs[part].dtype == np.float32 and np.all(np.isfinite(obs[part])), part
            assert space.contains(obs[part]), part
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.isfinite(r) and "is_success" in info
        if term or trunc:
            obs, info = env.reset()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_random_steps_keep_observations_finite(envs, env_id):
    _random_steps(_env(envs, env_id), 150, seed=1)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_1000_random_steps_with_resets(envs, env_id):
    _random_steps(_env(envs, env_id), 1000, seed=2)


def test_fingertip_waves_rise_away_from_the_workspace_and_the_grasp_palm_is_at_its_goal(envs):
    env = _env(envs, "fm2gym/Grasp-v0")
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        u = env.unwrapped
        assert u.pregrasp.approach is not None  # the start's pre-shape is the approach laws' last pose
        rows = obs["observation"][u.obs_layout["fm2_points"]].reshape(4, 8)  # W, grad W, descent, T per point
        np.testing.assert_array_equal(rows[0, 4:], 0.0)  # the palm: no descent, zero arrival time
        tips = u.world.fingertips()
        fields = u._fields
        # The features' fingertip waves are the very ones the planner descends.
        assert fields.fingers is u.pregrasp.grasp_waves and len(fields.fingers) == u.hand.n_fingers
        for f, target in enumerate(u.pregrasp.tip_targets):
            wave = fields.fingers[f]
            far = target + 0.15 * u.pregrasp.palm_rotation[:, 2]  # beyond the window, past the contact
            t_target, t_here, t_far = wave.arrival(np.vstack([target, tips[f], far]))[:, 0]
            np.testing.assert_allclose(rows[1 + f, 7], t_here, rtol=1e-6)  # the observation's T is the wave's
            # T rises from the target, to the fingertip's start inside the workspace and out beyond it.
            assert t_target < min(t_here, t_far) and np.isfinite(t_here) and t_far >= 0.1
            # Beyond the window T rises at unit slope: a step away adds the step's length.
            step = 0.01 * u.pregrasp.palm_rotation[:, 2]
            assert wave.arrival(far + step)[0, 0] - t_far == pytest.approx(0.01, rel=1e-4)
            assert wave.arrival(far)[0, 1:] @ (target - far) < 0  # T falls toward the target: descent leads back
    assert u.plan is not None and u.plan.metrics["success"]  # the whole plan still comes on demand


def test_v2_palm_arrival_leads_down_the_descent_to_the_pre_grasp_pose(envs):
    """v2's palm T falls along the straight descent to 0 at the pose, its descent direction along the
    approach; v1's rose there. Away from the descent the two are the same field."""
    v1, v2 = _env(envs, "fm2gym/ApproachDense-v1"), _env(envs, "fm2gym/ApproachDense-v2")
    for seed in range(3):
        v1.reset(seed=seed)
        v2.reset(seed=seed)
        pre = v2.unwrapped.pregrasp
        seg = pre.pregrasp - pre.pre_approach
        axis = seg / np.linalg.norm(seg)
        pts = pre.pre_approach + np.linspace(0.0, 1.0, 12)[:, None] * seg  # the descent, ending at the pose
        rows2, rows1 = v2.unwrapped._fields.palm(pts), v1.unwrapped._fields.palm(pts)
        t2 = rows2[:, 4]
        assert np.all(np.diff(t2) < 0) and abs(t2[-1]) < 1e-6
        descent = -rows2[:-1, 5:8] / np.linalg.norm(rows2[:-1, 5:8], axis=1, keepdims=True)
        assert np.all(descent @ axis > 0.99)
        assert np.diff(rows1[:, 4]).max() > 0.1  # v1's T rose toward the pose, to the unreached cells' fill
        past = v2.unwrapped._fields.palm(pre.pregrasp[None] + 0.003 * axis)  # 3 mm past the pose: back up
        assert -past[0, 5:8] @ axis < 0
        start = np.asarray(v2.unwrapped.scene.palm_start)[None]
        np.testing.assert_array_equal(v2.unwrapped._fields.palm(start), v1.unwrapped._fields.palm(start))


def test_finger_wave_is_the_planners_grasp_phase():
    """The fingertip paths of a plan descend the first stage's grasp waves, made once."""
    from fm2gym.fields import grasp_waves

    scene = sample_scene(4, "cylinder")
    pre = plan_pregrasp(scene)
    waves = grasp_waves(pre)
    assert grasp_waves(pre) is waves and "grasp_waves" in pre.timings
    plan = plan_grasp(scene, pregrasp=pre)
    tips = scene.hand.fingertips(pre.preshape, pre.pregrasp, pre.palm_rotation)
    for w, path, tip, target in zip(waves, plan.finger_paths, tips, pre.tip_targets, strict=True):
        np.testing.assert_array_equal(path, w.path(tip))
        np.testing.assert_allclose(path[0], tip, atol=1e-9)
        assert np.linalg.norm(path[-1] - target) < 0.003
        t = w.arrival(path)[:, 0]
        # The path runs down the arrival time (its last point, the contact, lies in the goal's own cell).
        assert t[0] > t[-1] and np.all(np.diff(t[:-1]) < 0)


def test_features_none_ablates_the_fm2_features(envs):
    full = _env(envs, "fm2gym/Grasp-v0")
    bare = _env(envs, "fm2gym/Grasp-v0", features="none")
    patch = full.unwrapped.patch_size**3
    n_points = 1 + full.unwrapped.hand.n_fingers
    assert full.observation_space["observation"].shape[0] - bare.observation_space["observation"].shape[0] == (
        n_points * 8 + patch
    )
    obs, _ = bare.reset(seed=0)
    assert np.all(np.isfinite(obs["observation"]))


def test_bad_actions_raise_value_error(envs):
    env = _env(envs, "fm2gym/Grasp-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(env.action_space.shape, np.nan, np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, np.float32))
    # Out-of-range values are clipped, as documented.
    env.step(np.full(env.action_space.shape, 5.0, np.float32))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(object="teapot"), "object"),
        (dict(reward_type="shaped"), "reward_type"),
        (dict(features="all"), "features"),
        (dict(clutter=-1), "clutter"),
        (dict(patch_size=0), "patch_size"),
        pytest.param(
            dict(render_mode="ascii"),
            "render_mode",
            marks=pytest.mark.filterwarnings("ignore:.*render_mode='ascii'"),  # gym.make's own warning first
        ),
        # Options whose cost grows with them are bounded, and the rendering options are checked before
        # PyBullet sees them (a negative or huge size aborted the interpreter in render()).
        (dict(clutter=10**8), "clutter"),
        (dict(clutter=2.5), "clutter"),
        (dict(patch_size=10000), "patch_size"),
        (dict(render_width=-1), "render_width"),
        (dict(render_height=0), "render_height"),
        (dict(render_width=10**6), "render_width"),
        (dict(camera_distance=float("nan")), "camera_distance"),
        (dict(camera_yaw=float("inf")), "camera_yaw"),
        (dict(camera_target=(float("nan"), 0.0, 0.0)), "camera_target"),
        (dict(gamma=float("nan")), "gamma"),
        (dict(gamma=-0.5), "gamma"),
    ],
)
def test_bad_options_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("fm2gym/Grasp-v0", **kwargs)


def test_reset_options_are_refused_and_bad_objects_named():
    from fm2gym.scene import GraspObject

    env = gym.make("fm2gym/Grasp-v0")
    try:
        with pytest.raises(ValueError, match=r"reset options are not supported.*\['object'\]"):
            env.reset(seed=0, options={"object": "sphere"})
        env.reset(seed=0, options={})  # an empty dict asks for nothing
    finally:
        env.close()
    with pytest.raises(ValueError, match="yaw must be a finite angle"):
        GraspObject("box", (0.01, 0.01, 0.01), (0.0, 0.0, 0.01), yaw=float("nan"))
    with pytest.raises(ValueError, match="position must be three finite"):
        GraspObject("sphere", (0.02,), (0.0, float("inf"), 0.02))


def test_human_rendering_without_a_display_raises(monkeypatch):
    """PyBullet's GUI would end the process ("cannot connect to X server"); the env says so first."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(ValueError, match="render_mode='human' needs a display"):
        gym.make("fm2gym/Grasp-v0", render_mode="human")


def test_render_rgb_array_shape():
    env = gym.make("fm2gym/Grasp-v0", render_mode="rgb_array", render_width=160, render_height=120)
    try:
        env.reset(seed=0)
        frame = env.render()
        assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 5
    finally:
        env.close()


def test_close_twice_and_pickling():
    env = gym.make("fm2gym/Approach-v0", object="box")
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    try:
        obs, _ = clone.reset(seed=0)
        np.testing.assert_array_equal(obs["observation"], env.reset(seed=0)[0]["observation"])
    finally:
        clone.close()
    env.close()
    env.close()


def test_two_worker_subproc_vec_env():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # The "fm2gym:" prefix makes each fresh worker process import fm2gym, which registers the ids.
    vec = make_vec_env("fm2gym:fm2gym/Grasp-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    try:
        obs = vec.reset()
        assert obs["observation"].shape[0] == 2
        for _ in range(5):
            obs, rewards, dones, infos = vec.step(np.stack([vec.action_space.sample() for _ in range(2)]))
        assert rewards.shape == (2,) and all("is_success" in i for i in infos)
    finally:
        vec.close()


@pytest.mark.parametrize("reward_type", ["sparse", "dense", "fm2"])
def test_compute_reward_is_batched_and_matches_step(envs, reward_type):
    env = _env(envs, "fm2gym/Grasp-v0", reward_type=reward_type)
    obs, _ = env.reset(seed=3)
    obs, reward, *_, info = env.step(env.action_space.sample())
    u = env.unwrapped
    assert u.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == pytest.approx(reward)
    batch = u.compute_reward(np.stack([obs["achieved_goal"]] * 4), np.stack([obs["desired_goal"]] * 4), [info] * 4)
    assert batch.shape == (4,) and np.allclose(batch, reward)
    if reward_type == "sparse":
        assert u.compute_reward(obs["desired_goal"], obs["desired_goal"], info) == 0.0


def _expert_episode(env, seed):
    """The FM2 expert's episode of ``seed``: its rewards and infos, step by step."""
    from fm2gym.expert import FM2Expert

    obs, _ = env.reset(seed=seed)
    expert, rewards, infos, done = FM2Expert(env), [], [], False
    while not done:
        obs, reward, terminated, truncated, info = env.step(expert.predict(obs)[0])
        rewards.append(reward)
        infos.append(info)
        done = terminated or truncated
    return np.array(rewards), infos


def test_dense_v1_pays_nothing_above_zero_while_v0_paid_for_touching_without_the_grasp():
    old, new = gym.make("fm2gym/GraspDense-v0"), gym.make("fm2gym/GraspDense-v1")
    try:
        r_old, i_old = _expert_episode(old, 1000)
        r_new, i_new = _expert_episode(new, 1000)
        assert i_new[-1]["is_success"] and len(r_new) == len(r_old)  # the same episode, other rewards
        touching = np.array([i["tip_contacts"] == 3 for i in i_new])
        assert touching.any() and np.all(r_old[touching] > 0.2)  # v0: about +0.3 a step on the object
        assert np.all(r_new <= 0.0) and np.all(r_new[touching] > -0.05)
        # v1's contact term, -0.1 per fingertip off the object, less v0's +0.1 per one on it: 0.3 on every step.
        np.testing.assert_allclose(r_new - r_old, -0.3)
    finally:
        old.close()
        new.close()


def test_sparse_v1_reaches_the_goal_only_with_the_grasp_s_contacts():
    old, new = gym.make("fm2gym/Grasp-v0"), gym.make("fm2gym/Grasp-v1")
    try:
        r_old, _ = _expert_episode(old, 1000)
        r_new, i_new = _expert_episode(new, 1000)
        assert i_new[-1]["is_success"] and len(r_new) == len(r_old)
        assert np.sum(r_old == 0) > 3  # v0: "reached" with the fingertips short of the object, steps before
        assert np.all(r_new[:-1] == -1.0) and r_new[-1] == 0.0  # v1: only the grasp
        u = new.unwrapped
        g = u.goal.astype(np.float32)
        on = dict(i_new[-1], tip_contacts=3, other_contact=False)
        assert u.compute_reward(g, g, on) == 0.0
        assert u.compute_reward(g, g, dict(on, tip_contacts=2)) == -1.0
        assert u.compute_reward(g, g, dict(on, other_contact=True)) == -1.0
        with pytest.raises(ValueError, match="copy_info_dict"):
            u.compute_reward(g, g, {})  # HER without infos: a clear error, not a silent reward
    finally:
        old.close()
        new.close()


def test_sparse_v1_approach_is_reached_only_touching_nothing(envs):
    env = _env(envs, "fm2gym/Approach-v1")
    env.reset(seed=0)
    u = env.unwrapped
    g = u.goal.astype(np.float32)
    clear = dict(tip_contacts=0, other_contact=False, collision=False)
    assert u.compute_reward(g, g, clear) == 0.0
    for touching in (dict(tip_contacts=1), dict(other_contact=True), dict(collision=True)):
        assert u.compute_reward(g, g, clear | touching) == -1.0


def test_dense_v1_approach_counts_a_fingertip_on_the_object_against_it(envs):
    env = _env(envs, "fm2gym/ApproachDense-v1")
    obs, info = env.reset(seed=0)
    u = env.unwrapped
    ag, dg = obs["achieved_goal"], obs["desired_goal"]
    clear = dict(info, tip_contacts=0, other_contact=False, collision=False)
    touching = dict(clear, tip_contacts=2)
    assert u.compute_reward(ag, dg, touching) == pytest.approx(u.compute_reward(ag, dg, clear) - 0.2)


def test_the_version_option_names_a_bad_value():
    for bad in (3, 1.0, True, np.array([1, 0])):
        with pytest.raises(ValueError, match=r"version must be one of \(0, 1, 2(, 3)?\).*got"):
            gym.make("fm2gym/ApproachDense-v2", version=bad)
    # A version a task does not have is refused (before the frozen-version classes, Grasp's v2 built v1).
    for bad in (3,):
        with pytest.raises(ValueError, match=r"version must be one of \(0, 1, 2\) for task 'grasp'.*got"):
            gym.make("fm2gym/GraspDense-v1", version=bad)


def _object_at_reset(env, seed=None) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    return obs["observation"][env.unwrapped.obs_layout["object_position"]].copy()


def test_unseeded_resets_continue_the_seeded_stream():
    a, b = gym.make("fm2gym/Grasp-v0", object="random"), gym.make("fm2gym/Grasp-v0", object="random")
    try:
        first = _object_at_reset(a, 0)
        following = [_object_at_reset(a) for _ in range(3)]
        assert all(not np.array_equal(first, o) for o in following)  # new scenes, not the seed's again
        assert not np.array_equal(following[0], following[1])
        np.testing.assert_array_equal(_object_at_reset(b, 0), first)
        for o in following:  # and the same ones from the same seed
            np.testing.assert_array_equal(_object_at_reset(b), o)
    finally:
        a.close()
        b.close()


def test_vec_env_workers_have_distinct_scenes_episode_after_episode():
    from stable_baselines3.common.env_util import make_vec_env

    vec = make_vec_env("fm2gym/Grasp-v0", n_envs=2, seed=0, env_kwargs={"object": "box"})
    try:
        layout = vec.envs[0].unwrapped.obs_layout["object_position"]
        starts = [[o] for o in vec.reset()["observation"][:, layout]]
        still = np.zeros((2, *vec.action_space.shape), np.float32)
        while min(len(s) for s in starts) < 3:
            obs, _, dones, infos = vec.step(still)
            for i in np.flatnonzero(dones):  # the worker has reset itself, unseeded
                starts[i].append(obs["observation"][i, layout])
        scenes = [tuple(np.round(o, 6)) for s in starts for o in s[:3]]
        assert len(set(scenes)) == 6, scenes
    finally:
        vec.close()


_EPISODE = """
import hashlib, gymnasium as gym, numpy as np, fm2gym
env = gym.make("fm2gym/ApproachGrasp-v0", object="random", clutter=2)
obs, _ = env.reset(seed=11)
env.action_space.seed(11)
h = hashlib.sha256(obs["observation"].tobytes())
for _ in range(30):
    obs, reward, *_ = env.step(env.action_space.sample())
    h.update(obs["observation"].tobytes()); h.update(np.float64(reward).tobytes())
print(h.hexdigest())
"""


def test_the_same_episode_in_processes_with_different_hash_seeds():
    import os
    import subprocess
    import sys

    digests = {
        subprocess.run(
            [sys.executable, "-c", _EPISODE],
            env={**os.environ, "PYTHONHASHSEED": hash_seed},
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        for hash_seed in ("0", "1", "12345")
    }
    assert len(digests) == 1


def test_grasp_v2_starts_jittered_and_the_same_seed_gives_the_same_episode_after_any_steps():
    a, b = gym.make("fm2gym/GraspDense-v2", object="box"), gym.make("fm2gym/GraspDense-v2", object="box")
    try:
        obs, _ = a.reset(seed=4)
        u = a.unwrapped
        q = obs["observation"][u.obs_layout["joint_angles"]].reshape(-1, 3)
        jitter = np.abs(q - u.pregrasp.preshape)
        assert 0.01 < jitter.max() <= u._task.jitter + 1e-3  # off the pre-shape, within the jitter (and physics)
        assert u.contact_tolerance == 0.004 and gym.make("fm2gym/GraspDense-v1").unwrapped.contact_tolerance == 0.01
        for _ in range(7):
            b.step(b.action_space.sample()) if b.unwrapped._ready else b.reset(seed=9)
        again, _ = b.reset(seed=4)
        np.testing.assert_array_equal(again["observation"], obs["observation"])
    finally:
        a.close()
        b.close()
