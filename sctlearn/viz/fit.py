"""Figures and meshes of fitted constraint models (``sctlearn fit --plot / --mesh``).

Shapes are drawn over the extent of the segment's data: a plane as the rectangle covering
the projected positions, a line over the demonstrated range, circles over the full turn,
volumes as their surface of revolution.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn.constraints import ConstraintModel
from sctlearn.constraints._kernels import perp_basis

Array = NDArray[np.float64]

__all__ = ["model_polylines", "model_mesh", "plot_fits", "export_meshes"]


def _circle(c: Array, n: Array, r: float, k: int = 64) -> Array:
    e1, e2 = perp_basis(np.asarray(n, dtype=float))
    a = np.linspace(0, 2 * np.pi, k)
    return c + r * (np.outer(np.cos(a), e1) + np.outer(np.sin(a), e2))


def _revolution_profile(model: ConstraintModel) -> tuple[Array, Array, Array, Array]:
    """(origin, axis, heights (K,), radii (K,)) of a solid of revolution."""
    prm = model.get_params()
    d = np.asarray(prm["direction"], dtype=float)
    L = float(prm["length"])
    h = np.linspace(0.0, L, 24)
    if model.name == "Cone":
        return np.asarray(prm["apex"]), d, h, h * np.tan(prm["aperture_angle"])
    if model.name == "Cylinder":
        return np.asarray(prm["point"]), d, h, np.full_like(h, prm["radius"])
    a, b, k = prm["neck_radius"], prm["mouth_radius"] - prm["neck_radius"], prm["exponent"]
    return np.asarray(prm["apex"]), d, h, a + b * (h / L) ** k


def model_polylines(model: ConstraintModel, points: Array) -> list[Array]:
    """Polylines ``(K, 3)`` that draw ``model`` over the extent of ``points`` ``(N, 3)``."""
    prm = model.get_params()
    name = model.name
    if name in ("Plane", "Planar"):
        c, n = np.asarray(prm["point"]), np.asarray(prm["normal"])
        e1, e2 = perp_basis(n)
        v = points - c
        a, b = v @ e1, v @ e2
        corners = [(a.min(), b.min()), (a.max(), b.min()), (a.max(), b.max()), (a.min(), b.max())]
        rect = np.array([c + x * e1 + y * e2 for x, y in corners + corners[:1]])
        grid = [
            np.array([c + x * e1 + b.min() * e2, c + x * e1 + b.max() * e2])
            for x in np.linspace(a.min(), a.max(), 5)
        ]
        return [rect, *grid]
    if name in ("Line", "Prismatic"):
        p, d = np.asarray(prm["point"]), np.asarray(prm["direction"])
        t = (points - p) @ d
        return [np.array([p + t.min() * d, p + t.max() * d])]
    if name in ("ArcCircle", "AxialRotation"):
        c = np.asarray(prm.get("center", prm.get("axis_point")))
        n = np.asarray(prm.get("normal", prm.get("axis_direction")))
        r = float(prm["radius"])
        return [_circle(c, n, r), np.array([c - 0.1 * n, c + 0.1 * n])]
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

    prm = model.get_params()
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


def plot_fits(report: Any, segments: list[Any], path: str | os.PathLike[str]) -> None:
    """Save a figure with, per segment, the poses and the suggested model of each class."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sctlearn.io.atomic import atomic_path

    n = len(segments)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig = plt.figure(figsize=(5 * cols, 4.5 * rows))
    by_index = {s["index"]: s for s in report.segments}
    colours = {"surface": "tab:blue", "volume": "tab:orange"}
    for i, seg_in in enumerate(segments):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        P = seg_in.poses[:, :3, 3]
        ax.scatter(P[:, 0], P[:, 1], P[:, 2], s=2, c="0.3", alpha=0.5, label="poses")
        seg = by_index[seg_in.index]
        title = [f"segment {seg['index']}"]
        for kind in ("surface", "volume"):
            fit = report.best(seg["index"], kind)
            if fit is None:
                continue
            for j, line in enumerate(model_polylines(fit.model, P)):
                ax.plot(
                    line[:, 0],
                    line[:, 1],
                    line[:, 2],
                    color=colours[kind],
                    lw=1,
                    label=f"{fit.model.name} ({fit.cost:.4f})" if j == 0 else None,
                )
            title.append(f"{kind}: {fit.model.name}")
        ax.set_title("\n".join(title), fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.legend(fontsize=7, loc="upper left")
        lo, hi = P.min(axis=0), P.max(axis=0)
        mid, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 0.01) * 1.2
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
    fig.tight_layout()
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
