"""The README's embedding example runs as written, and the public names resolve."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import gateway

README = Path(__file__).resolve().parent.parent / "README.md"


def test_the_readme_embedding_example_runs_and_every_axis_ends_enabled():
    text = README.read_text()
    section = text[text.index("## Embedding"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md#embedding", "exec"), {})
    lines = out.getvalue().splitlines()
    assert len(lines) == 3, lines
    for line in lines:
        name, rest = line.split(": ", 1)
        assert rest.startswith("enabled"), line
        assert float(re.search(r"rms error ([0-9.]+) mrad", rest).group(1)) < 5.0, line


def test_every_public_name_resolves():
    for name in gateway.__all__:
        assert getattr(gateway, name) is not None, name
