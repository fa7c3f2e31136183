"""The Python example of docs/segment.md runs as written (on the bundled sample demo)."""

from __future__ import annotations

import re

import pytest

from sctlearn.errors import DataWarning


def test_segment_docs_example(repo_dir, tmp_path, monkeypatch, capsys):
    text = (repo_dir / "docs" / "segment.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1
    sample = repo_dir / "demos" / "samples" / "drawer_demo.mcap"
    code = blocks[0].replace('"demos/samples/drawer_demo.mcap"', repr(str(sample)))
    monkeypatch.chdir(tmp_path)
    with pytest.warns(DataWarning, match="consensus is off"):
        exec(compile(code, "docs/segment.md", "exec"), {})  # noqa: S102 - our own docs
    out = capsys.readouterr().out.split()
    assert (tmp_path / "segments.json").is_file()
    assert int(out[0]) >= 2
