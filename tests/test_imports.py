"""The package's import structure: no circle between its modules, type-only imports included (ARCHITECTURE.md's
one-way data flow)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = {"fm2gym": ROOT / "fm2gym", "fm2gym.envs": ROOT / "envs", "fm2gym.baselines": ROOT / "baselines"}


def _modules() -> dict[str, Path]:
    """Every module of the three packages (subpackages such as ``fm2gym.planning`` included) by its name."""
    found = {}
    for package, folder in SOURCES.items():
        for f in folder.rglob("*.py"):
            parts = list(f.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join([package, *parts])] = f
    return found


def _imports(path: Path, package: str, modules: set[str]) -> set[str]:
    """The package's modules that ``path`` imports: at its top, inside its functions, and under
    ``if TYPE_CHECKING:`` (a type-only import that runs back up the data flow is a circle too)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the importing module's package
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in found if m in modules}


def test_no_import_circle_between_the_packages_modules():
    modules = _modules()
    graph = {}
    for name, path in modules.items():
        package = name if path.stem == "__init__" else name.rsplit(".", 1)[0]
        graph[name] = _imports(path, package, set(modules)) - {name}
    # A top package's __init__ is imported by each of its modules' imports; it is not an edge of the data flow.
    inits = set(SOURCES)
    graph = {m: {d for d in deps if d not in inits} for m, deps in graph.items()}
    circles, state = [], {}

    def walk(node, stack):
        state[node] = "open"
        for dep in sorted(graph[node]):
            if state.get(dep) == "open":
                circles.append(stack[stack.index(dep) :] + [dep])
            elif dep not in state:
                walk(dep, [*stack, dep])
        state[node] = "done"

    for m in sorted(graph):
        if m not in state:
            walk(m, [m])
    assert not circles, " ; ".join(" -> ".join(c) for c in circles)


def test_type_only_and_function_level_imports_are_edges(tmp_path):
    source = tmp_path / "m.py"
    source.write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from fm2gym.a import X\n"
        "def f():\n    from . import b\n"
    )
    assert _imports(source, "fm2gym", {"fm2gym.a", "fm2gym.b", "fm2gym.c"}) == {"fm2gym.a", "fm2gym.b"}


def _run(code: str) -> str:
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()


def test_the_planning_modules_load_neither_gymnasium_pybullet_nor_torch():
    code = (
        "import sys, fm2gym.grid, fm2gym.fm2, fm2gym.planner, fm2gym.hand, fm2gym.workspace, fm2gym.scene;"
        "import fm2gym.fields, fm2gym.objects, fm2gym.actions, fm2gym.formation, fm2gym.contacts;"
        "print(sorted(m for m in ('gymnasium', 'pybullet', 'torch') if m in sys.modules))"
    )
    assert _run(code) == "[]"


def test_the_ids_are_registered_whichever_of_fm2gym_and_gymnasium_comes_first():
    after = "import fm2gym.grid; import gymnasium as gym; print('fm2gym/Grasp-v1' in gym.registry)"
    before = "import gymnasium as gym; import fm2gym; print(len([i for i in gym.registry if i.startswith('fm2gym/')]))"
    assert _run(after) == "True" and _run(before) == "40"  # 24 v0/v1, 12 v2, 4 v3
