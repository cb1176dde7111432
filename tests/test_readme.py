"""The README's examples print what the README says they print."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _section(title: str) -> str:
    text = README.read_text()
    start = text.index(f"## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


def test_python_api_example_prints_what_the_readme_shows(tmp_path):
    sec = _section("Python API")
    code = re.search(r"```python\n(.*?)```", sec, re.S).group(1)
    shown = re.search(r"prints[^\n]*\n\n```\n(.*?)```", sec, re.S).group(1)
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout == shown
