"""The command line, as a user calls it."""

import subprocess
import sys

from fm2gym.cli import main


def test_figures_fm2_writes_the_pngs(tmp_path, capsys):
    assert main(["figures", "fm2", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(tmp_path / "fm2_2d.png"), str(tmp_path / "fm2_3d.png")]
    for name in printed:
        with open(name, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_console_script_reports_bad_arguments():
    out = subprocess.run([sys.executable, "-m", "fm2gym.cli", "figures", "nope"], capture_output=True, text=True)
    assert out.returncode == 2 and "invalid choice: 'nope'" in out.stderr


def test_figures_hand_writes_the_stick_figure_and_workspaces(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("FM2GYM_CACHE", str(tmp_path / "cache"))
    assert main(["figures", "hand", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.split()
    assert [p.rsplit("/", 1)[-1] for p in printed] == ["hand_three_finger_hand.png", "workspaces_three_finger_hand.png"]
    assert all((tmp_path / p.rsplit("/", 1)[-1]).stat().st_size > 10_000 for p in printed)
