"""scripts/fingerprints.py: hashes of plans and episodes, to show a speed change computes the same things."""

import importlib.util
import json
from pathlib import Path

spec = importlib.util.spec_from_file_location("fingerprints", Path(__file__).parents[1] / "scripts" / "fingerprints.py")
fingerprints = importlib.util.module_from_spec(spec)
spec.loader.exec_module(fingerprints)


def test_fingerprints_repeat_and_tell_a_change(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(fingerprints, "IDS", ("fm2gym/Grasp-v1",))
    for more in ("MORE_IDS", "FM2_REWARD_IDS", "EXPERT_IDS"):
        monkeypatch.setattr(fingerprints, more, ())
    a = fingerprints.plans(1, 1) | fingerprints.episodes(1)
    b = fingerprints.plans(1, 1) | fingerprints.episodes(1)
    assert a == b and len(a) == 2 * 4 * 2 + 1 + 2  # first stages and whole plans, a cluttered scene, 2 episodes
    (tmp_path / "a.json").write_text(json.dumps(a))
    (tmp_path / "b.json").write_text(json.dumps(b))
    assert fingerprints.compare(tmp_path / "a.json", tmp_path / "b.json") == 0
    changed = dict(a, **{"plan/three_finger/box/0": "0" * 16})
    (tmp_path / "b.json").write_text(json.dumps(changed))
    assert fingerprints.compare(tmp_path / "a.json", tmp_path / "b.json") == 1
    assert "1 differ" in capsys.readouterr().out
