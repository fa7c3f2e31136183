"""The bundled library is found from a checkout and can be overridden."""

from __future__ import annotations

from pathlib import Path

from sctlearn.sct import library_dir, load_skill


def test_library_dir_in_checkout(repo_dir):
    assert library_dir() == repo_dir / "library"
    assert (library_dir() / "skills" / "open_drawer.yaml").is_file()


def test_library_dir_override(monkeypatch, tmp_path: Path, repo_dir):
    (tmp_path / "skills").mkdir()
    src = (repo_dir / "library" / "skills" / "release.yaml").read_text()
    (tmp_path / "skills" / "release.yaml").write_text(src)
    monkeypatch.setenv("SCTLEARN_LIBRARY", str(tmp_path))
    assert library_dir() == tmp_path
    assert load_skill("release").name == "release"
