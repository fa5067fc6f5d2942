"""The README's Python examples run as written (documentation that cannot go stale)."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_readme_has_examples():
    assert len(BLOCKS) >= 4


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, tmp_path, monkeypatch):
    monkeypatch.setenv("FM2GYM_CACHE", str(tmp_path))
    namespace: dict = {"__name__": "__main__"}  # as a script runs it, __main__ guard included
    exec(compile(BLOCKS[index], f"README.md block {index}", "exec"), namespace)
    env = namespace.get("env")
    if env is not None:
        env.close()


SMALL_BUDGETS = {"--n-timesteps": "300", "--episodes": "2", "--epochs": "2", "--eval-episodes": "2"}


def _shell_commands(section: str) -> list[list[str]]:
    """The commands of the first bash block under README heading ``section``, continuation lines joined."""
    text = README.read_text().split(f"## {section}\n", 1)[1]
    block = re.search(r"```bash\n(.*?)```", text, re.S).group(1).replace("\\\n", " ")
    return [shlex.split(line) for line in block.splitlines() if line.strip() and not line.lstrip().startswith("#")]


def _small(args: list[str]) -> list[str]:
    """``args`` with every budget option at its small value, and train's added where the file's would apply."""
    out = [
        SMALL_BUDGETS.get(prev, a) if prev in SMALL_BUDGETS else a
        for prev, a in zip(["", *args[:-1]], args, strict=True)
    ]
    if "fm2gym.baselines.train" in out:
        out += [
            opt for key in ("--n-timesteps", "--eval-episodes") if key not in out for opt in (key, SMALL_BUDGETS[key])
        ]
        out += ["--no-progress-bar"]
    return out


def test_readme_training_commands_run_as_written_with_small_budgets(tmp_path):
    commands = _shell_commands("Baselines and demonstrations")
    assert [c[0] for c in commands] == ["python"] * 3 + ["fm2gym", "python"]
    for args in commands:
        program = [sys.executable] if args[0] == "python" else [sys.executable, "-m", "fm2gym.cli"]
        out = subprocess.run(program + _small(args)[1:], cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, f"{' '.join(args)}\n{out.stderr[-2000:]}"
        assert "Warning" not in out.stderr, f"{' '.join(args)}\n{out.stderr[-2000:]}"  # none the project causes
    assert (tmp_path / "runs/eval/grasp/results.md").is_file() and (tmp_path / "runs/bc/model.pt").is_file()
    assert (tmp_path / "runs/eval/grasp/curves.png").is_file()
