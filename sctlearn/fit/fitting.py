"""Fitting one constraint model to one segment: costs 6.2 / 6.3 and the best of M CMA-ES runs.

The cost of a surface model is eq. 6.2, the mean Dist (eq. 6.1) between each recorded pose
and its projection; a volume adds ``β·volume`` (eq. 6.3). Both are evaluated for a whole
CMA-ES population in one call of the model's broadcasting kernel (``(P, N)`` distances).
"""

from __future__ import annotations

import logging
import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.constraints import ConstraintModel, get_model_class
from sctlearn.constraints import _kernels as K
from sctlearn.constraints.base import BETA, check_projection
from sctlearn.errors import ArgumentError, FitError
from sctlearn.fit.cmaes import minimize_lockstep
from sctlearn.fit.specs import FitData, ModelSpec, _RevolutionSpec, check_spread, get_spec
from sctlearn.se3 import ALPHA

__all__ = [
    "ALPHA",
    "BETA",
    "RESTARTS",
    "ModelFit",
    "RestartResult",
    "fit_model",
    "fit_restarts",
    "SEARCH_POSES",
    "model_cost",
    "population_cost",
    "restart_seed",
    "check_fittable",
]

log = logging.getLogger(__name__)

#: Defaults of §6.4.1 (α and β are defined once, in se3 and constraints).
RESTARTS = 20


@dataclass(frozen=True)
class RestartResult:
    """One CMA-ES run: its cost on the optimised poses, the model parameters found and why it
    stopped (see :class:`sctlearn.fit.cmaes.LockstepResult`)."""

    restart: int
    cost: float
    params: dict[str, Any]
    nfev: int
    stop: str = ""


@dataclass(frozen=True)
class ModelFit:
    """The best of M restarts of one model on one segment.

    Attributes
    ----------
    model : ConstraintModel
        The fitted model (volume models with the fitting ``projection``).
    cost : float
        Eq. 6.2 (surfaces) or 6.3 (volumes) on all poses of the segment.
    restart_costs : tuple of float
        Cost of every restart on the optimised poses (best first is not implied).
    best_restart : int
    nfev : int
        Total candidate evaluations.
    seconds : float
        Wall time of the fit (sum over restarts when run in parallel).
    """

    model: ConstraintModel
    cost: float
    restart_costs: tuple[float, ...]
    best_restart: int
    nfev: int
    seconds: float


def restart_seed(seed: int | None, *keys: int | str) -> np.random.SeedSequence:
    """The seed sequence of one restart: independent of scheduling and of the other models."""
    ints = [zlib.crc32(k.encode()) if isinstance(k, str) else int(k) for k in keys]
    return np.random.SeedSequence([0 if seed is None else int(seed), *ints])


def check_fittable(name: str, data: FitData) -> None:
    """Raise :class:`FitError` if model ``name`` cannot be fitted to ``data`` (too few poses,
    degenerate positions, orientation needed but missing)."""
    cls = get_model_class(name)
    if data.n < cls.min_points:
        raise FitError(
            f"{cls.name}: needs at least {cls.min_points} poses, the segment has {data.n}"
        )
    if cls.uses_orientation and not data.has_orientation:
        raise FitError(
            f"{cls.name}: needs orientations; the recording is position-only "
            "(fit the position-only counterpart instead)"
        )
    spec = get_spec(name)
    check_spread(data, cls.name, spec.planar)


def population_cost(
    spec: ModelSpec,
    X: NDArray[np.float64],
    data: FitData,
    alpha: float = ALPHA,
    beta: float = BETA,
    projection: str = "inside",
) -> NDArray[np.float64]:
    """Costs ``(P,)`` of a population ``X`` ``(P, D)`` on the optimised poses of ``data``.

    One kernel call gives the ``(P, N)`` projections; the cost is eq. 6.2 (mean Dist, eq. 6.1)
    plus ``β·volume`` for volume models (eq. 6.3).
    """
    cls = get_model_class(spec.name)
    arrays = spec.decode(X, data)
    p, R = data.p_fit, data.R_fit
    mode = {"mode": projection} if cls.kind == "volume" else {}
    d = spec.distances(arrays, p, R, alpha, **mode)  # matrix products (all but AxialRotation)
    if d is None:
        p2, R2 = cls._kernel(p, R, **arrays, **mode)  # type: ignore[attr-defined]
        d = np.linalg.norm(p2 - p, axis=-1)
        if R2 is not None and alpha:
            d = d + alpha * se3.relative_angle(R2, R)
    cost = d.mean(axis=-1)
    if cls.kind == "volume":
        cost = cost + beta * spec.volume(arrays)  # type: ignore[attr-defined]
    return cost


def model_cost(
    model: ConstraintModel, poses: npt.ArrayLike, alpha: float = ALPHA, beta: float = BETA
) -> float:
    """Eq. 6.2 (surface) or 6.3 (volume) of a model on poses ``(N, 4, 4)``."""
    H = se3.check_poses(poses, "poses", batch=True)
    P = model.project(H)
    cost = float(np.mean(se3.dist(H, P, alpha=alpha)))
    if model.kind == "volume":
        cost += beta * model.volume()
    return cost


def _budget(dim: int) -> int:
    """Evaluation budget of one restart (``60·D + 150``; D = 6…10 gives 510–750)."""
    return 60 * dim + 150


#: Poses the restarts are scored on (an even subsample); the best one is polished on all.
SEARCH_POSES = 200
#: Two candidates are the same optimum when their projections of the data differ by less
#: than this fraction of the segment's spread ``s`` (RMS, eq. 6.1 with α).
SAME_TOL = 0.005


def _signature(
    spec: ModelSpec, X: NDArray[np.float64], data: FitData, alpha: float
) -> NDArray[np.float64]:
    """Projections ``(P, n, 3 + 9)`` of a few poses: a parameterisation-free picture of each
    candidate (volumes projected onto their surface, so the signature sees the whole wall)."""
    cls = get_model_class(spec.name)
    arrays = spec.decode(X, data)
    k = data.idx[:: max(1, len(data.idx) // 48)]
    mode = {"mode": "surface"} if cls.kind == "volume" else {}
    p2, R2 = cls._kernel(data.p[k], data.R[k], **arrays, **mode)  # type: ignore[attr-defined]
    parts = [np.broadcast_to(p2, (len(X), len(k), 3))]
    if R2 is not None:
        parts.append(alpha * np.broadcast_to(R2, (len(X), len(k), 3, 3)).reshape(len(X), -1, 9))
    return np.concatenate(parts, axis=-1)


def fit_restarts(
    name: str,
    data: FitData,
    seeds: Sequence[np.random.SeedSequence | int | None],
    *,
    alpha: float = ALPHA,
    beta: float = BETA,
    projection: str = "inside",
    maxfevals: int | None = None,
    search_poses: int | None = SEARCH_POSES,
) -> tuple[list[RestartResult], RestartResult]:
    """The M CMA-ES runs of model ``name`` in lockstep, then a polish of the best on all poses.

    Restart k starts from ``spec.start(data, rng_k, k)`` (0: closed form) with its own
    generator ``rng_k`` seeded by ``seeds[k]``. Every generation, one call of
    :func:`population_cost` scores the populations of all running restarts on an even
    subsample of ``search_poses`` poses (:func:`sctlearn.fit.cmaes.minimize_lockstep`); a
    restart whose projections of the data match an optimum another restart already found
    (within :data:`SAME_TOL` of the spread) stops early. The best restart is then polished
    by one more CMA-ES run on all poses of ``data`` (``data.idx``), started at it with a
    small step.

    Returns
    -------
    restarts : list of RestartResult
        One per restart, cost on the search subsample.
    best : RestartResult
        The polished best, cost on all poses of ``data``; ``restart`` is the index it came
        from.
    """
    spec = get_spec(name)
    rngs = [np.random.default_rng(sd) for sd in seeds]
    starts = [spec.start(data, rng, k) for k, rng in enumerate(rngs)]
    X0 = np.stack([x for x, _ in starts])
    S = np.stack([st for _, st in starts])
    sigma0 = np.where(np.arange(len(starts)) == 0, 1.0, 2.0)
    search = data.subset(search_poses) if search_poses else data
    budget = maxfevals or _budget(spec.free)

    def f(d: FitData) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
        return lambda X: population_cost(spec, X, d, alpha, beta, projection)

    tol = (SAME_TOL * data.s) ** 2

    def same(xa: NDArray[np.float64], xb: NDArray[np.float64]) -> NDArray[np.bool_]:
        sa, sb = _signature(spec, xa, search, alpha), _signature(spec, xb, search, alpha)
        return np.mean(np.sum((sa - sb) ** 2, axis=-1), axis=-1) < tol

    res = minimize_lockstep(
        f(search),
        X0,
        sigma0,
        stds=S,
        rngs=rngs,
        maxfevals=budget,
        tolfun=1e-6,
        tolx=1e-4,
        same=same,
    )
    results = [
        RestartResult(
            restart=k,
            cost=float(res.fun[k]),
            params=spec.finalize(spec.kwargs(res.x[k], data), data),
            nfev=int(res.nfev[k]),
            stop=res.stop[k],
        )
        for k in range(len(starts))
    ]
    k = int(np.argmin(res.fun))
    pol = minimize_lockstep(
        f(data),
        res.x[k : k + 1],
        0.1,
        stds=S[k : k + 1],
        rngs=[rngs[k]],
        maxfevals=budget // 2,
        tolfun=1e-7,
        tolx=1e-5,
    )
    x_best, nfev, stop = pol.x[0], int(pol.nfev[0]), pol.stop[0]
    if projection == "inside" and isinstance(spec, _RevolutionSpec):
        x_best, n_wall = wall_polish(
            spec,
            x_best,
            S[k],
            data,
            rngs[k],
            alpha=alpha,
            beta=beta,
            maxfevals=WALL_BUDGET * budget,
        )
        nfev += n_wall
        stop += ",wall"
    best = RestartResult(
        restart=k,
        cost=float(population_cost(spec, x_best[None], data, alpha, beta, projection)[0]),
        params=spec.finalize(spec.kwargs(x_best, data), data),
        nfev=nfev,
        stop=stop,
    )
    return results, best


#: Wall band of :func:`wall_polish`: points at most this many noise σ inside the wall.
WALL_BAND = 1.5
#: Evaluation budget of each wall-polish iteration, in restart budgets.
WALL_BUDGET = 4
#: ... and where the solid is wider than this many σ (near a tip, radii are noise).
WALL_MIN_RADIUS = 2.0


def wall_polish(
    spec: _RevolutionSpec,
    x: NDArray[np.float64],
    stds: NDArray[np.float64],
    data: FitData,
    rng: np.random.Generator,
    *,
    alpha: float = ALPHA,
    beta: float = BETA,
    maxfevals: int = 1000,
    iterations: int = 3,
) -> tuple[NDArray[np.float64], int]:
    """Re-fit the wall of a solid of revolution fitted with the ``inside`` cost (eq. 6.3).

    The minimiser of eq. 6.3 with ``inside`` projection is biased by the data's noise: the
    wall sits where ``β·area`` balances the fraction of poses left outside, i.e. outside the
    noise band of the demonstrations that touch the wall (a cone's apex 10–30 mm behind the
    truth at 2 mm noise). This polish keeps the poses in the wall's noise band — at most
    :data:`WALL_BAND` noise σ (``data.noise_pos``) inside it, or outside, and where the solid
    is wider than :data:`WALL_MIN_RADIUS` σ — and fits the solid's *surface* to them
    (eq. 6.3 with ``surface`` projection: the distance term is unbiased for noise symmetric
    about the wall, and ``β·volume`` keeps the length at the data's extent), ``iterations``
    times with the band re-selected around the new wall.

    Returns
    -------
    x : (D,)
        Polished coordinates.
    nfev : int
        Evaluations used.
    """
    cls = get_model_class(spec.name)
    sig = data.noise_pos
    nfev = 0
    for _ in range(iterations):
        arrays = spec.decode(x[None], data)
        origin, u = spec._axis(x[None], data)
        p_in = cls._kernel(data.p, data.R, **arrays, mode="inside")[0][0]  # type: ignore[attr-defined]
        p_s = cls._kernel(data.p, data.R, **arrays, mode="surface")[0][0]  # type: ignore[attr-defined]
        outside = np.linalg.norm(p_in - data.p, axis=-1) > 1e-12
        dist = np.linalg.norm(p_s - data.p, axis=-1)
        signed = np.where(outside, dist, -dist)
        _, r_wall, _ = K.axial_decompose(p_s, origin[0, 0], u[0, 0])
        band = np.flatnonzero((signed > -WALL_BAND * sig) & (r_wall > WALL_MIN_RADIUS * sig))
        if len(band) < 10:
            break
        sub = replace(data, idx=band)
        res = minimize_lockstep(
            lambda X, sub=sub: population_cost(spec, X, sub, alpha, beta, "surface"),
            x[None],
            0.5,
            stds=stds[None],
            rngs=[rng],
            maxfevals=maxfevals,
            tolfun=1e-8,
            tolx=1e-5,
        )
        nfev += int(res.nfev[0])
        x = res.x[0]
    return x, nfev


def build_model(name: str, params: dict[str, Any], projection: str = "inside") -> ConstraintModel:
    """Instantiate a fitted model from :class:`RestartResult` parameters."""
    cls = get_model_class(name)
    kw = dict(params)
    if cls.kind == "volume":
        kw["projection"] = projection
    return cls(**kw)


def best_of(
    name: str,
    data: FitData,
    results: list[RestartResult],
    best: RestartResult,
    *,
    alpha: float = ALPHA,
    beta: float = BETA,
    projection: str = "inside",
    seconds: float = 0.0,
) -> ModelFit:
    """The :class:`ModelFit` of the polished best restart, scored on all poses."""
    model = build_model(name, best.params, projection)
    H = se3.make_pose(data.R, data.p)
    cost = model_cost(model, H, alpha, beta)
    return ModelFit(
        model=model,
        cost=cost,
        restart_costs=tuple(r.cost for r in sorted(results, key=lambda r: r.restart)),
        best_restart=best.restart,
        nfev=sum(r.nfev for r in results) + best.nfev,
        seconds=seconds,
    )


def check_options(restarts: int, alpha: float, beta: float, projection: str) -> None:
    if int(restarts) < 1:
        raise ArgumentError(f"restarts must be >= 1, got {restarts}")
    if not np.isfinite(alpha) or alpha < 0:
        raise ArgumentError(f"alpha must be finite and >= 0, got {alpha}")
    if not np.isfinite(beta) or beta < 0:
        raise ArgumentError(f"beta must be finite and >= 0, got {beta}")
    check_projection(projection, "fit")


def fit_model(
    name: str,
    poses: npt.ArrayLike,
    *,
    restarts: int = RESTARTS,
    alpha: float = ALPHA,
    beta: float = BETA,
    random_state: int | None = None,
    has_orientation: bool = True,
    projection: str = "inside",
    max_poses: int | None = None,
    maxfevals: int | None = None,
    search_poses: int | None = SEARCH_POSES,
) -> ModelFit:
    """Fit model ``name`` to poses ``(N, 4, 4)``: best of ``restarts`` CMA-ES runs (§6.3.3).

    Parameters
    ----------
    name : str
        A fittable model (``Plane``, ``Planar``, ``Line``, ``Prismatic``, ``ArcCircle``,
        ``AxialRotation``, ``Cone``, ``CurvedFunnel``, ``Cylinder``).
    poses : array_like, shape (N, 4, 4)
        The segment's poses (concatenated over demonstrations), object frame.
    restarts : int
        M of §6.3.3 (default 20): restart 0 from the closed-form estimate, the others from
        random minimal point sets.
    alpha : float
        Metres per radian in Dist (eq. 6.1); default 0.2.
    beta : float
        Volume weight of eq. 6.3 (m⁻²); default 0.4.
    random_state : int, optional
        Seed; the same seed gives the same fit.
    has_orientation : bool
        False for position-only data: orientation-dependent models raise :class:`FitError`.
    projection : str
        Projection of volume models during fitting (default ``inside``).
    max_poses : int, optional
        The polish evaluates at most this many evenly spaced poses (default: all); the
        reported cost always uses all of them.
    maxfevals : int, optional
        Evaluation budget per restart (default ``60·D + 150``; the polish gets half).
    search_poses : int, optional
        The restarts are scored on an even subsample of this many poses (default 200; None:
        all).

    Raises
    ------
    DataError
        Non-finite poses or a wrong shape.
    FitError
        Too few poses, degenerate data (all identical; collinear for a plane), or an
        orientation-dependent model on position-only data.
    ModelError
        Unknown model name (the message lists the valid ones).
    """
    check_options(restarts, alpha, beta, projection)
    data = FitData.from_poses(poses, has_orientation, max_poses)
    check_fittable(name, data)
    cname = get_model_class(name).name
    t0 = time.perf_counter()
    seeds = [restart_seed(random_state, cname, k) for k in range(int(restarts))]
    results, best = fit_restarts(
        cname,
        data,
        seeds,
        alpha=alpha,
        beta=beta,
        projection=projection,
        maxfevals=maxfevals,
        search_poses=search_poses,
    )
    return best_of(
        cname,
        data,
        results,
        best,
        alpha=alpha,
        beta=beta,
        projection=projection,
        seconds=time.perf_counter() - t0,
    )
