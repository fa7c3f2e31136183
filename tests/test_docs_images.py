"""Every image a docs page shows is in the repository and is a real PNG of a sane size."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PNG = b"\x89PNG\r\n\x1a\n"


def _images() -> list[tuple[str, Path]]:
    out = []
    for page in sorted((REPO / "docs").glob("*.md")):
        for ref in re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", page.read_text(encoding="utf-8")):
            out.append((page.name, (page.parent / ref).resolve()))
    return out


def test_docs_images_exist_and_are_png():
    images = _images()
    assert any(p.name == "segment-pour.png" for _, p in images)
    for page, path in images:
        assert path.is_file(), f"{page} shows {path.name}, which is missing"
        data = path.read_bytes()
        assert data.startswith(PNG), f"{page}: {path.name} is not a PNG"
        assert 10_000 < len(data) < 400_000, f"{page}: {path.name} is {len(data)} bytes"
