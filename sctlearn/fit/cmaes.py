"""A quiet, seeded adapter around pycma's ask/tell interface.

The objective receives the whole population at once (``(P, D)`` → ``(P,)``), so the caller
vectorises the cost over candidates and poses in one call. pycma is configured to print
nothing and write no ``outcmaes/`` files; its samples come from a local
:class:`numpy.random.Generator` (the global NumPy RNG is never seeded or used).
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import cma
import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

__all__ = ["CMAResult", "LockstepResult", "minimize", "minimize_lockstep"]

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


# ------------------------------------------------------------------ lockstep restarts
@dataclass(frozen=True)
class LockstepResult:
    """Outcome of M CMA-ES runs advanced in lockstep by :func:`minimize_lockstep`.

    Attributes
    ----------
    x : ndarray, shape (M, D)
        Best candidate of every run (caller's coordinates).
    fun : ndarray, shape (M,)
        Their objective values.
    nfev : ndarray of int, shape (M,)
        Evaluations per run.
    niter : ndarray of int, shape (M,)
        Generations per run.
    stop : tuple of str
        Why each run stopped: ``tolfun``, ``tolx``, ``maxfevals``, ``condition`` or
        ``duplicate`` (converged to an optimum another run had already found).
    """

    x: NDArray[np.float64]
    fun: NDArray[np.float64]
    nfev: NDArray[np.int64]
    niter: NDArray[np.int64]
    stop: tuple[str, ...]


def minimize_lockstep(
    fun: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    x0: npt.ArrayLike,
    sigma0: npt.ArrayLike,
    *,
    stds: npt.ArrayLike | None = None,
    rngs: Sequence[np.random.Generator],
    popsize: int | None = None,
    maxfevals: int = 2000,
    tolfun: float = 1e-7,
    tolx: float = 1e-7,
    same: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.bool_]] | None = None,
    check_every: int = 5,
    dup_step: float = 0.05,
) -> LockstepResult:
    """Minimise ``fun`` from M starts at once: every generation, the populations of all
    running restarts are scored in **one** call of ``fun``.

    The update of each run is the standard (μ/μ_w, λ)-CMA-ES with rank-one and rank-μ
    covariance updates and cumulative step-size adaptation, default constants as in Hansen,
    *The CMA Evolution Strategy: A Tutorial* (2016), eqs. 44–58 — the algorithm pycma
    implements (:func:`minimize` is the single-run reference). Arrays carry a leading restart
    axis; runs that stopped are frozen and no longer evaluated.

    Parameters
    ----------
    fun : callable
        ``fun(X)`` with ``X`` ``(P, D)`` returns ``(P,)``; non-finite values rank last.
    x0 : array_like, shape (M, D)
        Start of every run.
    sigma0 : float or array_like, shape (M,)
        Initial step sizes in units of ``stds``.
    stds : array_like, shape (M, D) or (D,), optional
        Per-coordinate scales; run m searches ``z`` with ``x = x0[m] + stds[m]·z``.
    rngs : sequence of Generator, length M
        One local generator per run (its samples do not depend on the other runs).
    popsize : int, optional
        λ (default ``4 + ⌊3 ln D⌋``).
    maxfevals : int
        Budget per run.
    tolfun, tolx : float
        Stop a run when its best values over the last ``10 + ⌈30 D / λ⌉`` generations and
        the current population span less than ``tolfun``, or when every ``σ·√C_ii`` and
        ``σ·|p_c|`` is below ``tolx`` (both as in pycma).
    same : callable, optional
        ``same(xa, xb)`` with ``(K, D)`` arrays → ``(K,)`` bools: whether two candidates are
        the same optimum. Every ``check_every`` generations, each running restart whose step
        ``σ·max √C_ii`` is below ``dup_step`` (units of ``stds``) is compared, at its mean,
        with the optima of better runs (stopped runs at their best, converging runs at their
        mean); on a match it stops as ``duplicate``.

    Returns
    -------
    LockstepResult
    """
    X0 = np.atleast_2d(np.asarray(x0, dtype=np.float64))
    M, D = X0.shape
    if len(rngs) != M:
        raise ValueError(f"rngs: expected {M} generators, got {len(rngs)}")
    scale_full = np.ones((M, D)) if stds is None else np.broadcast_to(stds, (M, D)).astype(float)
    # coordinates with a zero step in every run are anchors: fixed, not searched
    free = np.any(scale_full != 0, axis=0)
    Dfull, D = D, int(free.sum())
    scale = scale_full[:, free]
    sigma = np.broadcast_to(np.asarray(sigma0, dtype=np.float64), (M,)).copy()
    lam = int(popsize) if popsize else 4 + int(3 * np.log(D))
    mu = lam // 2
    w = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
    w /= w.sum()
    mueff = 1.0 / np.sum(w**2)
    cs = (mueff + 2) / (D + mueff + 5)
    ds = 1 + 2 * max(0.0, np.sqrt((mueff - 1) / (D + 1)) - 1) + cs
    cc = (4 + mueff / D) / (D + 4 + 2 * mueff / D)
    c1 = 2 / ((D + 1.3) ** 2 + mueff)
    cmu = min(1 - c1, 2 * (mueff - 2 + 1 / mueff) / ((D + 2) ** 2 + mueff))
    chi = np.sqrt(D) * (1 - 1 / (4 * D) + 1 / (21 * D * D))
    hist_len = 10 + int(np.ceil(30 * D / lam))

    mean = np.zeros((M, D))
    C = np.broadcast_to(np.eye(D), (M, D, D)).copy()
    ps = np.zeros((M, D))
    pc = np.zeros((M, D))
    best_z = np.zeros((M, D))
    best_f = np.full(M, np.inf)
    nfev = np.zeros(M, dtype=np.int64)
    niter = np.zeros(M, dtype=np.int64)
    hist = np.full((M, hist_len), np.inf)
    stop = [""] * M
    active = np.ones(M, dtype=bool)

    def full(Z: NDArray[np.float64], rows: NDArray[np.intp]) -> NDArray[np.float64]:
        Xr = np.repeat(X0[rows, None], Z.shape[1], axis=1)
        Xr[..., free] += Z * scale[rows, None]
        return Xr

    def evaluate(Z: NDArray[np.float64], rows: NDArray[np.intp]) -> NDArray[np.float64]:
        k, p = Z.shape[:2]
        Xr = full(Z, rows)
        vals = np.asarray(fun(Xr.reshape(k * p, Dfull)), dtype=np.float64).reshape(k, p)
        return np.where(np.isfinite(vals), vals, np.inf)

    rows = np.arange(M)
    f0 = evaluate(np.zeros((M, 1, D)), rows)[:, 0]
    best_f[:] = f0
    nfev += 1
    gen = 0
    while np.any(active):
        gen += 1
        rows = np.flatnonzero(active)
        Cr = 0.5 * (C[rows] + np.swapaxes(C[rows], 1, 2))
        evals, B = np.linalg.eigh(Cr)
        evals = np.maximum(evals, 1e-30)
        sd = np.sqrt(evals)
        Zs = np.stack([rngs[r].standard_normal((lam, D)) for r in rows])  # (K, λ, D)
        Y = np.einsum("kij,klj->kli", B * sd[:, None, :], Zs)  # B·D·z
        Z = mean[rows, None] + sigma[rows, None, None] * Y
        vals = evaluate(Z, rows)
        nfev[rows] += lam
        niter[rows] += 1
        order = np.argsort(vals, axis=1, kind="stable")
        i_best = order[:, 0]
        f_gen = vals[np.arange(len(rows)), i_best]
        better = f_gen < best_f[rows]
        best_f[rows[better]] = f_gen[better]
        best_z[rows[better]] = Z[np.arange(len(rows)), i_best][better]
        Ysel = np.take_along_axis(Y, order[:, :mu, None], axis=1)  # (K, μ, D)
        yw = np.einsum("m,kmd->kd", w, Ysel)
        mean[rows] += sigma[rows, None] * yw
        invsqrt = np.einsum("kij,kj,klj->kil", B, 1.0 / sd, B)
        ps_r = (1 - cs) * ps[rows] + np.sqrt(cs * (2 - cs) * mueff) * np.einsum(
            "kij,kj->ki", invsqrt, yw
        )
        ps[rows] = ps_r
        nps = np.linalg.norm(ps_r, axis=1)
        hsig = nps / np.sqrt(1 - (1 - cs) ** (2 * niter[rows])) < (1.4 + 2 / (D + 1)) * chi
        pc_r = (1 - cc) * pc[rows] + (hsig * np.sqrt(cc * (2 - cc) * mueff))[:, None] * yw
        pc[rows] = pc_r
        rank1 = np.einsum("ki,kj->kij", pc_r, pc_r)
        rank1 += ((1 - hsig) * cc * (2 - cc))[:, None, None] * Cr
        rankmu = np.einsum("m,kmi,kmj->kij", w, Ysel, Ysel)
        C[rows] = (1 - c1 - cmu) * Cr + c1 * rank1 + cmu * rankmu
        sigma[rows] *= np.exp(np.minimum(1.0, (cs / ds) * (nps / chi - 1)))
        hist[rows] = np.roll(hist[rows], 1, axis=1)
        hist[rows, 0] = f_gen
        # stopping, per run
        span = np.maximum(np.max(hist[rows], axis=1), vals.max(axis=1)) - np.minimum(
            np.min(hist[rows], axis=1), vals.min(axis=1)
        )
        step = sigma[rows] * np.sqrt(np.max(np.diagonal(C[rows], axis1=1, axis2=2), axis=1))
        small_pc = sigma[rows] * np.max(np.abs(pc[rows]), axis=1) < tolx
        reasons = [
            ("maxfevals", nfev[rows] + lam > maxfevals),
            ("tolx", (step < tolx) & small_pc),
            ("tolfun", (niter[rows] >= hist_len) & (span < tolfun)),
            ("condition", evals[:, -1] > 1e14 * evals[:, 0]),
        ]
        for name, hit in reasons:
            for r in rows[hit]:
                if active[r]:
                    active[r] = False
                    stop[r] = name
        if same is not None and gen % check_every == 0 and np.sum(active) > 0:
            steps = sigma * np.sqrt(np.max(np.diagonal(C, axis1=1, axis2=2), axis=1))
            cand = np.flatnonzero(active & (steps < dup_step))
            found = np.flatnonzero(~active & (np.array(stop) != "duplicate"))
            if cand.size and cand.size + found.size > 1:
                # the optima found so far: stopped runs at their best, converging runs at
                # their mean; best first, a run stops if an earlier (better) one matches it
                pts = np.concatenate(
                    [full(best_z[found, None], found)[:, 0], full(mean[cand, None], cand)[:, 0]]
                )
                who = np.concatenate([found, cand])
                fv = best_f[who]
                order = np.argsort(fv, kind="stable")
                kept: list[int] = []
                for i in order:
                    r = who[i]
                    if kept and active[r]:
                        hit = same(np.repeat(pts[i : i + 1], len(kept), axis=0), pts[kept])
                        if np.any(hit):
                            active[r] = False
                            stop[r] = "duplicate"
                            continue
                    kept.append(int(i))
    x = full(best_z[:, None], np.arange(M))[:, 0]
    return LockstepResult(x=x, fun=best_f, nfev=nfev, niter=niter, stop=tuple(stop))
