"""The report folder of ``sctlearn demo``: every file the page references exists, every table
is filled, the machine-readable pieces load with the package's own readers."""

from __future__ import annotations

import json
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np

from sctlearn.demo import MARKER


class _Page(HTMLParser):
    """Collects referenced URLs, tables (rows of cell texts), images and scripts."""

    def __init__(self) -> None:
        super().__init__()
        self.refs: list[str] = []
        self.images: list[str] = []
        self.scripts_src: list[str] = []
        self.tables: list[list[list[str]]] = []
        self._stack: list[list[list[str]]] = []
        self._cell: list[str] | None = None
        self.svgs = 0
        self.pres: dict[str, str] = {}
        self._pre: str | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("href", "src"):
            if a.get(key):
                self.refs.append(a[key])
        if tag == "img":
            self.images.append(a.get("src", ""))
        if tag == "script" and a.get("src"):
            self.scripts_src.append(a["src"])
        if tag == "table":
            self._stack.append([])
        elif tag == "tr" and self._stack:
            self._stack[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "svg":
            self.svgs += 1
        elif tag == "pre":
            self._pre = a.get("id", "")
            self.pres[self._pre] = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None and self._stack:
            self._stack[-1][-1].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "table" and self._stack:
            self.tables.append(self._stack.pop())
        elif tag == "pre":
            self._pre = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if self._pre is not None:
            self.pres[self._pre] += data


def _page(out: Path) -> _Page:
    p = _Page()
    p.feed((out / "index.html").read_text(encoding="utf-8"))
    return p


def test_report_replaced_the_older_report_as_a_whole(small_report):
    out = small_report["out"]
    assert not (out / "stale.txt").exists()
    assert json.loads((out / MARKER).read_text())["tool"] == "sctlearn demo"
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temp folders


def test_every_reference_of_the_page_exists(small_report):
    out = small_report["out"]
    page = _page(out)
    assert page.scripts_src == []  # self-contained: no script from anywhere
    local = []
    for ref in page.refs:
        u = urlparse(ref)
        if ref.startswith("#") or u.scheme == "data":
            continue
        assert u.scheme == "" and u.netloc == "", f"network reference {ref!r}"
        local.append(unquote(u.path))
    for ref in local:
        assert (out / ref).is_file(), ref
    names = {Path(r).name for r in local}
    for need in (
        "summary.json",
        "segments.json",
        "fits.json",
        "constraints.glb",
        "trace.mcap",
        "trials.json",
        "rank.json",
        "segments.png",
        "fits.png",
    ):
        assert need in names, need
    for img in page.images:
        assert (out / img).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", img


def test_every_table_is_filled(small_report):
    page = _page(small_report["out"])
    # summary + segments + 5 fit tables + trials
    assert len(page.tables) >= 8
    for table in page.tables:
        assert len(table) >= 2, table  # header and at least one row
        for row in table:
            assert row and all(cell != "" for cell in row), (table[0], row)
    summary = page.tables[0]
    assert summary[0][0] == "task" and summary[1][0] == "open-drawer"


def test_page_draws_the_state_machines_and_holds_the_yaml(small_report):
    import yaml

    from sctlearn.sct import load_skill

    out = small_report["out"]
    page = _page(out)
    assert page.svgs >= 2  # learned and library skill
    lib = yaml.safe_load(page.pres["yaml-open-drawer-library"])
    assert lib["name"] == "open_drawer" and "pull_open" in lib["states"]
    learned_text = page.pres["yaml-open-drawer-learned"]
    learned_file = out / "open-drawer" / "open-drawer.learned.yaml"
    assert learned_text == learned_file.read_text(encoding="utf-8")  # the file, comments kept
    sk = load_skill(learned_file)
    assert sk.name == "open_drawer_learned"
    assert len(sk.states) == small_report["summary"].tasks[0].segments


def test_summary_json_is_the_returned_summary(small_report):
    out, summary = small_report["out"], small_report["summary"]
    doc = json.loads((out / "summary.json").read_text())
    assert doc["settings"]["tasks"] == ["open-drawer"]
    assert doc["settings"]["trials"] == 1 and doc["settings"]["restarts"] == 2
    assert doc["settings"]["max_trial_s"] == 40.0
    (t,) = doc["tasks"]
    assert t["segments"] == summary.tasks[0].segments
    assert set(t["trials"]) == {
        "learned/spacemouse",
        "learned/emg",
        "library/spacemouse",
        "library/emg",
        "direct/direct",
    }
    assert t["learned"]["available"] and t["validation"]["learned"]["errors"] == []
    for run in t["trials"].values():
        assert run["n"] == 1 and 0.0 <= run["success_rate"] <= 1.0
    for rel in t["files"].values():
        assert (out / rel).is_file(), rel
    ended = [e.stage for e in small_report["events"] if e.seconds is not None]
    assert sorted(ended) == sorted(
        ["ingest", "segment", "fit", "rank", "build", "validate", "trials", "report"]
    )
    # a stage ends after what it needs; the rank may end before or after the fit and trials
    order = [s for s in ended if s != "rank"]
    assert order == ["ingest", "segment", "fit", "build", "validate", "trials", "report"]
    assert ended.index("segment") < ended.index("rank") < ended.index("report")
    started = [e.stage for e in small_report["events"] if e.seconds is None]
    assert sorted(started) == sorted(ended)  # every stage announced once, before it ends
    evs = small_report["events"]
    for i, e in enumerate(evs):
        if e.seconds is not None and e.stage != "report":
            assert any(f.stage == e.stage and f.seconds is None for f in evs[:i])
            assert e.cpu_seconds is not None and e.cpu_seconds >= 0
    assert set(t["stage_seconds"]) == set(ended) - {"report"} == set(t["stage_cpu_seconds"])


def test_machine_readable_pieces_load(small_report):
    import trimesh

    from sctlearn.io.load import load_demonstration
    from sctlearn.segment.document import read_segments

    task = small_report["out"] / "open-drawer"
    doc = read_segments(task / "segments.json")
    assert doc.n_demos == 6
    assert len(doc.demos) == 6  # the demo paths resolve from the report folder
    fits = json.loads((task / "fits.json").read_text())
    assert len(fits["segments"]) == doc.n_segments
    scene = trimesh.load(task / "constraints.glb")
    assert len(scene.geometry) == 2 * doc.n_segments  # one surface and one volume each
    trace = load_demonstration(task / "trace.mcap")
    assert trace.n > 100 and np.isfinite(trace.poses).all()
