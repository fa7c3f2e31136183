"""The Python examples of docs/constraints.md and docs/fit.md run as written."""

from __future__ import annotations

import re

import pytest

DOCS = ["constraints.md", "fit.md"]


@pytest.mark.parametrize("name", DOCS)
def test_docs_examples_run(repo_dir, name):
    text = (repo_dir / "docs" / name).read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, f"{name} has no python example"
    for code in blocks:
        exec(compile(code, f"docs/{name}", "exec"), {})
