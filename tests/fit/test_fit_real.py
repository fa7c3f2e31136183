"""Real recordings of other labs (../shared/datasets; skipped when absent): position-only
drawer and door tracks (Sturm et al., IROS 2010) and the PR2 cabinet door (HRL)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from sctlearn import se3
from sctlearn.constraints._kernels import perp_basis
from sctlearn.fit.pipeline import SegmentInput, fit_segments, segments_from_demos
from sctlearn.fit.specs import circle_in_plane, plane_from_points

pytestmark = pytest.mark.shared

# The last ~10 % of this track leaves the door's circle by ~2 cm (the hook slips off the
# handle). Eq. 6.2 is a mean of absolute distances and all but ignores it; a plain
# least-squares fit is pulled 1.5 cm inwards by it. Known exception: checked within 2 cm.
SLIPPING_END = {"left_door/003.log": 0.02}
# volumes are not asked about here; Prismatic / AxialRotation must come back as skipped
MODELS = "Plane,Line,ArcCircle,Prismatic,AxialRotation"


def _load(files):
    try:
        from sctlearn.io import load_demonstration

        return [load_demonstration(f, format="sturm") for f in files]
    except ImportError:  # pragma: no cover - before the tabular importer existed
        from sctlearn.io import Demonstration

        out = []
        for f in files:
            p = np.loadtxt(f)[:, :3]
            out.append(
                Demonstration(
                    np.arange(len(p), dtype=float), se3.make_pose(None, p), has_orientation=False
                )
            )
        return out


def lsq_circle_radius(P):
    """Plain least-squares circle: best plane (SVD), then geometric circle fit in it."""
    c, n = plane_from_points(P)
    cc, r = circle_in_plane(P, c, n)
    e1, e2 = perp_basis(n)
    x, y = (P - c) @ e1, (P - c) @ e2
    z0 = [(cc - c) @ e1, (cc - c) @ e2, r]
    return float(least_squares(lambda z: np.hypot(x - z[0], y - z[1]) - z[2], z0).x[2])


def _sturm(datasets_dir, kind):
    d = datasets_dir / "sturm_articulation" / "mechanisms_iros_2010" / kind
    if not d.is_dir():
        pytest.skip(f"{d} is not present")
    files = sorted(d.glob("*.log"))
    return files, _load(files)


def test_real_drawers_suggest_prismatic_or_line(datasets_dir):
    files, demos = _sturm(datasets_dir, "drawer")
    assert all(not d.has_orientation for d in demos)
    rep = fit_segments(segments_from_demos(demos), models=MODELS, restarts=1, seed=0, jobs=2)
    for f, seg in zip(files, rep.segments, strict=True):
        assert seg["position_only"]
        assert {s["model"] for s in seg["skipped"]} == {"Prismatic", "AxialRotation"}
        assert seg["suggested"]["surface"] in ("Prismatic", "Line"), (f.name, seg["surfaces"])
        # the tracks wobble 1.3-3.5 mm RMS across the line (lag-1 autocorrelation 0.82-0.92)
        # over 45 cm: the selection noise is the 2 % path term (9 mm), not the 0.5 mm jitter
        assert seg["noise"]["position_m"] < 0.001
        assert 0.008 < seg["noise"]["selection_position_m"] < 0.0095


@pytest.mark.parametrize("kind", ["left_door", "right_door"])
def test_real_doors_suggest_arc_with_least_squares_radius(datasets_dir, kind):
    files, demos = _sturm(datasets_dir, kind)
    rep = fit_segments(segments_from_demos(demos), models=MODELS, restarts=1, seed=0, jobs=2)
    for f, d, seg in zip(files, demos, rep.segments, strict=True):
        assert seg["suggested"]["surface"] in ("AxialRotation", "ArcCircle"), f.name
        row = next(r for r in seg["surfaces"] if r["model"] == seg["suggested"]["surface"])
        r_ls = lsq_circle_radius(d.positions)
        tol = SLIPPING_END.get(f"{kind}/{f.name}", 0.01)
        assert abs(row["params"]["radius"] - r_ls) < tol, (f.name, row["params"]["radius"], r_ls)


def test_real_pr2_cabinet_door(datasets_dir):
    d = datasets_dir / "hrl_pr2_cabinet_door"
    if not d.is_dir():
        pytest.skip(f"{d} is not present")
    segs = []
    for i, f in enumerate(sorted(d.glob("*.npz"))):
        try:  # the foundation importer (hrl_pr2 preset, auto-detected)
            from sctlearn.io import load_demonstration

            demo = load_demonstration(f)
            H, has_q = demo.poses, demo.has_orientation
        except ImportError:  # pragma: no cover - before the tabular importer existed
            H, has_q = se3.make_pose(None, np.load(f)["ee_list"]), False
        assert not has_q
        segs.append(SegmentInput(i, H, has_orientation=has_q, source=f.name))
    rep = fit_segments(segs, models=MODELS, restarts=1, seed=0, jobs=2)
    for s_in, seg in zip(segs, rep.segments, strict=True):
        assert seg["suggested"]["surface"] in ("AxialRotation", "ArcCircle"), seg["surfaces"]
        row = next(r for r in seg["surfaces"] if r["model"] == seg["suggested"]["surface"])
        r_ls = lsq_circle_radius(s_in.poses[:, :3, 3])
        assert abs(row["params"]["radius"] - r_ls) < 0.01, (s_in.source, row["params"], r_ls)


def test_real_circular_wiping_suggests_plane(datasets_dir):
    """Figueroa's rim wiping (4 demos, wipe phase = label 2): circles wiped on a plane. The
    suggestion is Plane, not the ArcCircle a loose tolerance used to pick (4.6 cm error)."""
    f = datasets_dir / "figueroa_wiping" / "circular_wiping_dataset.mat"
    if not f.is_file():
        pytest.skip(f"{f} is not present")
    from scipy.io import loadmat

    raw = loadmat(f, squeeze_me=True, struct_as_record=False)
    segs = []
    for i, (demo, labels) in enumerate(zip(raw["proc_data"], raw["True_states"], strict=True)):
        X = np.asarray(demo.X, dtype=float)
        wipe = np.asarray(labels).reshape(-1) == 2
        q = X[3:7, wipe].T  # qi qj qk qw, the (x, y, z, w) order
        H = se3.make_pose(
            se3.matrices_from_quaternions(q / np.linalg.norm(q, axis=1)[:, None]), X[0:3, wipe].T
        )
        segs.append(SegmentInput(i, H, source=f"demo {i}"))
    rep = fit_segments(segs, models="Plane,Planar,Line,ArcCircle", restarts=2, seed=0, jobs=2)
    got = [s["suggested"]["surface"] for s in rep.segments]
    assert got.count("Plane") >= len(got) - 1, [
        (s["suggested"], s["surfaces"]) for s in rep.segments
    ]


#: other folders of the Sturm set (their mechanism, at least this many of the tracks suggested
#: as its class; regression values of docs/fit.md's per-set table). The sliding cabinet (3/8:
#: regrasps jump the path 1-2 cm sideways) and the folders without a documented mechanism
#: are not asserted.
OTHER_STURM = {
    "drawer_one": (("Line", "Prismatic"), 9),
    "cabinet_one": (("ArcCircle", "AxialRotation"), 10),
    "microwave": (("ArcCircle", "AxialRotation"), 2),
    "second_set/dishwasher": (("ArcCircle", "AxialRotation"), 7),
    "mechanisms_iros_2010/dishwasher": (("ArcCircle", "AxialRotation"), 8),
}


@pytest.mark.parametrize("folder", list(OTHER_STURM))
def test_real_other_mechanisms(datasets_dir, folder):
    d = datasets_dir / "sturm_articulation" / folder
    if not d.is_dir():
        pytest.skip(f"{d} is not present")
    files = sorted(d.glob("*.log"))
    demos = _load(files)
    rep = fit_segments(segments_from_demos(demos), models=MODELS, restarts=1, seed=0, jobs=2)
    allowed, least = OTHER_STURM[folder]
    got = [s["suggested"]["surface"] for s in rep.segments]
    assert sum(g in allowed for g in got) >= least, got
