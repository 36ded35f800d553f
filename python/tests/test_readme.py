"""The README's Python example runs as written."""

from __future__ import annotations

import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[2] / "README.md"


def test_readme_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README has a Python example"
    for code in blocks:
        scope: dict = {}
        exec(compile(code, str(README), "exec"), scope)
        assert scope["x_next"].shape == (1000, 8) and scope["H"].shape == (1000, 4, 8)
