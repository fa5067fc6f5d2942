"""The built wheel, not only the source tree: it must hold fm2gym.envs and every data file of the package."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _package_files() -> set[str]:
    """Every file the installed package must have, as wheel paths (envs/ and baselines/ install under fm2gym/)."""
    files = set()
    for src, dest in (("fm2gym", "fm2gym"), ("envs", "fm2gym/envs"), ("baselines", "fm2gym/baselines")):
        for f in (ROOT / src).rglob("*"):
            if f.is_file() and "__pycache__" not in f.parts and f.suffix != ".pyc":
                files.add(f"{dest}/{f.relative_to(ROOT / src).as_posix()}")
    return files


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("src")
    ignore = shutil.ignore_patterns(".venv", ".git", "runs", "build", "dist", "*.egg-info", "__pycache__", ".*cache")
    shutil.copytree(ROOT, src / "fm2gym", ignore=ignore)
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "build",
            "--wheel",
            "--no-isolation",
            "--outdir",
            str(out),
            str(src / "fm2gym"),
        ],
        check=True,
        capture_output=True,
    )
    (whl,) = out.glob("fm2gym-*.whl")
    return whl


def test_wheel_holds_envs_and_every_package_file(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "fm2gym/envs/__init__.py" in names
    missing = _package_files() - names
    assert not missing, f"the wheel lacks {sorted(missing)}"


def test_wheel_declares_the_console_script_and_extras(wheel):
    with zipfile.ZipFile(wheel) as zf:
        meta = next(n for n in zf.namelist() if n.endswith(".dist-info/METADATA"))
        entry = next(n for n in zf.namelist() if n.endswith(".dist-info/entry_points.txt"))
        metadata, entry_points = zf.read(meta).decode(), zf.read(entry).decode()
    assert "fm2gym = fm2gym.cli:main" in entry_points
    for extra in ("rl", "demos", "dev"):
        assert f"Provides-Extra: {extra}" in metadata


def test_wheel_installs_and_imports_outside_the_source_tree(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--quiet", "--target", str(target), str(wheel)],
        check=True,
    )
    code = "import fm2gym, fm2gym.envs, fm2gym.fm2; print(fm2gym.__file__)"
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env={"PYTHONPATH": str(target)},
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().startswith(str(target))
