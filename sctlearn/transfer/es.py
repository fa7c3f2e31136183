"""The evolution strategy of thesis Algorithm 3 (§6.3.5): the command closest to a displacement.

For one demonstrated displacement ``H(n) → H(n+1)`` and a state ``q``, find the user command
``u (3,)`` whose SCT step from ``H(n)`` lands closest to ``H(n+1)`` (Dist, eq. 6.1). The search
starts from the previous displacement's best command ``u*`` (warm start), samples a generation
``u + σ·N(0, I)`` (σ = 0.2 at the start), keeps only the best command found, and adapts σ by
the success-ratio rule: the fraction of candidates better than the best so far below 0.2 →
``σ ← σ·(1 − 0.6)``, else ``σ ← σ·(1 + 0.6)``. Every generation is scored in one batched
look-ahead (:meth:`StateProbe.step`); with ``batched=False`` one runtime preview per candidate
(the reference implementation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import ArgumentError

__all__ = ["ESConfig", "ESResult", "closest_command"]

#: Initial step size σ (Algorithm 3, line 1).
SIGMA0 = 0.2
#: Success-ratio threshold (Algorithm 3, line 8).
SUCCESS_RATIO = 0.2
#: σ adaptation factor (Algorithm 3, lines 9 and 11).
FACTOR = 0.6


@dataclass(frozen=True)
class ESConfig:
    """Settings of the evolution strategy.

    Attributes
    ----------
    popsize : int
        Candidates per generation.
    max_generations : int
        Budget per displacement.
    sigma_min : float
        Converged when σ falls below this (commands are unit-less in [-1, 1]; 0.01 of a full
        command is 16 µm of displacement at 0.08 m/s and 50 Hz).
    tol : float
        Converged when the best cost (Dist, m + α·rad) is below this.
    stall_tol : float
        Converged when a generation after the first improves the best cost by less than this
        (Dist; 1 µm, a thousandth of the demos' 1 mm sensor noise). Algorithm 3 leaves
        ``not_converged`` open; 0 disables the rule.
    alpha : float
        α of Dist (eq. 6.1), m/rad.
    """

    popsize: int = 64
    max_generations: int = 12
    sigma_min: float = 1e-2
    tol: float = 1e-5
    stall_tol: float = 1e-6
    alpha: float = se3.ALPHA

    def __post_init__(self) -> None:
        if int(self.popsize) < 2:
            raise ArgumentError(f"ES popsize must be >= 2, got {self.popsize}")
        if int(self.max_generations) < 1:
            raise ArgumentError(f"ES max_generations must be >= 1, got {self.max_generations}")


@dataclass(frozen=True)
class ESResult:
    """Best command and where it leads.

    Attributes
    ----------
    u : ndarray (3,)
        ``u*``, in [-1, 1].
    pose : ndarray (4, 4)
        ``Hclosest_constrained_pose_n = step_q(u*, H(n))``.
    cost : float
        ``Dist(pose, H(n+1))``.
    generations, evaluations : int
    """

    u: NDArray[np.float64]
    pose: NDArray[np.float64]
    cost: float
    generations: int
    evaluations: int


def closest_command(
    probe,
    H_n: npt.ArrayLike,
    H_next: npt.ArrayLike,
    u_star: npt.ArrayLike,
    dt: float,
    rng: np.random.Generator,
    config: ESConfig = ESConfig(),
    batched: bool = True,
) -> ESResult:
    """Algorithm 3 for one displacement.

    Parameters
    ----------
    probe : StateProbe
        The state ``q`` (its :meth:`~StateProbe.step` is ``step_q``).
    H_n, H_next : array_like (4, 4)
        Consecutive demonstrated poses, object frame.
    u_star : array_like (3,)
        Best command of the previous displacement (zeros for the first).
    dt : float
        Time between the two poses, s (the look-ahead's cycle time).
    rng : numpy.random.Generator
        Seeded generator (the only randomness).
    config : ESConfig
    batched : bool
        Score a generation in one batched look-ahead (default) or one preview per candidate.
    """
    H_n = np.asarray(H_n, dtype=np.float64)
    H_next = np.asarray(H_next, dtype=np.float64)
    u = np.clip(np.asarray(u_star, dtype=np.float64), -1.0, 1.0)
    lam = int(config.popsize)
    sigma = SIGMA0
    # generation 0 also scores the warm start itself (one batched call)
    cand = np.vstack([u, np.clip(u + sigma * rng.standard_normal((lam - 1, 3)), -1.0, 1.0)])
    poses = probe.step(cand, H_n, dt, batched=batched)
    costs = se3.dist(poses, H_next[None], alpha=config.alpha)
    evals = lam
    best_i = int(np.argmin(costs))
    best_cost = float(costs[best_i])
    u, best_pose = cand[best_i].copy(), poses[best_i]
    ratio = float(np.mean(costs[1:] < costs[0]))
    sigma *= (1.0 - FACTOR) if ratio < SUCCESS_RATIO else (1.0 + FACTOR)
    gen = 1
    while gen < config.max_generations and sigma >= config.sigma_min and best_cost > config.tol:
        cand = np.clip(u + sigma * rng.standard_normal((lam, 3)), -1.0, 1.0)
        poses = probe.step(cand, H_n, dt, batched=batched)
        costs = se3.dist(poses, H_next[None], alpha=config.alpha)
        evals += lam
        gen += 1
        ratio = float(np.mean(costs < best_cost))
        i = int(np.argmin(costs))
        gain = best_cost - float(costs[i])
        if costs[i] < best_cost:
            best_cost = float(costs[i])
            u, best_pose = cand[i].copy(), poses[i]
        sigma *= (1.0 - FACTOR) if ratio < SUCCESS_RATIO else (1.0 + FACTOR)
        sigma = min(sigma, 1.0)
        if gain < config.stall_tol:
            break
    return ESResult(u, np.array(best_pose), best_cost, gen, evals)
