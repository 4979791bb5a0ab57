"""The documentation's examples run: every ```python block of README.md and docs/*.md, and the
scripts in examples/ (each in a fresh namespace / process)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"```python\n(.*?)```", re.S)


def blocks():
    for doc in DOCS:
        for i, code in enumerate(BLOCK.findall(doc.read_text())):
            yield pytest.param(code, id=f"{doc.name}-{i}")


@pytest.mark.parametrize("code", list(blocks()))
def test_doc_block_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "<doc>", "exec"), {"__name__": "__doc_example__"})


FAST_EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.py") if "slow" not in p.stem)


@pytest.mark.parametrize("script", FAST_EXAMPLES, ids=lambda p: p.name)
def test_example_runs(script, tmp_path):
    r = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stderr[-2000:]


def test_cli_help_lists_the_commands():
    from typer.testing import CliRunner

    from geardyn.cli import app

    r = CliRunner().invoke(app, ["--help"])
    assert r.exit_code == 0 and "tvms" in r.output
