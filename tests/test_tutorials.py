"""Each tutorial in docs/tutorials/ runs to the end in its short form (WHIPPLE_RL_TUTORIAL_SHORT=1).

The scripts are the tutorial pages of the documentation (rendered by docs/tutorials/_render.py);
here they run as a user would run them, each in a fresh process in an empty folder.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = ROOT / "docs" / "tutorials"
SCRIPTS = sorted(p for p in TUTORIALS.glob("[0-9][0-9]_*.py"))
TIMEOUT_S = 150


def test_every_tutorial_has_a_page_and_the_page_renders():
    assert len(SCRIPTS) >= 6, SCRIPTS
    sys.path.insert(0, str(TUTORIALS))
    try:
        import _render
    finally:
        sys.path.remove(str(TUTORIALS))
    pages = {m.group(1): page for page in TUTORIALS.glob("*.md")
             for m in re.finditer(r"<!--\s*tutorial:\s*([\w.\-]+\.py)\s*-->", page.read_text())}
    for script in SCRIPTS:
        assert script.name in pages, f"no page in docs/tutorials/ includes {script.name}"
        md = _render.percent_to_markdown(script.read_text())
        assert "```python" in md and "# %%" not in md and "kernelspec" not in md


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_tutorial_runs_short(script, tmp_path):
    env = dict(os.environ, WHIPPLE_RL_TUTORIAL_SHORT="1", MPLBACKEND="Agg", OMP_NUM_THREADS="1",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=TIMEOUT_S)
    wall = time.perf_counter() - t
    assert proc.returncode == 0, f"{script.name} failed after {wall:.0f} s:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    out = tmp_path / "tutorial-output"
    assert out.is_dir() and any(out.rglob("*.png")), f"{script.name} wrote no figure"


def test_api_docstring_lines_become_list_items():
    """The API reference's griffe extension (docs/tutorials/_griffe_docstrings.py) keeps one line per parameter."""
    sys.path.insert(0, str(TUTORIALS))
    try:
        import _griffe_docstrings as g
    finally:
        sys.path.remove(str(TUTORIALS))
    text = ("Summary: not an item.\n\nspeed: forward speed (m/s).\nduration (s): ride time;\n  continued.\n"
            "A new sentence.\n\n=== ===\na   b\n=== ===\nx   y\n=== ===\n\nArgs:\n    path: indented, untouched.")
    out = g.reformat(text).splitlines()
    assert out[0] == "Summary: not an item."
    assert "- ``speed``: forward speed (m/s)." in out and "- ``duration`` (s): ride time;" in out
    assert out[out.index("A new sentence.") - 1] == ""
    assert out.count("```text") == 1 and "    path: indented, untouched." in out
