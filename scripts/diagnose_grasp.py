"""Why Grasp is hard to learn, measured: the FM2 expert's and random actions' Grasp episodes against the rewards.

For seeds 1000-1029 of fm2gym/Grasp-v0 (three fingers, random objects) it plays the FM2 expert and uniform random
actions and records, per step: both dense rewards (v0 and v1, recomputed with the env's own ``compute_reward``),
whether v0's sparse reward says "reached" (every fingertip within 1 cm of its goal) and v1's (reached, every
fingertip on the object and no other link on it), and whether the step is a
precision grasp (the env's success test); per episode: the largest joint change and how far the object moved;
and, as SB3's ``HerReplayBuffer`` relabels with the "future" strategy (4 goals a transition), how many
relabelled rewards say "reached" and how many of those transitions are grasps. Writes a JSON of the figures and
a PNG (docs/results/learnability.md reads both)::

    python scripts/diagnose_grasp.py  # docs/results/learnability.json and learnability_rewards.png
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import matplotlib
import numpy as np

import fm2gym  # noqa: F401  (registers the ids)
from fm2gym.expert import FM2Expert

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

SEEDS = range(1000, 1030)
HER_GOALS = 4  # relabelled goals per transition, as baselines/hyperparams' HER entries


def reward(env, reward_type: str, version: int, obs: dict, info: dict) -> float:
    """This step's reward of ``reward_type`` and ``version`` (the env's own compute_reward)."""
    u = env.unwrapped
    kept = u.reward_type, u.version
    u.reward_type, u.version = reward_type, version
    try:
        return float(u.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
    finally:
        u.reward_type, u.version = kept


def episode(env, seed: int, policy: str, rng: np.random.Generator) -> dict:
    """One episode's rows (per step) and its joint change, object motion and achieved goals."""
    u = env.unwrapped
    lay = u.obs_layout
    obs, _ = env.reset(seed=seed)
    expert = FM2Expert(env) if policy == "expert" else None
    q0, o0 = obs["observation"][lay["joint_angles"]].copy(), obs["observation"][lay["object_position"]].copy()
    rows, goals, observations, done = [], [], [], False
    while not done:
        if expert is not None:
            action = expert.predict(obs)[0]
        else:
            action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        d = np.linalg.norm((obs["achieved_goal"] - obs["desired_goal"]).reshape(-1, 3), axis=1)
        rows.append(
            dict(
                reached=bool(np.all(d <= u.distance_threshold)),
                success=bool(info["is_success"]),
                touch=int(info["tip_contacts"]),
                other=bool(info["other_contact"]),
                v0=reward(env, "dense", 0, obs, info),
                v1=reward(env, "dense", 1, obs, info),
                sparse_v1=reward(env, "sparse", 1, obs, info),
                farthest=float(d.max()),
            )
        )
        goals.append(obs["achieved_goal"].astype(float))
        observations.append(obs["observation"])
    q1, o1 = obs["observation"][lay["joint_angles"]], obs["observation"][lay["object_position"]]
    return dict(
        rows=rows,
        goals=np.array(goals),
        observations=np.array(observations),
        joint_change=float(np.abs(q1 - q0).max()),
        object_moved=float(np.linalg.norm(o1 - o0)),
    )


def her_future(episodes: list[dict], threshold: float, rng: np.random.Generator) -> dict:
    """HER's "future" relabelling: of HER_GOALS goals a transition, how many v0's sparse reward calls reached,
    how many of those transitions are precision grasps, and how many v1's calls reached (the contacts of the
    transition as success asks them)."""
    n = reached = grasps = reached_v1 = 0
    for e in episodes:
        steps = len(e["rows"])
        for t in range(steps):
            for later in rng.integers(t, steps, HER_GOALS):
                n += 1
                d = np.linalg.norm((e["goals"][t] - e["goals"][later]).reshape(-1, 3), axis=1)
                if np.all(d <= threshold):
                    row = e["rows"][t]
                    reached += 1
                    grasps += row["success"]
                    reached_v1 += row["touch"] == len(d) and not row["other"]
    return dict(relabelled=n, reached=reached, reached_and_grasp=grasps, reached_v1=reached_v1)


def summary(env, episodes: list[dict]) -> dict:
    """The figures of one policy's episodes."""
    u = env.unwrapped
    rows = [r for e in episodes for r in e["rows"]]
    on_object = [r["v0"] for r in rows if r["touch"] == u.hand.n_fingers]
    observations = np.concatenate([e["observations"] for e in episodes])
    return dict(
        episodes=len(episodes),
        successes=int(sum(e["rows"][-1]["success"] for e in episodes)),
        steps=len(rows),
        mean_length=float(np.mean([len(e["rows"]) for e in episodes])),
        reached_steps=sum(r["reached"] for r in rows),
        reached_and_grasp_steps=sum(r["reached"] and r["success"] for r in rows),
        sparse_v1_reached_steps=sum(r["sparse_v1"] == 0 for r in rows),
        sparse_v1_reached_and_grasp_steps=sum(r["sparse_v1"] == 0 and r["success"] for r in rows),
        all_tips_on_object_steps=len(on_object),
        dense_v0_mean_all_tips_on_object=float(np.mean(on_object)) if on_object else None,
        dense_v0_positive_steps=sum(r["v0"] > 0 for r in rows),
        dense_v1_positive_steps=sum(r["v1"] > 0 for r in rows),
        dense_v0_mean_return=float(np.mean([sum(r["v0"] for r in e["rows"]) for e in episodes])),
        dense_v1_mean_return=float(np.mean([sum(r["v1"] for r in e["rows"]) for e in episodes])),
        other_link_steps=sum(r["other"] for r in rows),
        median_largest_joint_change_rad=float(np.median([e["joint_change"] for e in episodes])),
        object_moved_mm_median=1000 * float(np.median([e["object_moved"] for e in episodes])),
        object_moved_mm_max=1000 * float(np.max([e["object_moved"] for e in episodes])),
        her_future=her_future(episodes, u.distance_threshold, np.random.default_rng(1)),
        observation_abs_max={k: float(np.abs(observations[:, s]).max()) for k, s in u.obs_layout.items()},
    )


def figure(runs: dict, path: str) -> None:
    """Left: the dense rewards along the expert's episodes; right: where the sparse reward says reached."""
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    for e in runs["expert"]:
        t = np.arange(len(e["rows"])) - len(e["rows"]) + 1
        ax[0].plot(t, [r["v0"] for r in e["rows"]], color="tab:red", alpha=0.3, lw=1)
        ax[0].plot(t, [r["v1"] for r in e["rows"]], color="tab:blue", alpha=0.3, lw=1)
    ax[0].plot([], [], color="tab:red", label="v0: +0.1 per fingertip on the object")
    ax[0].plot([], [], color="tab:blue", label="v1: -0.1 per fingertip off it")
    ax[0].axhline(0, color="k", lw=0.8)
    ax[0].set(xlabel="steps before the expert's grasp (the episode's end)", ylabel="dense reward a step")
    ax[0].set_title("GraspDense: the FM2 expert's 30 episodes", fontsize=9)
    ax[0].legend(fontsize=8)
    bins = np.linspace(0, 80, 41)
    for policy, colour in (("expert", "tab:green"), ("random", "tab:gray")):
        rows = [r for e in runs[policy] for r in e["rows"]]
        farthest = [1000 * r["farthest"] for r in rows]
        ax[1].hist(farthest, bins=bins, color=colour, alpha=0.5, label=f"{policy}, every step")
    grasps = [1000 * r["farthest"] for e in runs["expert"] for r in e["rows"] if r["success"]]
    ax[1].hist(grasps, bins=bins, color="tab:purple", label="expert, the grasps")
    ax[1].axvline(10, color="k", ls="--", lw=0.8, label="sparse reward's 10 mm")
    ax[1].set(xlabel="farthest fingertip from its goal (mm)", ylabel="steps")
    ax[1].set_title("Grasp-v0: 'reached' against grasped", fontsize=9)
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", default="docs/results/learnability.json")
    parser.add_argument("--figure", default="docs/results/learnability_rewards.png")
    args = parser.parse_args()
    env = gym.make("fm2gym/Grasp-v0")
    runs = {}
    for policy in ("expert", "random"):
        rng = np.random.default_rng(0)
        runs[policy] = [episode(env, s, policy, rng) for s in SEEDS]
    out = {"env": "fm2gym/Grasp-v0", "seeds": [SEEDS.start, SEEDS.stop - 1]}
    out |= {policy: summary(env, eps) for policy, eps in runs.items()}
    env.close()
    with open(args.json, "w") as f:
        json.dump(out, f, indent=1)
    figure(runs, args.figure)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
