"""Fitting one constraint model to one segment: costs 6.2 / 6.3 and the best of M CMA-ES runs.

The cost of a surface model is eq. 6.2, the mean Dist (eq. 6.1) between each recorded pose
and its projection; a volume adds ``β·volume`` (eq. 6.3). Both are evaluated for a whole
CMA-ES population in one call of the model's broadcasting kernel (``(P, N)`` distances).
"""

from __future__ import annotations

import logging
import time
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.constraints import ConstraintModel, get_model_class
from sctlearn.constraints.base import check_projection
from sctlearn.errors import ArgumentError, FitError
from sctlearn.fit.cmaes import minimize
from sctlearn.fit.specs import FitData, ModelSpec, check_spread, get_spec

__all__ = [
    "ALPHA",
    "BETA",
    "RESTARTS",
    "ModelFit",
    "RestartResult",
    "fit_model",
    "fit_restart",
    "model_cost",
    "population_cost",
    "restart_seed",
    "check_fittable",
]

log = logging.getLogger(__name__)

#: Defaults of §6.4.1.
ALPHA = 0.2
BETA = 0.4
RESTARTS = 20


@dataclass(frozen=True)
class RestartResult:
    """One CMA-ES run: its cost on the optimised poses and the model parameters found."""

    restart: int
    cost: float
    params: dict[str, Any]
    nfev: int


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
    return 60 * dim + 150


def fit_restart(
    name: str,
    data: FitData,
    restart: int,
    seed: np.random.SeedSequence | int | None,
    *,
    alpha: float = ALPHA,
    beta: float = BETA,
    projection: str = "inside",
    maxfevals: int | None = None,
) -> RestartResult:
    """One CMA-ES run of model ``name`` from the start of restart ``restart`` (0: closed form)."""
    spec = get_spec(name)
    rng = np.random.default_rng(seed)
    x0, stds = spec.start(data, rng, restart)
    sigma0 = 1.0 if restart == 0 else 2.0

    def f(X: NDArray[np.float64]) -> NDArray[np.float64]:
        return population_cost(spec, X, data, alpha, beta, projection)

    res = minimize(
        f,
        x0,
        sigma0,
        stds=stds,
        random_state=rng,
        maxfevals=maxfevals or _budget(spec.dim),
        tolfun=1e-6,
        tolx=1e-4,
    )
    kw = spec.finalize(spec.kwargs(res.x, data), data)
    return RestartResult(restart=restart, cost=res.fun, params=kw, nfev=res.nfev)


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
    *,
    alpha: float = ALPHA,
    beta: float = BETA,
    projection: str = "inside",
    seconds: float = 0.0,
) -> ModelFit:
    """Select the best restart and score it on all poses of the segment."""
    best = min(results, key=lambda r: r.cost)
    model = build_model(name, best.params, projection)
    H = se3.make_pose(data.R, data.p)
    cost = model_cost(model, H, alpha, beta)
    return ModelFit(
        model=model,
        cost=cost,
        restart_costs=tuple(r.cost for r in sorted(results, key=lambda r: r.restart)),
        best_restart=best.restart,
        nfev=sum(r.nfev for r in results),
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
    max_poses: int = 500,
    maxfevals: int | None = None,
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
    max_poses : int
        The optimiser evaluates at most this many evenly spaced poses; the reported cost uses
        all of them.
    maxfevals : int, optional
        Evaluation budget per restart (default ``150·D + 300``).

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
    results = [
        fit_restart(
            cname,
            data,
            k,
            restart_seed(random_state, cname, k),
            alpha=alpha,
            beta=beta,
            projection=projection,
            maxfevals=maxfevals,
        )
        for k in range(int(restarts))
    ]
    return best_of(
        cname,
        data,
        results,
        alpha=alpha,
        beta=beta,
        projection=projection,
        seconds=time.perf_counter() - t0,
    )
