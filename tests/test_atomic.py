"""Atomic writes: complete or absent, never half-written, ordinary permissions."""

from __future__ import annotations

import os

import pytest

from sctlearn.io.atomic import atomic_open, write_json


def test_failed_write_leaves_old_file(tmp_path):
    target = tmp_path / "out.json"
    write_json(target, {"a": 1})
    with pytest.raises(RuntimeError), atomic_open(target) as fh:
        fh.write("partial")
        raise RuntimeError("boom")
    assert target.read_text() == '{\n  "a": 1\n}\n'
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_mode_follows_umask(tmp_path):
    target = tmp_path / "x.json"
    write_json(target, [1, 2])
    umask = os.umask(0)
    os.umask(umask)
    assert (target.stat().st_mode & 0o777) == (0o666 & ~umask)


def test_nonfinite_json(tmp_path):
    target = tmp_path / "y.json"
    write_json(target, {"lo": float("-inf"), "hi": float("inf"), "nan": float("nan")})
    assert target.read_text().split() == [
        "{",
        '"lo":',
        '"-inf",',
        '"hi":',
        '"inf",',
        '"nan":',
        "null",
        "}",
    ]
