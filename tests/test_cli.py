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


def test_plan_writes_the_papers_figures_and_metrics(tmp_path, capsys):
    import json

    assert main(["plan", "--object", "cylinder", "--seed", "3", "--out", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    names = [p.rsplit("/", 1)[-1] for p in captured.out.split()]
    assert names == [
        "fig5_velocity_slice.png",
        "fig_grey_levels.png",
        "fig6_7_approach.png",
        "fig8_workspace_walls.png",
        "fig9_10_grasp.png",
        "metrics.json",
    ]
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["scene"] == {"object": "cylinder", "seed": 3, "size": data["scene"]["size"]}
    assert data["metrics"]["success"] == 1.0 and data["metrics"]["contact_error_max"] <= 0.002
    assert data["metrics"]["switch"] == "grey_gradient" and data["metrics"]["final_segment_turn_deg"] <= 10.0
    assert "planned cylinder seed 3 (three_finger hand): success True" in captured.err


def test_plan_rejects_a_negative_clutter(capsys):
    import pytest

    for clutter in ("-1", "100000000"):  # the second would take forever to place
        with pytest.raises(SystemExit) as exc:
            main(["plan", "--clutter", clutter])
        assert exc.value.code == 2 and "--clutter must be a number of obstacles in [0, 20]" in capsys.readouterr().err


def test_expert_rejects_an_unknown_env_in_one_line(capsys):
    import pytest

    with pytest.raises(SystemExit) as exc:
        main(["expert", "--env", "fm2gym/Grasp-v9", "--episodes", "1"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "--env must be a registered environment id" in err and "Traceback" not in err


def test_every_subcommand_shows_its_options_defaults(capsys):
    import pytest

    for command, shown in (("plan", "(default: 3)"), ("expert", "(default: 20)"), ("collect", "(default: 100)")):
        with pytest.raises(SystemExit) as exc:
            main([command, "--help"])
        out = " ".join(capsys.readouterr().out.split())  # argparse wraps the help
        assert exc.value.code == 0 and shown in out, (command, out)


def test_plan_draws_the_five_finger_hands_grasp(tmp_path, capsys):
    import json

    assert main(["plan", "--hand", "five_finger", "--object", "box", "--seed", "3", "--out", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert len(captured.out.split()) == 6 and "planned box seed 3 (five_finger hand): success True" in captured.err
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["metrics"]["success"] == 1.0 and data["metrics"]["contact_error_max"] <= 0.002


def test_plan_draws_a_layouts_scene(tmp_path, capsys):
    import json

    import pytest

    assert main(["plan", "--object", "cylinder", "--layout", "bin", "--out", str(tmp_path)]) == 0
    assert "(three_finger hand, bin)" in capsys.readouterr().err
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["scene"]["layout"] == "bin" and data["metrics"]["success"] == 1.0
    with pytest.raises(SystemExit):
        main(["plan", "--layout", "shelf_"])
    assert "invalid choice: 'shelf_'" in capsys.readouterr().err


def test_plan_draws_the_route_as_the_paper_does(tmp_path, capsys):
    import json

    # Seed 40015's box among near boxes: a 161 deg turn at the sleeve's mouth by default.
    args = ["plan", "--layout", "clutter_near", "--seed", "40015", "--paper-route", "--out", str(tmp_path)]
    assert main(args) == 0
    assert "(three_finger hand, clutter_near, paper route)" in capsys.readouterr().err
    m = json.loads((tmp_path / "metrics.json").read_text())["metrics"]
    assert m["stop"] == "grey_level" and abs(m["stop_error_mm"]) < 1e-3
    assert m["max_turn_deg"] <= 45 and m["success"] == 1.0


def test_figures_layouts_draws_each_layouts_routes(tmp_path, capsys):
    assert main(["figures", "layouts", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.split()
    assert [p.rsplit("/", 1)[-1] for p in printed] == ["layout_routes.png"]
    assert (tmp_path / "layout_routes.png").stat().st_size > 50_000
