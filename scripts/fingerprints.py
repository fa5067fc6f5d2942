"""Fingerprints of plans and episodes: short hashes that show a change of code leaves them bit-identical.

Run it before and after a change that should compute the same things faster (check out the old commit, run,
check out the new one, run), then compare:

    python scripts/fingerprints.py before.json [--scenes 15] [--hunt 150] [--episodes 3]
    python scripts/fingerprints.py after.json
    python scripts/fingerprints.py --compare before.json after.json

Hashed: the first stage of the plan (contacts, pre-grasp pose, the approach's maps, waves and laws) of
``--scenes`` seeded scenes per object and hand (three and five fingers; box, cylinder, sphere and a random
object among four obstacles), the whole plan of the first five of each, the first stage of ``--hunt`` scenes
with ``MAX_CLUTTER`` obstacles, ``--episodes`` seeded episodes of 25 random steps (observations, rewards,
terminations and infos) of eighteen ids with and without FM2 features and of seven with the "fm2" reward, and
up to two whole FM2-expert episodes of seven ids. A planning error is recorded by its
message. The hashes are the machine's: NumPy's BLAS kernel rounds some products differently (see
BENCHMARKS.md), so compare runs made on one machine.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

IDS = (
    "fm2gym/Approach-v2",
    "fm2gym/Grasp-v1",
    "fm2gym/ApproachGrasp-v2",
    "fm2gym/GraspDense-v1",
    "fm2gym/ApproachDense-v2",
    "fm2gym/Approach-v1",
    "fm2gym/FiveFingerGrasp-v1",
    "fm2gym/FiveFingerApproachGrasp-v2",
)
#: More ids: every other newest five-finger id, and each reward's older versions (v0 and v1 of the ids that
#: have a v2), hashed as :data:`IDS` are; and the "fm2" reward on one id of each task and version.
MORE_IDS = (
    "fm2gym/FiveFingerApproach-v2",
    "fm2gym/FiveFingerApproachDense-v2",
    "fm2gym/FiveFingerGraspDense-v1",
    "fm2gym/FiveFingerApproachGraspDense-v2",
    "fm2gym/ApproachGraspDense-v2",
    "fm2gym/Grasp-v0",
    "fm2gym/GraspDense-v0",
    "fm2gym/ApproachDense-v0",
    "fm2gym/ApproachGrasp-v1",
    "fm2gym/ApproachGraspDense-v0",
)
#: Ids whose expert episodes are hashed whole (up to two seeds each).
EXPERT_IDS = (
    "fm2gym/Approach-v2",
    "fm2gym/GraspDense-v1",
    "fm2gym/Grasp-v0",
    "fm2gym/ApproachGrasp-v2",
    "fm2gym/ApproachGraspDense-v2",
    "fm2gym/ApproachGraspDense-v0",
    "fm2gym/FiveFingerGrasp-v1",
)
FM2_REWARD_IDS = (
    "fm2gym/Approach-v2",
    "fm2gym/Approach-v1",
    "fm2gym/Approach-v0",
    "fm2gym/Grasp-v1",
    "fm2gym/Grasp-v0",
    "fm2gym/ApproachGrasp-v2",
    "fm2gym/ApproachGrasp-v1",
)


def digest(*arrays) -> str:
    """The first 16 hex digits of the SHA-256 of arrays' dtypes, shapes and bytes."""
    m = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        m.update(f"{a.dtype}{a.shape}".encode())
        m.update(a.tobytes())
    return m.hexdigest()[:16]


def first_stage(pre) -> str:
    """The digest of a :class:`~fm2gym.planner.Pregrasp`: its contacts, pose, maps, waves and the laws' rows."""
    a = pre.approach
    return digest(
        pre.contacts,
        pre.normals,
        pre.tip_targets,
        pre.pregrasp,
        pre.preshape,
        pre.distance,
        pre.cspace,
        pre.pre_approach,
        pre.waves.arrival.filled(-1.0),
        pre.waves.velocity,
        a.palm_positions,
        a.angles,
        a.leader_grey,
        a.leader_grey_gradient,
        a.tip_grey,
        [a.switch_step, a.stop_step],
        [a.stop_grey, pre.standoff],
        a.palm_path.points,
    )


def plans(scenes: int, hunt: int) -> dict[str, str]:
    """Fingerprints of first stages and whole plans (see the module's docstring), by scene."""
    from fm2gym import fm2
    from fm2gym.hand import HandSpec
    from fm2gym.planner import GraspPlanningError, plan_grasp, plan_pregrasp
    from fm2gym.scene import MAX_CLUTTER, sample_scene

    out = {}

    def record(key, scene, whole):
        try:
            pre = plan_pregrasp(scene)
            out[key] = first_stage(pre)
            if whole:
                plan = plan_grasp(scene, pregrasp=pre)
                out[key + "/grasp"] = digest(plan.angles, plan.followers, plan.tip_grey, *plan.finger_paths)
        except (GraspPlanningError, fm2.NoPathError) as err:
            out[key] = f"error: {type(err).__name__}: {err}"

    for hand in ("three_finger", "five_finger"):
        spec = getattr(HandSpec, hand)()
        for kind in ("box", "cylinder", "sphere", "clutter"):
            for s in range(scenes):
                if kind == "clutter":
                    scene = sample_scene(2000 + s, "random", clutter=4, hand=spec)
                else:
                    scene = sample_scene(1000 + s, kind, hand=spec)
                record(f"plan/{hand}/{kind}/{s}", scene, s < 5)
    for s in range(hunt):
        record(f"cluttered/{s}", sample_scene(3000 + s, "random", clutter=MAX_CLUTTER), False)
    return out


def episodes(n: int) -> dict[str, str]:
    """Fingerprints of ``n`` seeded random-action episodes per id of :data:`IDS`, with and without features."""
    import gymnasium as gym

    import fm2gym  # noqa: F401 - registers the ids

    def info_text(info):  # scalars as numbers, arrays by their bytes' digest
        return json.dumps({k: (float(v) if np.isscalar(v) else digest(v)) for k, v in sorted(info.items())})

    def record(key, env, seed, policy):
        obs, info = env.reset(seed=seed)
        env.action_space.seed(seed)
        arrays, infos = [obs["observation"], obs["desired_goal"], obs["achieved_goal"]], [info_text(info)]
        for _ in range(25 if policy is None else 10_000):
            action = env.action_space.sample() if policy is None else policy.predict(obs, deterministic=True)[0]
            obs, reward, terminated, truncated, info = env.step(action)
            arrays += [obs["observation"], [reward, terminated, truncated]]
            infos.append(info_text(info))
            if terminated or truncated:
                break
        text = hashlib.sha256("".join(infos).encode()).hexdigest()[:12]
        out[key] = digest(*arrays) + ":" + text

    out = {}
    runs = [(i, f, {}) for i in IDS + MORE_IDS for f in ("fm2", "none")]
    runs += [(i, "fm2", {"reward_type": "fm2"}) for i in FM2_REWARD_IDS]
    for env_id, features, options in runs:
        tag = "".join(f"/{k}={v}" for k, v in options.items())
        with contextlib.closing(gym.make(env_id, features=features, **options)) as env:
            for seed in range(n):
                record(f"episode/{env_id}/{features}{tag}/{seed}", env, seed, None)
    from fm2gym.expert import FM2Expert

    for env_id in EXPERT_IDS:  # whole expert episodes: the successes, the lift and their rewards
        with contextlib.closing(gym.make(env_id)) as env:
            for seed in range(min(n, 2)):
                record(f"expert/{env_id}/{seed}", env, seed, FM2Expert(env))
    return out


def compare(a: Path, b: Path) -> int:
    """Print the keys whose fingerprints differ; 0 when none does (and both hold the same keys)."""
    x, y = json.loads(a.read_text()), json.loads(b.read_text())
    differ = sorted(k for k in x.keys() & y.keys() if x[k] != y[k])
    only = sorted(x.keys() ^ y.keys())
    print(f"{len(x.keys() & y.keys())} compared, {len(differ)} differ, {len(only)} in one file only")
    for k in differ[:20]:
        print(f"  {k}: {x[k][:70]} | {y[k][:70]}")
    return int(bool(differ or only))


def main() -> int:
    """Write the fingerprints to a JSON file, or compare two such files (exit status 1 when they differ)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, nargs="?", help="the JSON file to write")
    parser.add_argument("--compare", type=Path, nargs=2, metavar=("A", "B"))
    parser.add_argument("--scenes", type=int, default=15, help="seeded scenes per object and hand")
    parser.add_argument("--hunt", type=int, default=150, help="scenes with MAX_CLUTTER obstacles")
    parser.add_argument("--episodes", type=int, default=3, help="seeded episodes per id and features")
    args = parser.parse_args()
    if args.compare:
        return compare(*args.compare)
    if args.out is None:
        parser.error("give the JSON file to write, or --compare A B")
    for name in ("scenes", "hunt", "episodes"):
        if getattr(args, name) < 0:
            parser.error(f"--{name} must be >= 0, got {getattr(args, name)}")
    out = plans(args.scenes, args.hunt) | episodes(args.episodes)
    args.out.write_text(json.dumps(out, indent=0, sort_keys=True))
    errors = sum(v.startswith("error") for v in out.values())
    print(f"{len(out)} fingerprints ({errors} planning errors) written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
