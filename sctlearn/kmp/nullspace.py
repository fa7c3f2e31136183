"""Null-space adaptation of a KMP from user commands (thesis §7.2.3, §7.3.2–7.3.5).

With ``Ψ = (K + λ1 Σ)⁻¹`` factorised once per model, a modulation ``ξ̂`` at ``ŝ`` changes
the mean to (eq. 7.3)::

    E[ξ(s*)] = k* Ψ μ + [k̂* − k* Ψ K̂] ξ̂

where ``k̂* = k(s*, ŝ) I`` and ``K̂ = [k(s_1, ŝ) I; …; k(s_N, ŝ) I]`` (ND × D). The
decorrelated form (eq. 7.6) keeps only the diagonal of the D × D projector, so an action on
one DoF moves only that DoF; several actions add up (eq. 7.7, decorrelated eq. 7.8). Both
are linear in ξ̂, so the model stores the actions as data and a precomputed correction of its
weights: one update costs D Cholesky back-substitutions (O(D·N²D²)) whatever P is.

Deformation patterns (Fig. 7.5) are data in ``patterns.json``: phase offsets and scalings of
the extra actions placed symmetrically around the centre one.
"""

from __future__ import annotations

import json
import logging
import warnings
from dataclasses import dataclass
from importlib import resources
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn.errors import DataError, DataWarning, ModelError

if TYPE_CHECKING:
    from sctlearn.kmp.kmp import KMP

__all__ = [
    "Pattern",
    "PATTERNS",
    "pattern_actions",
    "action_correction",
    "accumulate_commands",
    "split_command",
    "displacement_action",
    "Adaptation",
    "modulation_for_displacement",
    "mean_response",
    "DIRECTION_STEP",
]

log = logging.getLogger(__name__)

#: Phase step to the second point defining the directrix direction (Algorithm 4: s_{i+5 %}).
DIRECTION_STEP = 0.05


@dataclass(frozen=True)
class Pattern:
    """A deformation pattern (Fig. 7.5): extra actions at ``±offsets`` scaled by ``scalings``."""

    name: str
    offsets: tuple[float, ...]
    scalings: tuple[float, ...]
    figure: str = ""

    @property
    def size(self) -> int:
        """Number P of actions one command produces (``1 + 2·len(offsets)``)."""
        return 1 + 2 * len(self.offsets)


def _load_patterns() -> dict[str, Pattern]:
    text = resources.files("sctlearn.kmp").joinpath("patterns.json").read_text(encoding="utf-8")
    data = json.loads(text)
    out: dict[str, Pattern] = {}
    for name, p in data["patterns"].items():
        offs, sc = tuple(float(x) for x in p["offsets"]), tuple(float(x) for x in p["scalings"])
        if len(offs) != len(sc):
            raise ModelError(f"pattern {name!r}: {len(offs)} offsets for {len(sc)} scalings")
        out[name] = Pattern(name, offs, sc, str(p.get("figure", "")))
    return out


#: The deformation patterns of ``patterns.json`` by name (``single``, ``smooth``, …).
PATTERNS: dict[str, Pattern] = _load_patterns()


def _pattern(pattern: str | Pattern) -> Pattern:
    if isinstance(pattern, Pattern):
        return pattern
    if pattern not in PATTERNS:
        raise ModelError(
            f"unknown deformation pattern {pattern!r} (one of {', '.join(sorted(PATTERNS))})"
        )
    return PATTERNS[pattern]


def pattern_actions(
    s_center: float, xi: npt.ArrayLike, pattern: str | Pattern = "single"
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The P actions one modulation produces under a deformation pattern (§7.3.5, Fig. 7.5).

    Parameters
    ----------
    s_center : float
        Phase of the centre action, in [0, 1].
    xi : array_like, shape (D,)
        Modulation of the centre action.
    pattern : str or Pattern
        Name in :data:`PATTERNS` or a pattern.

    Returns
    -------
    s_hat : ndarray, shape (P,)
        Phases (those that would fall outside [0, 1] are dropped).
    xi_hat : ndarray, shape (P, D)
    """
    pat = _pattern(pattern)
    xi = np.asarray(xi, dtype=np.float64).reshape(-1)
    offs = np.asarray(pat.offsets)
    sc = np.asarray(pat.scalings)
    s = np.concatenate([[s_center], s_center - offs, s_center + offs])
    w = np.concatenate([[1.0], sc, sc])
    keep = (s >= 0.0) & (s <= 1.0)
    return s[keep], w[keep, None] * xi[None, :]


def action_correction(
    kmp: KMP, s_hat: NDArray[np.float64], xi: NDArray[np.float64], decorrelate: NDArray[np.bool_]
) -> NDArray[np.float64]:
    """Change ``Σ_i Ψ K̂_i ξ̂_i`` of the mean weights, shape (N, D) (eq. 7.3, 7.6–7.8).

    The mean after the actions is ``k* (Ψμ − C) + Σ_i k(s*, ŝ_i) ξ̂_i`` with ``C`` the sum of
    the returned corrections. Original actions (eq. 7.3/7.7) need one solve
    ``Ψ Σ_i (k̂_i ⊗ ξ̂_i)``; decorrelated ones (eq. 7.6/7.8) keep component j of
    ``Ψ Σ_i (k̂_i ⊗ e_j) ξ̂_ij`` for every j (D solves).
    """
    n, d = kmp.n_inputs_, kmp.n_dims_
    kh = kmp._k(kmp.s_, s_hat)  # (N, P)
    out = np.zeros((n, d))
    orig = ~decorrelate
    cols = []
    if np.any(orig):
        cols.append((kh[:, orig] @ xi[orig]).reshape(-1))  # Σ_i k̂_i ⊗ ξ̂_i, (N·D,)
    if np.any(decorrelate):
        w = kh[:, decorrelate] @ xi[decorrelate]  # (N, D): Σ_i k(s_n, ŝ_i) ξ̂_ij
        for j in range(d):
            r = np.zeros((n, d))
            r[:, j] = w[:, j]
            cols.append(r.reshape(-1))
    sol = kmp.solve_psi(np.column_stack(cols))
    c = 0
    if np.any(orig):
        out += sol[:, 0].reshape(n, d)
        c = 1
    if np.any(decorrelate):
        for j in range(d):
            out[:, j] += sol[:, c + j].reshape(n, d)[:, j]
    return out


def accumulate_commands(u: npt.ArrayLike, dt: float | npt.ArrayLike) -> NDArray[np.float64]:
    """Modulation as accumulated user commands ``ξ̂ = ∫ u dt`` (eq. 7.4).

    Parameters
    ----------
    u : array_like, shape (T, D)
        Commands (e.g. m/s of a 3-axis joystick mapped to translation).
    dt : float or array_like, shape (T,)
        Step duration(s), seconds.

    Returns
    -------
    ndarray, shape (D,)
        Commands with NaN/inf are dropped with a :class:`~sctlearn.errors.DataWarning`.
    """
    u = np.atleast_2d(np.asarray(u, dtype=np.float64))
    dts = np.broadcast_to(np.asarray(dt, dtype=np.float64), (u.shape[0],))
    ok = np.all(np.isfinite(u), axis=1) & np.isfinite(dts)
    if not np.all(ok):
        warnings.warn(
            f"user commands: {int((~ok).sum())} with NaN or inf ignored",
            DataWarning,
            stacklevel=2,
        )
    return (u[ok] * dts[ok, None]).sum(axis=0)


def split_command(
    u: npt.ArrayLike, tangent: npt.ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Split commands into the parts along and across the directrix (§7.3.2, §7.4.2).

    ``u∥ = (u·t) t`` and ``u⊥ = u − u∥``; ``u⊥`` is nullified where ``‖u∥‖ > ‖u⊥‖`` (the user
    mainly moves the selection ŝ along the directrix).

    Parameters
    ----------
    u : array_like, shape (…, D)
    tangent : array_like, shape (…, D)
        Directrix direction (need not be unit).

    Returns
    -------
    u_par, u_perp : ndarray, shape (…, D)
    """
    u = np.asarray(u, dtype=np.float64)
    t = np.asarray(tangent, dtype=np.float64)
    t = t / np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-300)
    par = np.sum(u * t, axis=-1, keepdims=True) * t
    perp = u - par
    along = np.linalg.norm(par, axis=-1) > np.linalg.norm(perp, axis=-1)
    perp = np.where(along[..., None], 0.0, perp)
    return par, perp


def displacement_action(p_im: npt.ArrayLike, p_ac: npt.ArrayLike) -> NDArray[np.float64]:
    """Modulation from the end-effector pushed against the constraint (eq. 7.5).

    The thesis writes ``ξ̂ = Dist(E_IM, E_AC)``; as a D-vector modulation this is the offset
    ``p_IM − p_AC`` from the constrained to the desired position (metres), shape (…, D).
    """
    d = np.asarray(p_im, dtype=np.float64) - np.asarray(p_ac, dtype=np.float64)
    if not np.all(np.isfinite(d)):
        raise DataError("displacement_action: NaN or inf in the end-effector positions")
    return d


class Adaptation:
    """An adaptation session on a KMP (adaptation mode, §7.3.2, Fig. 7.4).

    Commands are split against the *original* directrix at the current selection ŝ: the part
    along it moves ŝ (at the commanded speed along the path), the part across it, integrated
    over the step (eq. 7.4), becomes a null-space action under the deformation pattern
    (decorrelated by default, eq. 7.8). Commands with NaN or inf are ignored with a warning
    and leave the model unchanged.

    ``units`` says what the integrated command ``u⊥·dt`` is: ``"modulation"`` — the ξ̂ of
    eq. 7.4 itself (the soft projector of eq. 7.3 then scales its effect by the local
    variance, so with demonstrations a few millimetres apart ξ̂ must be of order 10⁴ to move
    the mean by centimetres); ``"displacement"`` — the wanted displacement of the mean at ŝ in
    output units (metres), converted to ξ̂ by the response of the mean at ŝ to a unit
    modulation under the pattern (:meth:`response`). The shape of the deformation around ŝ
    stays the one the projector and the pattern give; only its amplitude at ŝ is normalised.
    A joystick held for one second at a hand speed of 0.05 m/s then moves the directrix
    by 5 cm at ŝ.

    Parameters
    ----------
    model : KMP
        Fitted model; it is copied, never modified.
    s_hat : float
        Initial selection ŝ in [0, 1].
    pattern : str or Pattern
    decorrelate : bool
    n_grid : int
        Samples of the original directrix (for its tangent and speed).
    units : {"modulation", "displacement"}
        What ``u⊥·dt`` is (see above).

    Attributes
    ----------
    model : KMP
        The adapted copy.
    s_hat : float
    """

    def __init__(
        self,
        model: KMP,
        *,
        s_hat: float = 0.0,
        pattern: str | Pattern = "single",
        decorrelate: bool = True,
        n_grid: int = 201,
        units: str = "modulation",
    ) -> None:
        from sctlearn.kmp.kmp import check_phase

        if units not in ("modulation", "displacement"):
            raise ModelError(f"units must be 'modulation' or 'displacement', got {units!r}")
        self.units = units
        self.n_steps = 0
        self.model = model.copy()
        self.pattern = _pattern(pattern)
        self.decorrelate = bool(decorrelate)
        self.s_hat = float(check_phase(s_hat, "s_hat")[0])
        self._grid = np.linspace(0.0, 1.0, n_grid)
        mu = model.predict_mean(self._grid)
        self._dmu = np.gradient(mu, self._grid, axis=0)  # (G, D): dμ/ds, original directrix

    def tangent(self, s: float) -> NDArray[np.float64]:
        """dμ/ds of the original directrix at ``s`` (interpolated), shape (D,)."""
        return np.array([np.interp(s, self._grid, c) for c in self._dmu.T])

    def step(self, u: npt.ArrayLike, dt: float) -> bool:
        """Apply one command ``u`` (D,) held for ``dt`` seconds; True if the model changed."""
        u = np.asarray(u, dtype=np.float64).reshape(-1)
        if not (np.all(np.isfinite(u)) and np.isfinite(dt)):
            warnings.warn(
                "adaptation: a user command with NaN or inf was ignored (model unchanged)",
                DataWarning,
                stacklevel=2,
            )
            return False
        t = self.tangent(self.s_hat)
        speed = float(np.linalg.norm(t))
        par, perp = split_command(u, t)
        if speed > 0:
            ds = float(np.dot(par, t)) / (speed * speed) * dt
            self.s_hat = float(np.clip(self.s_hat + ds, 0.0, 1.0))
        if not np.any(perp):
            return False
        xi_c = perp * dt
        if self.units == "displacement":
            xi_c = self.modulation_for(xi_c)
        s, xi = pattern_actions(self.s_hat, xi_c, self.pattern)
        self.model.add_actions(s, xi, decorrelate=self.decorrelate)
        self.n_steps += 1
        return True

    def response(self, s_center: float | None = None) -> NDArray[np.float64]:
        """:func:`mean_response` of this session's model at ``s_center`` (default ŝ), (D, D)."""
        s_c = self.s_hat if s_center is None else float(s_center)
        return mean_response(self.model, s_c, self.pattern, decorrelate=self.decorrelate)

    def modulation_for(self, displacement: npt.ArrayLike) -> NDArray[np.float64]:
        """Centre modulation ξ̂ (D,) that moves the mean at ŝ by ``displacement`` (D,)."""
        return _solve_response(self.response(), displacement, self.s_hat)

    def run(self, commands: npt.ArrayLike, dt: float) -> KMP:
        """Apply a sequence of commands (T, D) at a fixed ``dt``; return the adapted model."""
        for u in np.atleast_2d(np.asarray(commands, dtype=np.float64)):
            self.step(u, dt)
        return self.model


def mean_response(
    kmp: KMP, s_center: float, pattern: str | Pattern = "single", *, decorrelate: bool = True
) -> NDArray[np.float64]:
    """Change of the mean at ``s_center`` per unit centre modulation under ``pattern``, (D, D).

    Column j is the displacement of the mean at ``s_center`` caused by ξ̂ = e_j. The mean is
    linear in ξ̂ (eq. 7.3, 7.6–7.8), so this does not depend on actions already applied.
    Decorrelated actions give a diagonal matrix from one correction solve; original ones need
    D probes.
    """
    d = kmp.n_dims_
    if decorrelate:
        s_hat, xi_hat = pattern_actions(s_center, np.ones(d), pattern)
        corr = action_correction(kmp, s_hat, xi_hat, np.ones(s_hat.size, dtype=bool))
        k_c = kmp._k([s_center], s_hat)[0]  # (P,)
        return np.diag(k_c @ xi_hat - kmp._k([s_center], kmp.s_)[0] @ corr)
    resp = np.empty((d, d))
    base = kmp.predict_mean([s_center])[0]
    for j in range(d):
        s_hat, xi_hat = pattern_actions(s_center, np.eye(d)[j], pattern)
        probe = kmp.copy().add_actions(s_hat, xi_hat, decorrelate=False)
        resp[:, j] = probe.predict_mean([s_center])[0] - base
    return resp


def _solve_response(
    resp: NDArray[np.float64], displacement: npt.ArrayLike, s_center: float
) -> NDArray[np.float64]:
    target = np.asarray(displacement, dtype=np.float64).reshape(resp.shape[0])
    try:
        return np.linalg.solve(resp, target)
    except np.linalg.LinAlgError:
        raise ModelError(
            f"the mean cannot be displaced at s={s_center:g} (null-space response singular)"
        ) from None


def modulation_for_displacement(
    kmp: KMP,
    s_center: float,
    displacement: npt.ArrayLike,
    pattern: str | Pattern = "single",
    *,
    decorrelate: bool = True,
) -> NDArray[np.float64]:
    """The centre modulation ξ̂ whose pattern moves the mean at ``s_center`` by ``displacement``.

    The soft projector of eq. 7.3 scales ξ̂ by the local variance; this inverts that scaling
    at the centre (a D × D linear system: the response of the mean to unit modulations), so a
    designer can ask for a displacement in metres. Elsewhere the deformation keeps the shape
    the projector and the pattern give it.

    Returns
    -------
    ndarray, shape (D,)
    """
    resp = mean_response(kmp, s_center, pattern, decorrelate=decorrelate)
    return _solve_response(resp, displacement, s_center)
