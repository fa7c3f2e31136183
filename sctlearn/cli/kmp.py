"""``sctlearn kmp``: fit, adapt and inspect KMP models (thesis Chapter 7)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

import typer

from sctlearn._wording import plural
from sctlearn.cli import _options as opt
from sctlearn.cli._common import console, emit_json, handle_errors
from sctlearn.errors import ArgumentError

__all__ = ["register", "kmp_fit", "kmp_adapt", "kmp_show"]

kmp_app = typer.Typer(
    name="kmp",
    help="Kernelized Movement Primitives: fit on a segment, adapt, inspect (thesis ch. 7).",
    no_args_is_help=True,
)


def _print_summary(summary: dict[str, Any]) -> None:
    con = console()
    st = summary["settings"]
    con.print(
        f"KMP {st['kernel']} ℓ={st['length_scale']:g} h={st['h']:g} λ1={st['lambda1']:g} "
        f"λ2={st['lambda2']:g} α={st['alpha']:g}; N={summary['n_inputs']} D={summary['n_dims']}"
    )
    lo, hi = summary["extent"]["min"], summary["extent"]["max"]
    con.print(
        f"frame {summary['frame']!r}"
        + (f" (class {summary['object_class']})" if summary["object_class"] else "")
        + f", std threshold {summary['std_threshold']:g}, path {summary['path_length']:.3f} m"
    )
    con.print(
        "extent min ["
        + ", ".join(f"{v:.3f}" for v in lo)
        + "] max ["
        + ", ".join(f"{v:.3f}" for v in hi)
        + "]"
        + f", {summary['n_actions']} null-space actions"
    )


_StdThreshold = opt.option(
    Optional[float],  # noqa: UP045 - typer needs Optional at runtime on 3.10
    "--std-threshold",
    help="Std threshold of the cylinder (default 25).",
)
_Mesh = opt.path("--mesh", "Export the generalized cylinder (.glb/.ply/.stl).", "GLB")


@handle_errors
def kmp_fit(
    segments: opt.SegmentsFile,
    segment: opt.option(int, "--segment", "-k", help="Segment index K."),
    out: opt.option(Path, "--out", "-o", help="Write the model here (*.kmp.npz)."),
    plot: opt.path("--plot", "Draw demos, mean and ± std threshold.", "PNG") = None,
    mesh: _Mesh = None,
    std_threshold: _StdThreshold = None,
    kernel: opt.option(str, "--kernel", help="matern52 or rbf.") = "matern52",
    length_scale: opt.option(float, "--length-scale", help="ℓ (phase).") = 0.2,
    lambda1: opt.option(float, "--lambda1", help="λ1 (mean, eq. 7.1).") = 0.25,
    lambda2: opt.option(float, "--lambda2", help="λ2 (covariance, eq. 7.2).") = 0.25,
    alpha: opt.option(float, "--alpha", help="α (covariance scale, eq. 7.2).") = 0.75,
    components: opt.option(int, "--components", help="GMM components.") = 2,
    inputs: opt.option(int, "--inputs", help="GMR inputs N.") = 100,
    seed: opt.seed("Seed of the GMM.") = 0,
    object_class: opt.option(str, "--object-class", help="Object class of the demos' frame.") = "",
    json_out: opt.json() = False,
) -> None:
    """Fit a KMP on the positions of one segment (Algorithm 4) and write a model file.

    The segment's demonstrations are aligned by DTW, a GMM/GMR gives the reference
    distribution, and the KMP is fitted on it; the output reports, per demonstration, the
    fraction of its samples inside the generalized cylinder.

    Example: sctlearn kmp fit segments.json --segment 0 --out approach.kmp.npz --mesh gc.glb
    """
    from sctlearn.kmp import KMP
    from sctlearn.kmp.cylinder import GeneralizedCylinder
    from sctlearn.kmp.io import save_model
    from sctlearn.kmp.pipeline import fit_segment, inside_fractions

    if not str(out).endswith(".kmp.npz"):
        raise ArgumentError(f"--out {out}: a KMP model file must end in .kmp.npz")
    model, fitted = fit_segment(
        segments,
        segment,
        kmp=KMP(kernel, length_scale, 1.0, lambda1, lambda2, alpha),
        n_components=components,
        n_inputs=inputs,
        random_state=seed,
        std_threshold=std_threshold,
        object_class=object_class,
    )
    gc = GeneralizedCylinder(model.kmp, std_threshold=model.std_threshold)
    inside = inside_fractions(gc, fitted.positions)
    model.meta["inside_fraction"] = [round(float(v), 4) for v in inside]
    save_model(out, model)
    if mesh is not None:
        gc.export_mesh(str(mesh))
    if plot is not None:
        from sctlearn.kmp.plot import plot_kmp

        plot_kmp(
            model.kmp,
            plot,
            phases=fitted.phases,
            values=fitted.positions,
            std_threshold=model.std_threshold,
        )
    doc = {
        "model": str(out),
        "segment": segment,
        "n_demos": len(fitted.positions),
        "inside_fraction": inside.tolist(),
        "outliers": fitted.outliers,
        "mesh": None if mesh is None else str(mesh),
        "plot": None if plot is None else str(plot),
        "summary": model.summary(),
    }
    if json_out:
        emit_json(doc)
        return
    _print_summary(doc["summary"])
    console().print(
        "inside the cylinder: " + ", ".join(f"{100 * v:.1f} %" for v in inside) + f"; wrote {out}"
    )


def _parse_delta(text: str) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    try:
        return [float(p) for p in parts]
    except ValueError:
        raise ArgumentError(f"--delta {text!r}: expected numbers DX,DY,DZ") from None


_Model = opt.argument(Path, "A *.kmp.npz model.")
_Delta = opt.option(str, "--delta", help="Displacement DX,DY,DZ of the mean at --at (m).")
_Pattern = opt.option(str, "--pattern", help="Deformation pattern (single, smooth, wide, spaced).")
_Correlated = opt.option(
    bool, "--correlated", help="Original NS-KMP (eq. 7.3) instead of eq. 7.6/7.8."
)


@handle_errors
def kmp_adapt(
    model_path: _Model,
    at: opt.option(float, "--at", help="Phase ŝ in [0, 1] of the modulation."),
    delta: _Delta,
    out: opt.option(Path, "--out", "-o", help="Write the adapted model here."),
    pattern: _Pattern = "single",
    correlated: _Correlated = False,
    json_out: opt.json() = False,
) -> None:
    """Adapt a KMP by a null-space action (eq. 7.3, decorrelated eq. 7.6/7.8) into a new file.

    The mean moves by --delta at phase --at; around it, the deformation follows the soft
    null-space projector and the --pattern (Fig. 7.5). The covariance is unchanged and the
    original file is never overwritten.

    Example: sctlearn kmp adapt approach.kmp.npz --at 0.6 --delta 0,0,0.04 --out adapted.kmp.npz
    """
    from sctlearn.kmp.io import load_model, save_model
    from sctlearn.kmp.pipeline import adapt_model

    if Path(out).resolve() == Path(model_path).resolve():
        raise ArgumentError("--out must differ from the input model (it is never overwritten)")
    if not str(out).endswith(".kmp.npz"):
        raise ArgumentError(f"--out {out}: a KMP model file must end in .kmp.npz")
    values = _parse_delta(delta)
    model = load_model(model_path)
    adapted, info = adapt_model(
        model,
        at,
        values,
        pattern=pattern,
        decorrelate=not correlated,
        source=Path(model_path).name,
    )
    save_model(out, adapted)
    doc = {"model": str(out), "source": str(model_path), **info}
    if json_out:
        emit_json(doc)
        return
    d = info["displacement"]
    console().print(
        f"{plural(info['n_actions'], 'action')} ({pattern}) at s={info['at']:.3f}: mean moved by ["
        + ", ".join(f"{1000 * v:.1f}" for v in d)
        + f"] mm there, at most {1000 * info['max_displacement']:.1f} mm; wrote {out}"
    )


@handle_errors
def kmp_show(
    model_path: _Model,
    json_out: opt.json("Print the summary as JSON.") = False,
) -> None:
    """Settings, N, D, frame, extent and std threshold of a KMP model file."""
    from sctlearn.kmp.io import load_model

    summary = {"model": str(model_path), **load_model(model_path).summary()}
    if json_out:
        emit_json(summary)
    else:
        _print_summary(summary)


kmp_app.command("fit")(kmp_fit)
kmp_app.command("adapt")(kmp_adapt)
kmp_app.command("show")(kmp_show)


def register(app: typer.Typer) -> None:
    """Add the ``kmp`` command group to the CLI."""
    app.add_typer(kmp_app, name="kmp")
