"""Why an agent's Approach episodes fail, measured: where success holds around the pre-grasp pose, and where the
agent's palm stops.

Approach succeeds with the palm within ``palm_tolerance`` (1 cm) of the pre-grasp pose, touching nothing, and
every contact target reachable by its finger (inverse kinematics from the palm where it is). Two measures:

- ``stretch``: per seed, the offsets along the descent (the last stretch of the approach, toward the object)
  at which every contact is reachable, sampled every 0.5 mm over -10..+10 mm: how deep the stretch is, and
  where it starts. The paper's stop law ends the approach where the last contact becomes reachable, so the
  pre-grasp pose sits at the stretch's near end. And across the descent, at the stretch's middle, in four
  directions square to it: how far (0.5 mm steps, up to 10 mm) every contact stays reachable, the least
  of the four.
- ``feature``: per seed, the palm's FM2 feature along the descent, every 5 mm from its start
  (``pre_approach``) to the pre-grasp pose: its arrival time T, and whether its descent direction leads
  down the descent (a cosine over 0.99 with it), back up (under -0.99), or is 0. On the ``-v1`` ids T leads
  to the descent's start; on ``-v2`` to the pose.
- ``agent``: an agent's episodes (its run's model.zip; its mean actions, or with ``--stochastic`` actions
  sampled from the policy, seeded by the episode's seed) and, for each, where its palm stopped: the offset
  along the descent and across it (mm), how many contacts are reachable from there, how far it wandered
  over the last 50 steps, and whether pushing the palm on to 1 mm past the pre-grasp pose (the fingers
  held) makes the episode a success, and in how many steps (up to 20).

Seeds 1000-1029 by default: outside the sweeps' held-out seeds (200000 on). Prints a table
and writes a JSON::

    python scripts/diagnose_approach.py stretch --episodes 50
    python scripts/diagnose_approach.py feature --env fm2gym/ApproachDense-v2 --episodes 50
    python scripts/diagnose_approach.py agent RUN/model.zip --env fm2gym/ApproachDense-v1
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np

import fm2gym  # noqa: F401  (registers the ids)

OFFSETS = np.round(np.arange(-10.0, 10.25, 0.5), 1)  # mm along the descent


def _descent(pre) -> np.ndarray:
    """The unit direction of the approach's last stretch (world), from the pre-approach to the pre-grasp pose."""
    d = pre.pregrasp - pre.pre_approach
    return d / np.linalg.norm(d)


def _reachable(u, palm: np.ndarray) -> int:
    """How many of the episode's contact targets their fingers reach with the palm at ``palm``."""
    pre = u.pregrasp
    return sum(
        u.hand.inverse(i, t, palm, pre.palm_rotation, closest=False).reachable for i, t in enumerate(pre.tip_targets)
    )


def stretch(env_id: str, seed: int, episodes: int) -> list[dict]:
    """Per seed, the offsets along the descent (mm) with every contact reachable."""
    env = gym.make(env_id, features="none")
    u = env.unwrapped
    rows = []
    try:
        for s in range(seed, seed + episodes):
            env.reset(seed=s)
            pre, n = u.pregrasp, u.hand.n_fingers
            app = _descent(pre)
            ok = [float(o) for o in OFFSETS if _reachable(u, pre.pregrasp + o * 1e-3 * app) == n]
            # Across the descent at the stretch's middle (along the offsets where every contact is reachable).
            middle = pre.pregrasp + 1e-3 * float(np.median(ok) if ok else 0.0) * app
            side = np.cross(app, [1.0, 0.0, 0.0] if abs(app[0]) < 0.9 else [0.0, 1.0, 0.0])
            side /= np.linalg.norm(side)
            across = []
            for direction in (side, -side, np.cross(app, side), -np.cross(app, side)):
                reach = 0.0
                for o in OFFSETS[OFFSETS > 0]:
                    if _reachable(u, middle + 1e-3 * o * direction) < n:
                        break
                    reach = float(o)
                across.append(reach)
            rows.append(
                {"seed": s, "object": u.scene.object.kind, "reachable_offsets_mm": ok, "across_mm": min(across)}
            )
    finally:
        env.close()
    return rows


def agent(env_id: str, path: str, seed: int, episodes: int, stochastic: bool = False) -> list[dict]:
    """The agent's episodes (its mean actions, or sampled ones if ``stochastic``): where the palm stopped, and
    whether pushing it on would have succeeded."""
    from fm2gym.baselines import evaluate

    env = gym.make(env_id, **evaluate.agent_env_kwargs(path))
    u = env.unwrapped
    policy = evaluate.load_agent(path, env, seed)
    model = u.robot.action_model
    rows = []
    try:
        for s in range(seed, seed + episodes):
            obs, info = env.reset(seed=s)
            if stochastic:
                import torch

                torch.manual_seed(s)
            done, steps, palms = False, 0, []
            while not done:
                action, _ = policy.predict(obs, deterministic=not stochastic)
                obs, _, terminated, truncated, info = env.step(action)
                steps, done = steps + 1, terminated or truncated
                palms.append(obs["achieved_goal"].astype(float))
            last = np.array(palms[-50:])
            pre = u.pregrasp
            app = _descent(pre)
            off = obs["achieved_goal"].astype(float) - pre.pregrasp
            along = float(off @ app)
            row = {
                "seed": s,
                "object": u.scene.object.kind,
                "success": bool(info["is_success"]),
                "steps": steps,
                "along_mm": 1e3 * along,
                "across_mm": 1e3 * float(np.linalg.norm(off - along * app)),
                "reachable": _reachable(u, obs["achieved_goal"].astype(float)),
                # How far the palm wanders over the episode's last 50 steps: the largest distance from their mean.
                "last_50_wander_mm": 1e3 * float(np.linalg.norm(last - last.mean(axis=0), axis=1).max()),
            }
            if not row["success"]:  # push the palm on, the fingers held, for up to 20 steps
                goal, pushed = pre.pregrasp + 1e-3 * app, False
                for k in range(20):
                    a = np.zeros(env.action_space.shape, dtype=np.float32)
                    a[:3] = np.clip((goal - obs["achieved_goal"]) / (model.palm_speed * model.dt), -1, 1)
                    obs, _, terminated, truncated, info = u.step(a)
                    if info["is_success"]:
                        pushed = k + 1
                        break
                row["pushed_on_succeeds_in"] = pushed
            rows.append(row)
    finally:
        env.close()
    return rows


def feature(env_id: str, first_seed: int, episodes: int) -> list[dict]:
    """Per seed, the palm's arrival time and descent direction along the descent (see the module docstring)."""
    env = gym.make(env_id, features="fm2")
    rows = []
    try:
        for seed in range(first_seed, first_seed + episodes):
            env.reset(seed=seed)
            u = env.unwrapped
            pre = u.pregrasp
            down = _descent(pre)
            length = float(np.linalg.norm(pre.pregrasp - pre.pre_approach))
            short = 0.005 * np.arange(int(np.ceil(length / 0.005 - 1e-6)))  # short of the pose: 5 mm apart
            along = np.append(short, length)  # and the pose itself, T's minimum (no direction there)
            f = u._fields.palm(pre.pre_approach + along[:, None] * down)
            grad = f[:, 5:8]
            norm = np.linalg.norm(grad, axis=1)
            cos = np.divide(-grad @ down, norm, out=np.zeros(len(f)), where=norm > 0)
            ahead = np.arange(len(along)) < len(short)
            rows.append(
                {
                    "seed": seed,
                    "object": u.scene.object.kind,
                    "descent_mm": round(1000 * length, 1),
                    "T_start": float(f[0, 4]),
                    "T_pose": float(f[-1, 4]),
                    "T_rises_mm": round(1000 * float(np.sum(np.diff(f[:, 4]) > 0) * 0.005), 1),
                    "leads_down": int(np.sum(cos[ahead] > 0.99)),
                    "leads_up": int(np.sum(cos[ahead] < -0.99)),
                    "zero": int(np.sum(norm[ahead] == 0)),
                    "points": int(ahead.sum()),
                }
            )
    finally:
        env.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    st = sub.add_parser("stretch", help="where every contact is reachable, along the descent")
    fe = sub.add_parser("feature", help="the palm's FM2 feature along the descent")
    ag = sub.add_parser("agent", help="where an agent's palm stops")
    ag.add_argument("model", help="a trained agent's model.zip (its run.json beside it or one folder up)")
    ag.add_argument("--stochastic", action="store_true", help="sample the policy's actions (default: its mean)")
    for p in (st, fe, ag):
        p.add_argument("--env", default="fm2gym/ApproachDense-v1")
        p.add_argument("--seed", type=int, default=1000, help="first seed (default: 1000)")
        p.add_argument("--episodes", type=int, default=30)
        p.add_argument("--json", default=None, help="write the rows here")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    if args.command == "stretch":
        rows = stretch(args.env, args.seed, args.episodes)
        depth = []
        for r in rows:
            ok = r["reachable_offsets_mm"]
            first, last = (min(ok), max(ok)) if ok else (None, None)
            depth.append(0.5 * len(ok))  # the sampled length: 0.5 mm a reachable offset
            print(
                f"{r['seed']} {r['object']:8s} reachable from {first} to {last} mm along ({len(ok)} of "
                f"{len(OFFSETS)}), {r['across_mm']} mm across"
            )
        near = [min(r["reachable_offsets_mm"]) for r in rows if r["reachable_offsets_mm"]]
        across = [r["across_mm"] for r in rows]
        print(
            f"depth (mm): median {np.median(depth):.1f}, min {min(depth):.1f}, max {max(depth):.1f}; "
            f"near end (mm): median {np.median(near):.1f}, min {min(near):.1f}, max {max(near):.1f}; "
            f"across (mm): median {np.median(across):.1f}, min {min(across):.1f}, max {max(across):.1f}"
        )
    elif args.command == "feature":
        rows = feature(args.env, args.seed, args.episodes)
        for r in rows:
            print(
                f"{r['seed']} {r['object']:8s} descent {r['descent_mm']} mm: T {r['T_start']:.3f} at its start, "
                f"{r['T_pose']:.3f} at the pose, rising over {r['T_rises_mm']} mm; of {r['points']} points the "
                f"descent direction leads down at {r['leads_down']}, up at {r['leads_up']}, is 0 at {r['zero']}"
            )
        n = sum(r["points"] for r in rows)
        print(
            f"of {n} points on {len(rows)} descents: leads down {sum(r['leads_down'] for r in rows)}, up "
            f"{sum(r['leads_up'] for r in rows)}, 0 at {sum(r['zero'] for r in rows)}; T rises over "
            f"{np.median([r['T_rises_mm'] for r in rows]):.0f} mm of a descent (median), "
            f"T at the pose {np.median([r['T_pose'] for r in rows]):.3f} s (median)"
        )
    else:
        rows = agent(args.env, args.model, args.seed, args.episodes, args.stochastic)
        for r in rows:
            pushed = r.get("pushed_on_succeeds_in")
            extra = "" if r["success"] else f" pushed on: {f'success in {pushed} steps' if pushed else 'no'}"
            print(
                f"{r['seed']} {r['object']:8s} success {r['success']!s:5s} steps {r['steps']:3d} "
                f"along {r['along_mm']:+5.1f} mm across {r['across_mm']:4.1f} mm reachable {r['reachable']} "
                f"last 50 steps within {r['last_50_wander_mm']:.1f} mm{extra}"
            )
        print(f"success {np.mean([r['success'] for r in rows]):.2f} of {len(rows)}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
