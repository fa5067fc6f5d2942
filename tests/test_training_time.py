"""scripts/training_time.py: a trial's steps/s and episode lengths per window, from its Monitor files."""

import importlib.util
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "training_time", Path(__file__).parents[1] / "scripts" / "training_time.py"
)
training_time = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(training_time)


def test_windows_count_the_steps_of_the_episodes_that_ended_in_each(tmp_path):
    monitor = tmp_path / "trial" / "model" / "monitor"
    monitor.mkdir(parents=True)
    header = '#{"t_start": 0.0, "env_id": "x"}\nr,l,t,is_success\n'
    # Env 0: a long failed episode, then two short successes; env 1: one episode in each window.
    (monitor / "0.monitor.csv").write_text(header + "-1,100,5.0,False\n-0.1,10,12.0,True\n-0.1,10,14.0,True\n")
    (monitor / "1.monitor.csv").write_text(header + "-1,100,8.0,False\n-0.1,20,19.0,True\n")
    first, second = training_time.windows(tmp_path / "trial", window=10.0)
    assert first == {"minute": 0.0, "steps_per_s": 20.0, "episodes": 2, "mean_length": 100.0, "success": 0.0}
    # The last window ends at the last episode (19 s): 40 steps in 9 s.
    assert second["steps_per_s"] == pytest.approx(40 / 9) and second["mean_length"] == pytest.approx(40 / 3)
    assert second["success"] == 1.0 and second["episodes"] == 3
    with pytest.raises(SystemExit, match="no model/monitor"):
        training_time.windows(tmp_path, window=10.0)
