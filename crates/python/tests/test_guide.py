"""GUIDE.md's "Using dfacs from Python" example prints what the guide says."""

import contextlib
import io
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


def test_the_guide_example_prints_what_the_guide_shows():
    with open(os.path.join(ROOT, "GUIDE.md"), encoding="utf-8") as f:
        guide = f.read()
    section = re.search(r"^## Using dfacs from Python\n(.*?)(?=^## )", guide, flags=re.S | re.M)
    assert section, "GUIDE.md has no 'Using dfacs from Python' section"
    text = section.group(1)
    assert "pip install ./crates/python" in text
    code = re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)
    shown = re.findall(r"^```text\n(.*?)^```", text, flags=re.S | re.M)
    assert len(code) == 1 and len(shown) == 1, (len(code), len(shown))
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(code[0], "GUIDE.md: Using dfacs from Python", "exec"), {})
    assert printed.getvalue() == shown[0]
