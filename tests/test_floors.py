"""The floors beside every agent: the zero, random and best-constant actions, the constant chosen on tuning
seeds disjoint from the evaluation's, in ``evaluate`` and in the sweeps' reports with P(agent > best floor)."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from fm2gym.baselines import evaluate, floors, report

import fm2gym  # noqa: F401 - registers the ids

SWEEP = Path(__file__).resolve().parents[1] / "docs" / "results" / "sweeps" / "grasp-features"


@pytest.mark.parametrize("n_fingers, moves_palm, size", [(3, False, 9), (3, True, 12), (5, False, 15)])
def test_the_constant_grid_is_documented_and_bounded(n_fingers, moves_palm, size):
    grid = floors.constant_grid(n_fingers, moves_palm)
    assert len(grid) == len(floors.FINGER_RATES) * (len(floors.PALM_RATES) if moves_palm else 1)
    assert all(a.shape == (size,) and np.all(np.abs(a) <= 1) for a in grid)
    assert len({a.tobytes() for a in grid}) == len(grid)


def test_evaluate_runs_the_floors_and_writes_the_constant_s_choice(tmp_path):
    out = tmp_path / "eval"
    argv = ["--env", "fm2gym/Grasp-v2", "--object", "box", "--episodes", "2", "--seed", "200000"]
    argv += ["--constant-episodes", "1", "--out", str(out)]
    result = evaluate.main(argv + ["--agent", "zero", "--agent", "random", "--agent", "constant"])
    agents = result["agents"]
    assert agents["zero"]["summary"]["successes"] == 0
    choice = agents["constant"]["constant_choice"]
    assert choice["tuning_seeds"] == [floors.TUNING_SEED, floors.TUNING_SEED]  # disjoint from 200000..
    assert choice["action"] in [g["action"] for g in choice["grid"]] and len(choice["grid"]) == 12
    assert agents["constant"]["path"].startswith("constant:")
    assert "constant_choice" in json.loads((out / "results.json").read_text())["agents"]["constant"]


def test_a_report_shows_the_floors_and_p_over_the_best_floor(tmp_path):
    sweep = tmp_path / "grasp-features"
    shutil.copytree(SWEEP, sweep, ignore=shutil.ignore_patterns("*.png", "floors_*.json"))
    floor = {"env": "fm2gym/GraspDense-v1", "object": "random", "episodes": 30, "eval_seeds": [200000, 200029]}
    floor |= {"zero": 0.0, "random": 0.05, "constant": 0.9, "constant_choice": {"action": [0.0, 0.0, 0.1] * 3}}
    (sweep / "floors_GraspDense-v1_random.json").write_text(json.dumps(floor))
    report.write_report(sweep, reps=200)
    agg = json.loads((sweep / "aggregate.json").read_text())
    floor_rows = [r for r in agg["rows"] if r.get("floor")]
    assert sorted(r["algo"] for r in floor_rows) == ["constant", "random", "zero"]
    agents = [r for r in agg["rows"] if not r.get("floor")]
    assert all(r["best_floor"] == 0.9 and 0 <= r["p_over_floor"] <= 1 for r in agents)
    by_features = {r["features"]: r for r in agents}
    # grasp-features' PPO with features: 5 seeds all above 0.9 but one; without: most below.
    assert by_features["fm2"]["p_over_floor"] > by_features["none"]["p_over_floor"]
    text = (sweep / "report.md").read_text()
    assert "P(> best floor)" in text and "| constant | fm2gym/GraspDense-v1 | random | 0.90 |" in text


def test_the_constant_is_never_scored_on_its_tuning_seeds(tmp_path):
    argv = ["--env", "fm2gym/Grasp-v2", "--episodes", "3", "--seed", str(floors.TUNING_SEED + 5), "--agent", "constant"]
    with pytest.raises(ValueError, match="overlap the constant's tuning seeds"):
        evaluate.main(argv + ["--out", str(tmp_path)])
    with pytest.raises(ValueError, match="comma-separated numbers"):
        evaluate.agent_spec("constant:0,zero,1")
