"""Benchmarks of the KMP (thesis Fig. 7.11).

1. Fig. 7.11: null-space action (eq. 7.3/7.8, P actions) vs via-point adaptation (§7.2.2,
   refit on the extended reference) for N ∈ {50, 100, 200, 400}, P ∈ {1, 5, 9}; each produces
   the adapted mean at the N reference inputs; the via-points are set to the values the
   null-space action gives (same result). Goal at N = 200, P = 1: null space ≥ 10× faster.
2. Our fit + predict (mean and covariance) of 1000 points vs the straightforward dense
   implementation with explicit inverses that published KMP code uses (its structure: blocks
   assembled one kernel call at a time, ``inv``, one query at a time), and vs a faster dense
   variant (whole-array ``kron`` + ``inv``, one query at a time), N ∈ {100, 200, 400}.
   Goal ≥ 10× faster, same numbers to 1e-8.
3. Latency of one runtime step: generalized-cylinder projection + λ_IM for one pose (< 1 ms),
   and one adaptation update at N = 100, P = 9 (< 10 ms): ``Adaptation.step`` plus the
   cylinder's ``update``.

Run: python benchmarks/bench_kmp.py [--repeats R] [--quick]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from sctlearn.kmp import KMP, Adaptation, pattern_actions
from sctlearn.kmp.cylinder import GeneralizedCylinder

PATTERN_OF_P = {1: "single", 5: None, 9: "smooth"}


def reference(n: int, rng: np.random.Generator):
    s = np.linspace(0, 1, n)
    mu = np.column_stack([0.3 * s, 0.1 * np.sin(3 * s), 0.05 * s**2])
    a = rng.normal(size=(n, 3, 3)) * 0.01
    sigma = np.einsum("nij,nkj->nik", a, a) + 1e-5 * np.eye(3)
    return s, mu, sigma


def actions(p: int, xi: np.ndarray):
    if p == 5:  # a P = 5 pattern: ±0.03, ±0.06 scaled 0.7, 0.4
        s = 0.5 + np.array([0.0, -0.03, 0.03, -0.06, 0.06])
        w = np.array([1.0, 0.7, 0.7, 0.4, 0.4])
        return s, w[:, None] * xi[None]
    return pattern_actions(0.5, xi, PATTERN_OF_P[p])


def best_of(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` runs (s)."""
    fn()  # warm-up
    t = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return float(np.median(t))


# ---------------------------------------------------------------- dense baseline
def kern(a, b, ell=0.2, h=1.0):
    r = np.sqrt(5) * np.abs(np.asarray(a)[:, None] - np.asarray(b)[None, :]) / ell
    return h**2 * (1 + r + r**2 / 3) * np.exp(-r)


def dense_fit_predict(s, mu, sigma, q, l1=0.25, l2=0.25, alpha=0.75):
    """Dense with explicit inverses and one query point at a time (whole-array kron)."""
    n, d = mu.shape
    K = np.kron(kern(s, s), np.eye(d))
    S = np.zeros((n * d, n * d))
    for i in range(n):
        S[i * d : (i + 1) * d, i * d : (i + 1) * d] = sigma[i]
    inv1 = np.linalg.inv(K + l1 * S)
    inv2 = np.linalg.inv(K + l2 * S)
    y = mu.reshape(-1)
    mean = np.empty((len(q), d))
    cov = np.empty((len(q), d, d))
    for m, x in enumerate(q):
        ks = np.kron(kern([x], s), np.eye(d))
        mean[m] = ks @ inv1 @ y
        cov[m] = alpha * (kern([x], [x])[0, 0] * np.eye(d) - ks @ inv2 @ ks.T)
    return mean, cov


def block(a: float, b: float, d: int) -> np.ndarray:
    """One D x D kernel block k(a, b) I (a scalar kernel call per block)."""
    r = np.sqrt(5) * abs(a - b) / 0.2
    return (1 + r + r * r / 3) * np.exp(-r) * np.eye(d)


def published_fit_predict(s, mu, sigma, q, l1=0.25, l2=0.25, alpha=0.75):
    """The structure of the published KMP code (Huang's robInfLib: kmp_estimateMatrix_mean,
    kmp_pred_mean): K + λΣ assembled block by block over N², inverted with ``inv``; per query,
    k* assembled block by block over the N reference points."""
    n, d = mu.shape
    kc1 = np.zeros((n * d, n * d))
    kc2 = np.zeros((n * d, n * d))
    for i in range(n):
        for j in range(n):
            b = block(s[i], s[j], d)
            kc1[i * d : (i + 1) * d, j * d : (j + 1) * d] = b
            kc2[i * d : (i + 1) * d, j * d : (j + 1) * d] = b
        kc1[i * d : (i + 1) * d, i * d : (i + 1) * d] += l1 * sigma[i]
        kc2[i * d : (i + 1) * d, i * d : (i + 1) * d] += l2 * sigma[i]
    inv1, inv2 = np.linalg.inv(kc1), np.linalg.inv(kc2)
    y = mu.reshape(-1)
    mean = np.empty((len(q), d))
    cov = np.empty((len(q), d, d))
    for m, x in enumerate(q):
        k = np.zeros((d, n * d))
        for i in range(n):
            k[:, i * d : (i + 1) * d] = block(x, s[i], d)
        mean[m] = k @ inv1 @ y
        cov[m] = alpha * (block(x, x, d) - k @ inv2 @ k.T)
    return mean, cov


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--quick", action="store_true", help="fewer sizes and repeats")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    reps = 5 if args.quick else args.repeats
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.2f}, numpy {np.__version__}"
    )

    print("\n## Fig. 7.11: null-space action vs via-points (median ms)")
    print("| N | P | null space | via-points | ratio |")
    print("|---:|---:|---:|---:|---:|")
    xi = np.array([0.0, 0.0, 2e3])
    for n in (50, 100, 200) if args.quick else (50, 100, 200, 400):
        s, mu, sigma = reference(n, rng)
        base = KMP().fit_reference(s, mu, sigma)
        for p in (1, 5, 9):
            sh, xh = actions(p, xi)

            def ns(base=base, sh=sh, xh=xh, s=s):
                return base.copy().add_actions(sh, xh).predict_mean(s)

            target = ns()
            tgt = base.copy().add_actions(sh, xh).predict_mean(sh)

            def vp(base=base, sh=sh, tgt=tgt, s=s):
                return base.with_via_points(sh, tgt).predict_mean(s)

            t_ns = best_of(ns, reps)
            t_vp = best_of(vp, max(3, reps // 3))
            err = np.abs(vp()[:, 2] - target[:, 2]).max()
            print(
                f"| {n} | {p} | {1e3 * t_ns:.2f} | {1e3 * t_vp:.1f} | {t_vp / t_ns:.0f}x |"
                f"  <!-- via-point result differs by {1e3 * err:.2f} mm -->"
            )

    print("\n## fit + predict (mean and covariance) of 1000 points (median s)")
    print(
        "| N | ours | dense kron + inv | ratio | published structure | ratio | max |Δmean| "
        "| max |Δcov| |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    q = np.linspace(0, 1, 1000)
    for n in (100, 200) if args.quick else (100, 200, 400):
        s, mu, sigma = reference(n, rng)

        def ours(s=s, mu=mu, sigma=sigma):
            return KMP().fit_reference(s, mu, sigma).predict(q)

        t_o = best_of(ours, max(3, reps // 5))
        t_d = best_of(lambda s=s, mu=mu, sigma=sigma: dense_fit_predict(s, mu, sigma, q), 2)
        t_p = best_of(lambda s=s, mu=mu, sigma=sigma: published_fit_predict(s, mu, sigma, q), 1)
        (m1, c1), (m2, c2) = ours(), published_fit_predict(s, mu, sigma, q)
        m3, c3 = dense_fit_predict(s, mu, sigma, q)
        dm = max(np.abs(m1 - m2).max(), np.abs(m1 - m3).max())
        dc = max(np.abs(c1 - c2).max(), np.abs(c1 - c3).max())
        print(
            f"| {n} | {t_o:.3f} | {t_d:.2f} | {t_d / t_o:.0f}x | {t_p:.2f} | {t_p / t_o:.0f}x "
            f"| {dm:.1e} | {dc:.1e} |"
        )

    print("\n## latency (median ms)")
    s, mu, sigma = reference(100, rng)
    kmp = KMP().fit_reference(s, mu, sigma)
    gc = GeneralizedCylinder(kmp)
    p1 = gc.centers[80:81] + np.array([[0.0, 0.02, -0.01]])
    u1 = np.array([[0.0, 0.05, 0.0]])

    def step():
        gc.project_positions(p1)
        return gc.input_scaling(p1, u1)

    t_step = best_of(step, 20 * reps)
    ad = Adaptation(kmp, s_hat=0.5, pattern="smooth")
    n_hat = np.cross(ad.tangent(0.5), [0.0, 0.0, 1.0])
    u = 0.05 * n_hat / np.linalg.norm(n_hat)

    def update():
        ad.step(u, 1 / 30)
        return gc.update(ad.model)

    t_add = best_of(lambda: kmp.copy().add_actions(*pattern_actions(0.5, xi, "smooth")), reps)
    t_upd = best_of(update, reps)
    print(f"- GC projection + λ_IM, one pose: {1e3 * t_step:.3f} ms (goal < 1 ms)")
    print(f"- add_actions, N=100, P=9: {1e3 * t_add:.2f} ms")
    print(
        f"- Adaptation.step + cylinder update (201 samples), N=100, P=9: "
        f"{1e3 * t_upd:.2f} ms (goal < 10 ms)"
    )
    print(f"# load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
