"""Figures and meshes of fitted constraint models (``sctlearn fit --plot / --mesh``).

Shapes are drawn over the extent of the segment's data: a plane as the patch covering the
projected positions, a line over the demonstrated range, a circle over the arc the positions
cover, volumes as their surface of revolution, all clipped to an equal-scale cube around the
data.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn.constraints import ConstraintModel
from sctlearn.constraints._kernels import perp_basis

Array = NDArray[np.float64]

__all__ = [
    "COLOURS",
    "clip_to_box",
    "export_meshes",
    "figure_fits",
    "model_mesh",
    "model_polylines",
    "plane_patch",
    "plot_fits",
    "view_box",
]


#: One palette, one meaning, in every figure: demonstrated poses, the suggested surface
#: model (eq. 6.2 class) and the suggested volume model (eq. 6.3 class).
COLOURS = {"poses": "0.45", "surface": "tab:blue", "volume": "tab:orange"}


def _params(model: ConstraintModel) -> dict[str, Any]:
    """The model's geometry in its serialised form (the keys of docs/constraints.md)."""
    return model.to_dict()["params"]


def _circle(c: Array, n: Array, r: float, k: int = 64, a0: float = 0.0, a1: float = 2 * np.pi):
    e1, e2 = perp_basis(np.asarray(n, dtype=float))
    a = np.linspace(a0, a1, k)
    return c + r * (np.outer(np.cos(a), e1) + np.outer(np.sin(a), e2))


def _arc_range(c: Array, n: Array, points: Array) -> tuple[float, float]:
    """Angular range ``(a0, a1)`` (rad, a0 < a1) that the points cover around the axis
    ``(c, n)``, measured in :func:`perp_basis` coordinates: the circle minus its largest
    empty gap."""
    e1, e2 = perp_basis(np.asarray(n, dtype=float))
    v = points - c
    ang = np.sort(np.mod(np.arctan2(v @ e2, v @ e1), 2 * np.pi))
    if ang.size < 2:
        return 0.0, 2 * np.pi
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    k = int(np.argmax(gaps))
    if gaps[k] < np.deg2rad(10):  # the data goes all the way round
        return 0.0, 2 * np.pi
    a0 = ang[(k + 1) % ang.size]
    a1 = ang[k]
    return float(a0), float(a1 if a1 > a0 else a1 + 2 * np.pi)


def _revolution_profile(model: ConstraintModel) -> tuple[Array, Array, Array, Array]:
    """(origin, axis, heights (K,), radii (K,)) of a solid of revolution."""
    prm = _params(model)
    d = np.asarray(prm["direction"], dtype=float)
    L = float(prm["length"])
    h = np.linspace(0.0, L, 24)
    if model.name == "Cone":
        return np.asarray(prm["apex"]), d, h, h * np.tan(prm["aperture_angle"])
    if model.name == "Cylinder":
        return np.asarray(prm["point"]), d, h, np.full_like(h, prm["radius"])
    a, b, k = prm["neck_radius"], prm["mouth_radius"] - prm["neck_radius"], prm["exponent"]
    return np.asarray(prm["apex"]), d, h, a + b * (h / L) ** k


def _plane_extent(model: ConstraintModel, points: Array) -> tuple[Array, Array, Array, Array]:
    """(point, e1, e2, [[a_min, a_max], [b_min, b_max]]) of a plane over the data's extent:
    the rectangle along the principal axes of the projected positions (in-plane axes ``e1``,
    ``e2`` from their 2-D covariance) covering them between the 0.5 % and 99.5 % quantiles."""
    prm = _params(model)
    c, n = np.asarray(prm["point"], dtype=float), np.asarray(prm["normal"], dtype=float)
    u1, u2 = perp_basis(n)
    v = points - c
    ab = np.column_stack([v @ u1, v @ u2])
    if ab.shape[0] >= 2:
        _, vecs = np.linalg.eigh(np.cov(ab.T) + 1e-18 * np.eye(2))
        w1, w2 = vecs[:, 1], vecs[:, 0]  # major axis first
    else:
        w1, w2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    e1, e2 = w1[0] * u1 + w1[1] * u2, w2[0] * u1 + w2[1] * u2
    a, b = v @ e1, v @ e2
    q = (0.5, 99.5)  # a few stray samples do not stretch the patch
    return c, e1, e2, np.array([np.percentile(a, q), np.percentile(b, q)])


def plane_patch(model: ConstraintModel, points: Array) -> Array:
    """Corners ``(4, 3)`` of a Plane/Planar model's patch over the extent of ``points``."""
    c, e1, e2, ext = _plane_extent(model, points)
    (a0, a1), (b0, b1) = ext
    return np.array([c + x * e1 + y * e2 for x, y in ((a0, b0), (a1, b0), (a1, b1), (a0, b1))])


def model_polylines(model: ConstraintModel, points: Array) -> list[Array]:
    """Polylines ``(K, 3)`` that draw ``model`` over the extent of ``points`` ``(N, 3)``.

    A plane is the rectangle covering the projected positions (with a grid), a line the
    demonstrated range, a circle the arc the positions cover (plus its axis over the data's
    extent along it), a solid of revolution its rings and generatrices.
    """
    prm = _params(model)
    name = model.name
    if name in ("Plane", "Planar"):
        c, e1, e2, ((a0, a1), (b0, b1)) = _plane_extent(model, points)
        corners = plane_patch(model, points)
        rect = np.vstack([corners, corners[:1]])
        grid = [
            np.array([c + x * e1 + b0 * e2, c + x * e1 + b1 * e2]) for x in np.linspace(a0, a1, 5)
        ]
        grid += [
            np.array([c + a0 * e1 + y * e2, c + a1 * e1 + y * e2]) for y in np.linspace(b0, b1, 5)
        ]
        return [rect, *grid]
    if name in ("Line", "Prismatic"):
        p, d = np.asarray(prm["point"]), np.asarray(prm["direction"])
        t = (points - p) @ d
        return [np.array([p + t.min() * d, p + t.max() * d])]
    if name in ("ArcCircle", "AxialRotation"):
        c = np.asarray(prm.get("center", prm.get("axis_point")), dtype=float)
        n = np.asarray(prm.get("normal", prm.get("axis_direction")), dtype=float)
        n = n / np.linalg.norm(n)
        r = float(prm["radius"])
        a0, a1 = _arc_range(c, n, points)
        h = (points - c) @ n
        lo, hi = min(float(h.min()), 0.0), max(float(h.max()), 0.0)
        pad = max(0.1 * r, 0.01)
        axis = np.array([c + (lo - pad) * n, c + (hi + pad) * n])
        return [_circle(c, n, r, 96, a0, a1), axis]
    if name in ("Cone", "Cylinder", "CurvedFunnel"):
        o, d, h, r = _revolution_profile(model)
        e1, e2 = perp_basis(d)
        lines = [_circle(o + hh * d, d, rr) for hh, rr in zip(h[::6], r[::6], strict=True)]
        lines.append(_circle(o + h[-1] * d, d, r[-1]))
        for a in np.linspace(0, 2 * np.pi, 8, endpoint=False):
            u = np.cos(a) * e1 + np.sin(a) * e2
            lines.append(o + np.outer(h, d) + np.outer(r, u))
        return lines
    return []


def _densify(line: Array, step: float) -> Array:
    """Resample a polyline so consecutive points are at most ``step`` apart."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return line
    k = max(int(np.ceil(s[-1] / step)) + 1, line.shape[0])
    u = np.linspace(0.0, s[-1], k)
    return np.column_stack([np.interp(u, s, line[:, i]) for i in range(3)])


def clip_to_box(line: Array, lo: Array, hi: Array) -> Array:
    """The polyline with points outside the box ``[lo, hi]`` set to NaN (a gap in the
    plot), after densifying it to 1/200 of the box, so a model never draws outside the
    data's region (``(K, 3)`` → ``(K', 3)``)."""
    step = float(np.max(hi - lo)) / 200.0
    dense = _densify(np.asarray(line, dtype=float), max(step, 1e-6))
    out = dense.copy()
    outside = np.any((dense < lo - 1e-12) | (dense > hi + 1e-12), axis=1)
    out[outside] = np.nan
    return out


def view_box(points: Array, margin: float = 0.15, min_half: float = 0.01) -> tuple[Array, Array]:
    """A cube ``(lo, hi)`` around ``points`` ``(N, 3)``: same length on every axis (so a
    straight track looks straight), ``margin`` of the half-size added on each side."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    mid = (lo + hi) / 2
    half = max(float(np.max(hi - lo)) / 2, min_half) * (1 + margin)
    return mid - half, mid + half


def _frame(origin: Array, axis: Array) -> Array:
    """4×4 transform taking +Z to ``axis`` and the origin to ``origin``."""
    e1, e2 = perp_basis(np.asarray(axis, dtype=float))
    T = np.eye(4)
    T[:3, :3] = np.column_stack([e1, e2, axis])
    T[:3, 3] = origin
    return T


def model_mesh(model: ConstraintModel, points: Array, thickness: float = 0.004) -> Any:
    """A :class:`trimesh.Trimesh` of ``model`` over the extent of ``points`` ``(N, 3)``."""
    import trimesh

    prm = _params(model)
    name = model.name
    if name in ("Plane", "Planar"):
        c, n = np.asarray(prm["point"]), np.asarray(prm["normal"])
        e1, e2 = perp_basis(n)
        v = points - c
        a, b = v @ e1, v @ e2
        centre = c + 0.5 * (a.min() + a.max()) * e1 + 0.5 * (b.min() + b.max()) * e2
        size = [max(np.ptp(a), thickness), max(np.ptp(b), thickness), thickness]
        return trimesh.creation.box(extents=size, transform=_frame(centre, n))
    if name in ("Line", "Prismatic"):
        p, d = np.asarray(prm["point"]), np.asarray(prm["direction"])
        t = (points - p) @ d
        seg = np.array([p + t.min() * d, p + max(t.max(), t.min() + thickness) * d])
        return trimesh.creation.cylinder(radius=thickness, segment=seg)
    if name in ("ArcCircle", "AxialRotation"):
        c = np.asarray(prm.get("center", prm.get("axis_point")))
        n = np.asarray(prm.get("normal", prm.get("axis_direction")))
        r = max(float(prm["radius"]), 2 * thickness)
        return trimesh.creation.torus(
            major_radius=r, minor_radius=thickness, transform=_frame(c, n)
        )
    o, d, h, r = _revolution_profile(model)
    profile = np.column_stack([np.maximum(r, 1e-6), h])
    return trimesh.creation.revolve(profile, transform=_frame(o, d), sections=48)


def _suggested(report: Any, seg: dict[str, Any]) -> list[ConstraintModel]:
    out = []
    for kind in ("surface", "volume"):
        fit = report.best(seg["index"], kind)
        if fit is not None:
            out.append(fit.model)
    return out


def _mm(cost: float) -> str:
    """A cost (m) in millimetres with enough digits to tell models apart."""
    mm = 1000.0 * float(cost)
    return f"{mm:.3g} mm" if abs(mm) < 100 else f"{mm:.0f} mm"


def figure_fits(report: Any, segments: list[Any]) -> Any:
    """The figure of :func:`plot_fits` (a matplotlib ``Figure``), one 3-D panel per segment.

    Every panel has equal scale on x, y and z around the segment's positions (a cube), the
    positions in grey, the suggested surface model in blue drawn above them, the suggested
    volume model in orange, each clipped to the panel's cube, and a legend naming each model
    with its cost in mm (eq. 6.2 / eq. 6.3; both are metres).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    n = len(segments)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig = plt.figure(figsize=(5.2 * cols, 6.0 * rows))
    by_index = {s["index"]: s for s in report.segments}
    for i, seg_in in enumerate(segments):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        ax.computed_zorder = False  # draw in the zorder given: points, volume, surface
        P = seg_in.poses[:, :3, 3]
        lo, hi = view_box(P)
        seg = by_index[seg_in.index]
        ax.scatter(
            P[:, 0],
            P[:, 1],
            P[:, 2],
            s=3,
            c=COLOURS["poses"],
            alpha=0.35,
            depthshade=False,
            linewidths=0,
            zorder=1,
            label=f"demonstrated positions ({P.shape[0]})",
        )
        for kind, z, lw in (("volume", 2, 0.8), ("surface", 3, 2.0)):
            fit = report.best(seg["index"], kind)
            if fit is None:
                continue
            label = f"{kind}: {fit.model.name}, cost {_mm(fit.cost)}"
            if fit.model.name in ("Plane", "Planar"):
                patch = Poly3DCollection(
                    [plane_patch(fit.model, P)], alpha=0.15, facecolor=COLOURS[kind], zorder=z
                )
                ax.add_collection3d(patch)
            for j, line in enumerate(model_polylines(fit.model, P)):
                c = clip_to_box(line, lo, hi)
                ax.plot(
                    c[:, 0],
                    c[:, 1],
                    c[:, 2],
                    color=COLOURS[kind],
                    lw=lw if j == 0 else 0.7 * lw,
                    ls="--"
                    if (kind == "surface" and j > 0 and "Rotation" in fit.model.name)
                    or (fit.model.name == "ArcCircle" and j > 0)
                    else "-",
                    zorder=z,
                    label=label if j == 0 else None,
                )
        event = f" — opened by {seg_in.event}" if getattr(seg_in, "event", "") else ""
        ax.set_title(f"segment {seg['index']}{event}", fontsize=9, pad=2)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect((1, 1, 1))
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(4))
        ax.tick_params(labelsize=7, pad=1)
        ax.set_xlabel("x (m)", fontsize=8, labelpad=4)
        ax.set_ylabel("y (m)", fontsize=8, labelpad=4)
        ax.set_zlabel("z (m)", fontsize=8, labelpad=2)
        ax.legend(
            fontsize=7,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.1),
            frameon=False,
            handlelength=1.5,
            markerscale=3,
        )
    fig.subplots_adjust(left=0.02, right=0.95, top=0.95, bottom=0.16, wspace=0.18, hspace=0.5)
    return fig


def plot_fits(report: Any, segments: list[Any], path: str | os.PathLike[str]) -> None:
    """Save :func:`figure_fits` as a PNG at ``path`` (written atomically)."""
    import matplotlib.pyplot as plt

    from sctlearn.io.atomic import atomic_path

    fig = figure_fits(report, segments)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def export_meshes(report: Any, segments: list[Any], path: str | os.PathLike[str]) -> None:
    """Write a glTF-binary scene with the suggested shapes of every segment (one node each,
    named ``segment<k>_<Model>``)."""
    import trimesh

    from sctlearn.io.atomic import atomic_path

    scene = trimesh.Scene()
    for seg_in in segments:
        seg = next(s for s in report.segments if s["index"] == seg_in.index)
        P = seg_in.poses[:, :3, 3]
        for model in _suggested(report, seg):
            scene.add_geometry(
                model_mesh(model, P),
                node_name=f"segment{seg['index']}_{model.name}",
                geom_name=f"segment{seg['index']}_{model.name}",
            )
    with atomic_path(path) as tmp:
        data = scene.export(file_type="glb")
        with open(tmp, "wb") as fh:
            fh.write(data)
