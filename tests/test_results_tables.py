"""scripts/results_tables.py: the results' tables in the docs are their committed reports', never typed by hand."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("results_tables", ROOT / "scripts" / "results_tables.py")
results_tables = importlib.util.module_from_spec(spec)
spec.loader.exec_module(results_tables)

REPORT = """# Sweep `s`

Made by `fm2gym report s` from 2 trials.

| algo | env | IQM success |
|---|---|---:|
| ppo | fm2gym/Grasp-v2 | 0.80 |

| a | b | differs in | P(a > b) | 95% CI |
|---|---|---|---:|---|
| x | y | features | 0.90 | [0.70, 1.00] |

## Against the planner

fm2gym/Grasp-v2, object random:

| agent | success | length |
|---|---|---:|
| ppo features=fm2 | 0.80 [0.70, 0.90] | 12 |

![performance_profile](performance_profile.png)
"""


def test_the_committed_docs_hold_their_reports_tables():
    assert results_tables.main(["--check"]) == 0


def test_a_stale_copy_is_rewritten_from_its_report_and_check_names_it(tmp_path, capsys):
    (tmp_path / "sweeps" / "s").mkdir(parents=True)
    (tmp_path / "sweeps" / "s" / "report.md").write_text(REPORT)
    doc = tmp_path / "doc.md"
    doc.write_text(
        "Before.\n\n<!-- report: sweeps/s/report.md rows planner -->\n| algo | env | IQM success |\n"
        "|---|---|---:|\n| ppo | fm2gym/Grasp-v2 | 0.99 |\n<!-- /report -->\n\nAfter.\n"
    )
    assert results_tables.main([str(doc), "--check"]) == 1 and "doc.md" in capsys.readouterr().err
    assert "0.99" in doc.read_text()  # --check changes nothing
    assert results_tables.main([str(doc)]) == 0
    text = doc.read_text()
    assert "| ppo | fm2gym/Grasp-v2 | 0.80 |" in text and "0.99" not in text
    assert "| ppo features=fm2 | 0.80 [0.70, 0.90] | 12 |" in text and "performance_profile" not in text
    assert text.startswith("Before.") and text.endswith("<!-- /report -->\n\nAfter.\n")
    assert results_tables.main([str(doc), "--check"]) == 0


@pytest.mark.parametrize(
    ("block", "message"),
    [
        ("<!-- report: sweeps/none/report.md rows -->\n<!-- /report -->\n", "no such report"),
        ("<!-- report: sweeps/s/report.md floors -->\n<!-- /report -->\n", "no floors table"),
        ("<!-- report: sweeps/s/report.md curves -->\n<!-- /report -->\n", "part 'curves' is not one of"),
    ],
)
def test_a_bad_block_names_its_report_and_part(tmp_path, block, message):
    (tmp_path / "sweeps" / "s").mkdir(parents=True)
    (tmp_path / "sweeps" / "s" / "report.md").write_text(REPORT)
    doc = tmp_path / "doc.md"
    doc.write_text(block)
    with pytest.raises(ValueError, match=message):
        results_tables.main([str(doc)])


def test_an_iqm_quoted_with_its_report_must_be_one_of_its_rows(tmp_path, capsys):
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "report.md").write_text(
        "| algo | IQM success | 95% CI |\n|---|---:|---|\n| ppo | 0.80 | [0.70, 0.90] |\n"
    )
    doc = tmp_path / "doc.md"
    doc.write_text("| id | best agent |\n|---|---|\n| Grasp | PPO: 0.80 [0.70, 0.90] ([report](s/report.md)) |\n")
    assert results_tables.main([str(doc), "--check"]) == 0
    doc.write_text(doc.read_text().replace("0.90]", "0.95]"))
    assert results_tables.main([str(doc), "--check"]) == 1
    assert "0.80 [0.70, 0.95] (s/report.md) is no row of its report" in capsys.readouterr().err
