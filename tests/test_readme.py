"""The README's and the docs' examples run as written (documentation that cannot go stale).

Every ```python block of README.md, docs/*.md and docs/results/README.md runs, in this process, from the
repository's root. Every ```bash block runs too, each command in a fresh folder with small budgets, unless the
line above its fence is ``<!-- not run -->`` (an illustration: the install, a sweep, a benchmark that rewrites
BENCHMARKS.md); a command that ends in ``# prints X`` must print X. The README's "Baselines and demonstrations"
block runs in a test of its own, which also checks what its commands write.
"""

import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = [README, *sorted((ROOT / "docs").glob("*.md")), ROOT / "docs" / "results" / "README.md"]
NOT_RUN = "<!-- not run -->"
SHELLS = ("bash", "sh", "shell")
TRAINING_SECTION = "Baselines and demonstrations"  # the README heading whose bash block the last test runs
FENCE = re.compile(r"^(?:(" + re.escape(NOT_RUN) + r")[ \t]*\n)?```(\w*)[ \t]*\n(.*?)^```", re.M | re.S)
PRINTS = re.compile(r"\s#\s*prints\s+(.*?)\s*$")


@dataclass(frozen=True)
class Block:
    """A fenced code block: the file it is in, the line of its fence, its language and text, and the level-2
    heading it sits under."""

    path: Path
    line: int
    lang: str
    text: str
    run: bool
    section: str

    @property
    def name(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def _blocks(path: Path) -> list[Block]:
    text = path.read_text()
    out = []
    for m in FENCE.finditer(text):
        fence = m.start(2) - 3
        headings = re.findall(r"^## (.+)$", text[:fence], re.M)
        out.append(
            Block(
                path=path,
                line=text.count("\n", 0, fence) + 1,
                lang=m.group(2),
                text=m.group(3),
                run=m.group(1) is None,
                section=headings[-1] if headings else "",
            )
        )
    return out


BLOCKS = [b for doc in DOCS if doc.is_file() for b in _blocks(doc)]
PYTHON = [b for b in BLOCKS if b.lang == "python"]
TRAINING = next(b for b in BLOCKS if b.path == README and b.lang in SHELLS and b.section == TRAINING_SECTION)
SHELL = [b for b in BLOCKS if b.lang in SHELLS and b.run and b != TRAINING]


def test_readme_has_examples():
    assert len([b for b in PYTHON if b.path == README]) >= 4
    assert (ROOT / "docs" / "results" / "README.md") in {b.path for b in PYTHON}


def test_every_python_block_is_run():
    assert not [b.name for b in PYTHON if not b.run], f"a ```python block is always run: drop its {NOT_RUN}"


def test_the_readme_shows_that_the_planning_core_loads_no_simulator():
    checks = [c for b in SHELL if b.path == README for c in _commands(b.text) if "pybullet" in c[0]]
    assert [expected for _, expected in checks] == ["[]"]


@pytest.mark.parametrize("block", PYTHON, ids=[b.name for b in PYTHON])
def test_doc_example_runs(block, tmp_path, monkeypatch):
    monkeypatch.setenv("FM2GYM_CACHE", str(tmp_path))
    monkeypatch.chdir(ROOT)  # the docs' paths are the repository's
    namespace: dict = {"__name__": "__main__"}  # as a script runs it, __main__ guard included
    exec(compile(block.text, block.name, "exec"), namespace)
    env = namespace.get("env")
    if env is not None:
        env.close()


SMALL_BUDGETS = {"--n-timesteps": "300", "--episodes": "2", "--epochs": "2", "--eval-episodes": "2"}


def _commands(block: str) -> list[tuple[str, str | None]]:
    """The command lines of a shell block (continuation lines joined, comment lines dropped), each with what
    its ``# prints X`` comment says it prints (None without one)."""
    lines = block.replace("\\\n", " ").splitlines()
    out = []
    for line in lines:
        if line.strip() and not line.lstrip().startswith("#"):
            prints = PRINTS.search(line)
            out.append((line, prints.group(1) if prints else None))
    return out


def _shell_commands(section: str) -> list[list[str]]:
    """The commands of the first bash block under README heading ``section``, continuation lines joined."""
    text = README.read_text().split(f"## {section}\n", 1)[1]
    block = re.search(r"```bash\n(.*?)```", text, re.S).group(1)
    return [shlex.split(line, comments=True) for line, _ in _commands(block)]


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


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """``args`` (a documented ``python ...`` or ``fm2gym ...`` command) run in ``cwd`` with small budgets."""
    assert args[0] in ("python", "fm2gym"), f"{args[0]}: only python and fm2gym commands run; else mark {NOT_RUN}"
    program = [sys.executable] if args[0] == "python" else [sys.executable, "-m", "fm2gym.cli"]
    out = subprocess.run(program + _small(args)[1:], cwd=cwd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"{' '.join(args)}\n{out.stderr[-2000:]}"
    assert "Warning" not in out.stderr, f"{' '.join(args)}\n{out.stderr[-2000:]}"  # none the project causes
    return out


@pytest.mark.parametrize("block", SHELL, ids=[b.name for b in SHELL])
def test_doc_shell_commands_run_with_small_budgets(block, tmp_path, monkeypatch):
    monkeypatch.setenv("FM2GYM_CACHE", str(tmp_path / "cache"))
    for line, expected in _commands(block.text):
        out = _run(shlex.split(line, comments=True), tmp_path)
        if expected is not None:
            assert out.stdout.strip() == expected, f"{line}\nprinted {out.stdout.strip()!r}, not {expected!r}"


def test_readme_training_commands_run_as_written_with_small_budgets(tmp_path):
    commands = _shell_commands(TRAINING_SECTION)
    assert [c[0] for c in commands] == ["python"] * 3 + ["fm2gym", "python"]
    for args in commands:
        _run(args, tmp_path)
    assert (tmp_path / "runs/eval/grasp/results.md").is_file() and (tmp_path / "runs/bc/model.pt").is_file()
    assert (tmp_path / "runs/eval/grasp/curves.png").is_file()
