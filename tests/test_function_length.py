"""No function over MAX_LINES lines (its def line to the last line of its body): a function that long does
several things, each of which wants a name."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_LINES = 80
#: The files held to MAX_LINES (globs relative to the repository's root): the planner, the env and training.
CHECKED = ("fm2gym/planner.py", "fm2gym/planning/*.py", "envs/*.py", "baselines/train.py")


def long_functions(source: str, limit: int = MAX_LINES) -> list[tuple[str, int, int]]:
    """The functions and methods (nested ones too) of ``source`` longer than ``limit`` lines: (qualified
    name, def line, length), the length counted from the def line (decorators left out) to the body's
    last line."""
    found = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = f"{prefix}{child.name}"
                length = child.end_lineno - child.lineno + 1
                if length > limit:
                    found.append((name, child.lineno, length))
                visit(child, f"{name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return found


def _files(patterns) -> list[Path]:
    return sorted({f for pattern in patterns for f in ROOT.glob(pattern)})


def test_no_planning_function_is_longer_than_80_lines():
    files = _files(CHECKED)
    assert any(f.parent.name == "planning" for f in files)  # the globs still find the package
    too_long = [
        f"{f.relative_to(ROOT)}:{line} {name} ({length} lines)"
        for f in files
        for name, line, length in long_functions(f.read_text())
    ]
    assert not too_long, f"functions over {MAX_LINES} lines: " + "; ".join(too_long)


def test_the_length_counts_from_the_def_line_to_the_bodys_last_line():
    def function(name, body_lines, indent=""):
        return f"{indent}def {name}():\n" + "".join(f"{indent}    x{i} = {i}\n" for i in range(body_lines))

    # 80 lines from its def (81 with its decorator): in; a method of 81 lines: out.
    source = "@staticmethod\n" + function("fits", 79) + "\nclass A:\n" + function("method", 80, "    ")
    assert long_functions(source) == [("A.method", 84, 81)]
