"""The training scene pool (``scene_pool=N``): N fixed scenes planned once, the episode's draws still seeded."""

import json

import gymnasium as gym
import numpy as np
import pytest
from fm2gym.baselines import evaluate, train
from fm2gym.envs.scene_pool import MAX_SCENE_POOL, POOL_ENTROPY

import fm2gym  # noqa: F401 - registers the ids


def same_obs(a: dict, b: dict) -> bool:
    return all(np.array_equal(a[k], b[k]) for k in a)


def test_resets_draw_the_pools_scenes_planned_once():
    env = gym.make("fm2gym/Grasp-v2", scene_pool=2)
    u = env.unwrapped
    seen = set()
    for seed in range(6):
        env.reset(seed=seed)
        entries = [u.scene_pool.entry(i) for i in range(2) if i in u.scene_pool._entries]
        # The episode's scene, plan and maps are the pool entry's own objects, not new ones.
        match = [e for e in entries if e.scene is u.scene]
        assert len(match) == 1 and match[0].pregrasp is u.pregrasp and match[0].fields is u._fields
        seen.add(id(u.scene))
    assert len(u.scene_pool) == len(seen) <= 2
    env.close()


def test_the_same_seed_gives_the_same_episode_with_a_pool():
    env, other = gym.make("fm2gym/Grasp-v2", scene_pool=3), gym.make("fm2gym/Grasp-v2", scene_pool=3)
    first, _ = env.reset(seed=11)
    env.step(env.action_space.sample())
    again, _ = env.reset(seed=11)
    elsewhere, _ = other.reset(seed=11)
    assert same_obs(first, again) and same_obs(first, elsewhere)
    # Grasp v2's jittered start is the episode's own draw: two episodes of one pool scene start apart.
    starts = set()
    for seed in range(8):
        obs, _ = env.reset(seed=seed)
        starts.add(obs["observation"][env.unwrapped.obs_layout["joint_angles"]].tobytes())
    assert len(starts) == 8
    env.close()
    other.close()


def test_pool_scenes_are_none_of_the_integer_seeds():
    pooled, plain = gym.make("fm2gym/Approach-v2", scene_pool=4), gym.make("fm2gym/Approach-v2")
    pool_objects = {tuple(pooled.unwrapped.scene_pool.entry(i).scene.object.position) for i in range(4)}
    # With the seeds' own bit generator, scene i would be the integer seed POOL_ENTROPY + i * 2**32's.
    for seed in [*range(4), POOL_ENTROPY, POOL_ENTROPY + 2**32, POOL_ENTROPY + 3 * 2**32]:
        plain.reset(seed=seed)
        assert tuple(plain.unwrapped.scene.object.position) not in pool_objects
    pooled.close()
    plain.close()


@pytest.mark.parametrize("bad", [-1, MAX_SCENE_POOL + 1, 2.5, True, "10"])
def test_a_bad_pool_size_is_named(bad):
    with pytest.raises(ValueError, match=f"scene_pool must be a whole number of scenes in \\[0, {MAX_SCENE_POOL}\\]"):
        gym.make("fm2gym/Grasp-v2", scene_pool=bad)


def test_training_takes_a_pool_and_evaluation_leaves_it(tmp_path):
    args = train.parse_args(["--algo", "ppo", "--env", "fm2gym/GraspDense-v2", "--scene-pool", "50"])
    assert train._env_kwargs(args, {}, {})["scene_pool"] == 50
    # A bad size, from the command line or a sweep's env_kwargs, is refused before a run folder is made.
    for argv in (["--scene-pool", "5000"], ["--hyperparams", '{"env_kwargs": {"scene_pool": -1}}']):
        bad = train.parse_args(
            ["--algo", "ppo", "--env", "fm2gym/GraspDense-v2", "--log-dir", str(tmp_path / "runs"), *argv]
        )
        with pytest.raises(ValueError, match="scene_pool must be a whole number"):
            train.resolve_settings(bad)
    assert not (tmp_path / "runs").exists()
    (tmp_path / "run.json").write_text(json.dumps({"env_kwargs": {"features": "none", "scene_pool": 50}}))
    (tmp_path / "model.zip").write_bytes(b"")
    assert evaluate.agent_env_kwargs(str(tmp_path / "model.zip")) == {"features": "none"}


def test_a_filled_pool_holds_each_scenes_maps_only_where_they_are_read():
    with_maps = gym.make("fm2gym/GraspDense-v2", scene_pool=2)
    without = gym.make("fm2gym/GraspDense-v2", scene_pool=2, features="none")
    with_maps.unwrapped.scene_pool.fill()
    without.unwrapped.scene_pool.fill()
    assert len(with_maps.unwrapped.scene_pool) == len(without.unwrapped.scene_pool) == 2
    assert all(with_maps.unwrapped.scene_pool.entry(i).fields is not None for i in range(2))
    assert all(without.unwrapped.scene_pool.entry(i).fields is None for i in range(2))
    with_maps.reset(seed=0)
    assert any(e.fields is with_maps.unwrapped._fields for e in map(with_maps.unwrapped.scene_pool.entry, range(2)))
    with_maps.close()
    without.close()


def test_held_out_evaluation_runs_the_seeds_scenes_whatever_the_runs_pool():
    # A sweep passes a run.json's env_kwargs, pool and all, to run_agent: its episodes stay the seeds' own.
    pooled = evaluate.run_agent("fm2gym/Grasp-v2", "zero", 2, 200_000, {"features": "none", "scene_pool": 5})
    plain = evaluate.run_agent("fm2gym/Grasp-v2", "zero", 2, 200_000, {"features": "none"})
    assert [r["seed"] for r in pooled] == [200_000, 200_001]
    assert [(r["object"], r["goal_distance"]) for r in pooled] == [(r["object"], r["goal_distance"]) for r in plain]
