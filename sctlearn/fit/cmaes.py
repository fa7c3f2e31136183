"""A quiet, seeded adapter around pycma's ask/tell interface.

The objective receives the whole population at once (``(P, D)`` → ``(P,)``), so the caller
vectorises the cost over candidates and poses in one call. pycma is configured to print
nothing and write no ``outcmaes/`` files; its samples come from a local
:class:`numpy.random.Generator` (the global NumPy RNG is never seeded or used).
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import cma
import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

__all__ = ["CMAResult", "minimize"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CMAResult:
    """Outcome of one CMA-ES run.

    Attributes
    ----------
    x : ndarray, shape (D,)
        Best candidate found (in the caller's coordinates).
    fun : float
        Its objective value.
    nfev : int
        Objective evaluations (candidates, not calls).
    niter : int
        Generations.
    stop : str
        pycma's stop reason(s), comma separated.
    """

    x: NDArray[np.float64]
    fun: float
    nfev: int
    niter: int
    stop: str


def minimize(
    fun: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    x0: npt.ArrayLike,
    sigma0: float = 0.3,
    *,
    stds: npt.ArrayLike | None = None,
    random_state: int | np.random.Generator | None = None,
    popsize: int | None = None,
    maxfevals: int = 2000,
    tolfun: float = 1e-7,
    tolx: float = 1e-7,
) -> CMAResult:
    """Minimise ``fun`` with CMA-ES from ``x0``.

    Parameters
    ----------
    fun : callable
        ``fun(X)`` with ``X`` of shape ``(P, D)`` returns ``(P,)`` objective values; non-finite
        values are treated as +inf.
    x0 : array_like, shape (D,)
        Start point.
    sigma0 : float
        Initial step size in units of ``stds``.
    stds : array_like, shape (D,), optional
        Per-coordinate scale; the search runs on ``z`` with ``x = x0 + stds·z`` so coordinates
        of different units (metres, unit vectors, radians) get sensible steps. Default 1.
    random_state : int or Generator, optional
        Seed of the local generator feeding pycma's samples.
    popsize : int, optional
        Population size (pycma's default ``4 + 3 ln D`` if None).
    maxfevals : int
        Budget of candidate evaluations.
    tolfun, tolx : float
        pycma stopping tolerances (on the objective and on the step size in ``z``).

    Returns
    -------
    CMAResult
    """
    x0_arr = np.asarray(x0, dtype=np.float64).reshape(-1)
    dim = x0_arr.size
    scale = np.ones(dim) if stds is None else np.asarray(stds, dtype=np.float64).reshape(-1)
    rng = (
        random_state
        if isinstance(random_state, np.random.Generator)
        else np.random.default_rng(random_state)
    )

    def randn(*shape: int) -> NDArray[np.float64]:
        return rng.standard_normal(shape)

    opts: dict[str, object] = {
        "verbose": -9,
        "verb_disp": 0,
        "verb_log": 0,
        "verb_filenameprefix": "",
        "seed": np.nan,  # never touch the global RNG: samples come from `randn` below
        "randn": randn,
        "maxfevals": int(maxfevals),
        "tolfun": float(tolfun),
        "tolx": float(tolx),
        "CMA_diagonal": False,
    }
    if popsize is not None:
        opts["popsize"] = int(popsize)

    def f_batch(Z: NDArray[np.float64]) -> NDArray[np.float64]:
        vals = np.asarray(fun(x0_arr + Z * scale), dtype=np.float64).reshape(-1)
        return np.where(np.isfinite(vals), vals, np.inf)

    best_x = x0_arr.copy()
    best_f = float(f_batch(np.zeros((1, dim)))[0])
    nfev = 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        es = cma.CMAEvolutionStrategy(np.zeros(dim), float(sigma0), opts)
        while not es.stop():
            Z = np.asarray(es.ask())
            vals = f_batch(Z)
            nfev += len(vals)
            i = int(np.argmin(vals))
            if vals[i] < best_f:
                best_f, best_x = float(vals[i]), x0_arr + Z[i] * scale
            # pycma cannot rank inf; give failed candidates a large finite value
            finite = np.isfinite(vals)
            worst = np.max(vals[finite]) if np.any(finite) else 1.0
            es.tell(list(Z), list(np.where(finite, vals, worst * 10 + 1e6)))
        stop = ",".join(sorted(str(k) for k in es.stop()))
        niter = int(es.countiter)
    log.debug("cma: f=%.6g after %d evaluations (%s)", best_f, nfev, stop)
    return CMAResult(x=best_x, fun=best_f, nfev=nfev, niter=niter, stop=stop)
