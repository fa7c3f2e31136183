"""Fit figures: equal scale, models limited to the data, one palette, costs in mm."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.constraints import from_dict
from sctlearn.viz.fit import (
    COLOURS,
    clip_to_box,
    figure_fits,
    model_polylines,
    plane_patch,
    plot_fits,
    view_box,
)

pytest.importorskip("matplotlib")


class _Report:
    """The two things the figure needs of a FitReport: segments and best(index, kind)."""

    def __init__(self, fits):
        self.fits = fits  # {(index, kind): (model, cost)}
        idx = sorted({i for i, _ in fits})
        self.segments = [{"index": i} for i in idx]

    def best(self, index, kind):
        got = self.fits.get((index, kind))
        return None if got is None else SimpleNamespace(model=got[0], cost=got[1])


def _track(rng, n=200):
    """A straight 0.3 m drawer track along x with 1 mm noise, thin in y and z."""
    t = np.linspace(0.0, 0.3, n)
    P = np.c_[0.5 + t, np.full(n, 0.1), np.full(n, 0.4)] + rng.normal(scale=1e-3, size=(n, 3))
    return SimpleNamespace(index=0, poses=se3.make_pose(np.eye(3), P), event="contact_on")


def test_plane_patch_lies_on_the_plane_and_covers_the_data(rng):
    n = np.array([0.0, 0.6, 0.8])
    plane = from_dict({"model": "Plane", "params": {"point": [0.1, 0.2, 0.3], "normal": n}})
    e1 = np.cross(n, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    ab = rng.uniform(-1, 1, size=(500, 2)) * [0.2, 0.05]  # an elongated, tilted patch
    P = np.array([0.1, 0.2, 0.3]) + ab[:, :1] * e1 + ab[:, 1:] * e2
    corners = plane_patch(plane, P)
    np.testing.assert_allclose((corners - [0.1, 0.2, 0.3]) @ n, 0.0, atol=1e-12)  # on it
    side = np.linalg.norm(np.diff(np.vstack([corners, corners[:1]]), axis=0), axis=1)
    # along the data's principal axes: 0.4 m × 0.1 m (quantiles 0.5–99.5 %), not a square
    assert sorted(side) == pytest.approx([0.1, 0.1, 0.4, 0.4], abs=0.01)


def test_arc_covers_only_the_demonstrated_angles():
    c, n, r = np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 1.0]), 0.4
    arc = from_dict({"model": "ArcCircle", "params": {"center": c, "normal": n, "radius": r}})
    a = np.linspace(np.deg2rad(-30), np.deg2rad(60), 50)  # a door swinging through 90°
    P = c + r * np.c_[np.cos(a), np.sin(a), np.zeros_like(a)]
    circle, axis = model_polylines(arc, P)
    np.testing.assert_allclose(np.linalg.norm(circle - c, axis=1), r, atol=1e-12)
    ang = np.degrees(np.arctan2(circle[:, 1], circle[:, 0]))
    assert ang.min() == pytest.approx(-30, abs=0.5) and ang.max() == pytest.approx(60, abs=0.5)
    np.testing.assert_allclose(np.cross(axis[1] - axis[0], n), 0.0, atol=1e-12)  # the axis


def test_clip_to_box_keeps_models_inside_the_view():
    lo, hi = np.zeros(3), np.ones(3)
    line = np.array([[-1.0, 0.5, 0.5], [2.0, 0.5, 0.5]])
    out = clip_to_box(line, lo, hi)
    inside = out[~np.isnan(out).any(axis=1)]
    assert inside[:, 0].min() >= 0.0 and inside[:, 0].max() <= 1.0
    assert inside[:, 0].max() - inside[:, 0].min() > 0.98  # the part inside is all drawn


def test_view_box_is_a_cube_around_the_data(rng):
    P = _track(rng).poses[:, :3, 3]
    lo, hi = view_box(P)
    assert np.all(lo <= P.min(axis=0)) and np.all(hi >= P.max(axis=0))
    np.testing.assert_allclose(hi - lo, (hi - lo)[0])


def test_figure_equal_scale_layering_legend_and_costs(rng, tmp_path):
    seg = _track(rng)
    line = from_dict(
        {"model": "Line", "params": {"point": [0.5, 0.1, 0.4], "direction": [1.0, 0, 0]}}
    )
    cyl = from_dict(
        {
            "model": "Cylinder",
            "params": {
                "point": [0.5, 0.1, 0.4],
                "direction": [1.0, 0, 0],
                "length": 0.3,
                "radius": 0.02,
            },
            "projection": "inside",
        }
    )
    report = _Report({(0, "surface"): (line, 0.00123), (0, "volume"): (cyl, 0.0000456)})
    fig = figure_fits(report, [seg])
    (ax,) = fig.axes
    spans = [np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())]
    np.testing.assert_allclose(spans, spans[0])  # a straight track looks straight
    np.testing.assert_allclose(ax.get_box_aspect() / ax.get_box_aspect()[0], 1.0)
    assert ax.computed_zorder is False
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts == [
        "demonstrated positions (200)",
        "volume: Cylinder, cost 0.0456 mm",
        "surface: Line, cost 1.23 mm",
    ]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    surface = lines["surface: Line, cost 1.23 mm"]
    volume = lines["volume: Cylinder, cost 0.0456 mm"]
    points = ax.collections[0]
    assert surface.get_zorder() > volume.get_zorder() > points.get_zorder()  # surface on top
    assert surface.get_color() == COLOURS["surface"] and volume.get_color() == COLOURS["volume"]
    lo = np.array([ax.get_xlim()[0], ax.get_ylim()[0], ax.get_zlim()[0]])
    hi = np.array([ax.get_xlim()[1], ax.get_ylim()[1], ax.get_zlim()[1]])
    for ln in ax.get_lines():  # every model line stays inside the view
        xyz = np.array(ln.get_data_3d()).T
        xyz = xyz[~np.isnan(xyz).any(axis=1)]
        assert np.all(xyz >= lo - 1e-9) and np.all(xyz <= hi + 1e-9)
    assert ax.get_title() == "segment 0 — opened by contact_on"
    out = tmp_path / "fits.png"
    plot_fits(report, [seg], out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
