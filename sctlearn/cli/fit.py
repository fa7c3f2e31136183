"""``sctlearn fit``: fit every constraint model to every segment and rank them per class
(thesis §6.3.3, Table 6.1), with a suggested model per class."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import typer
from rich.table import Table

from sctlearn._wording import plural
from sctlearn.cli import _io_options as io_opt
from sctlearn.cli import _options as opt
from sctlearn.cli._common import (
    Quiet,
    Verbose,
    console,
    emit_json,
    handle_errors,
    progress,
    verbosity,
)
from sctlearn.constraints.base import BETA
from sctlearn.errors import ArgumentError
from sctlearn.se3 import ALPHA

__all__ = ["register", "fit"]


def _nested(row: dict[str, Any], sigma: float) -> str:
    """A funnel row's departures from its nested models, in noise σ (the nested step)."""
    return ", ".join(f"{k} {v / sigma:.1f}σ" for k, v in row.get("nested", {}).items())


def _table(
    title: str, rows: list[dict[str, Any]], suggested: str | None, volume: bool, sigma: float
) -> Table:
    t = Table(title=title, title_justify="left", show_edge=False, pad_edge=False)
    t.add_column("model")
    t.add_column("cost", justify="right")
    t.add_column("DoF (t,r)", justify="center")
    t.add_column("BIC", justify="right")
    if volume:
        t.add_column("volume (l)", justify="right")
        t.add_column("departs from", justify="left")
    t.add_column("")
    for r in rows:
        cells = [
            r["model"],
            f"{r['cost']:.5f}",
            f"({r['dofs'][0]},{r['dofs'][1]})",
            "—" if r.get("bic") is None else f"{r['bic']:.0f}",
        ]
        if volume:
            cells += [f"{1000 * r['volume']:.2f}", _nested(r, sigma)]
        cells.append("← suggested" if r["model"] == suggested else "")
        style = "bold" if r["model"] == suggested else None
        t.add_row(*cells, style=style)
    return t


def _print(doc: dict[str, Any], written: list[Path]) -> None:
    con = console()
    for seg in doc["segments"]:
        head = f"segment {seg['index']}"
        if seg["event"]:
            head += f" (opened by {seg['event']})"
        head += f": {seg['n_poses']} poses"
        if seg["position_only"]:
            head += ", position-only (orientation models skipped)"
        nz = seg["noise"]
        head += (
            f"; noise {1000 * nz['position_m']:.2f} mm jitter, surfaces scored at "
            f"{1000 * nz['selection_position_m']:.2f} mm"
        )
        con.print(f"[bold]{head}[/bold]")
        for kind, eq in (("surface", "6.2"), ("volume", "6.3")):
            rows = seg[f"{kind}s"]
            if rows:
                title = f"parameterised {kind}s (eq. {eq})"
                sigma = seg["noise"]["position_m"]
                con.print(_table(title, rows, seg["suggested"][kind], kind == "volume", sigma))
        for s in seg["skipped"]:
            con.print(f"  skipped {s['reason']}")
        con.print("")
    st = doc["settings"]
    con.print(
        f"M={st['restarts']} α={st['alpha']} β={st['beta']} seed={st['seed']}, "
        f"{st['wall_seconds']:.1f} s; wrote {', '.join(str(p) for p in written)}"
    )


_Source = opt.argument(
    Path,
    "segments.json from 'sctlearn segment', or a demonstration file, or a folder of "
    "demonstrations (then each file is one segment).",
)
_Models = opt.text(
    "--models",
    "Comma-separated models to fit (default: all nine of §6.2: Plane, Planar, Line, Prismatic, "
    "ArcCircle, AxialRotation, Cone, CurvedFunnel, Cylinder).",
    metavar="LIST",
)
_Restarts = opt.option(int, "--restarts", "-M", help="CMA-ES runs per model; the best is kept.")
_Alpha = opt.option(float, "--alpha", help="Metres per radian in the pose distance (eq. 6.1).")
_Beta = opt.option(float, "--beta", help="Weight of the volume in the volume cost (eq. 6.3).")
_VolumeProjection = opt.option(
    str,
    "--volume-projection",
    help="Projection of volumes while fitting and in the output: 'inside' (the demonstrations "
    "fill the volume; default) or 'surface' (they follow its wall).",
)
_Backend = opt.option(str, "--backend", help="'loky' (local processes) or 'dask' (a cluster).")
_Scheduler = opt.text("--scheduler", "Dask scheduler, tcp://host:8786.", metavar="ADDRESS")
_ObjectClass = opt.text(
    "--object-class", "Object class stored in the KMP models (with --models ...,KMP)."
)
_Target = opt.text(
    "--object",
    "Fit demonstration files in this object's frame (a /tf frame), as 'sctlearn segment "
    "--object' does; not with a segments.json (it has its frame).",
    metavar="FRAME",
)


@handle_errors
@io_opt.inputs("rate", "columns", "format", "pose_topic", "frame")
def fit(
    source: _Source,
    out: opt.out(
        "Write the ranked fits here (JSON). Needed unless --json prints them.", show_default=False
    ) = None,
    models: _Models = None,
    restarts: _Restarts = 20,
    alpha: _Alpha = ALPHA,
    beta: _Beta = BETA,
    seed: opt.seed("Random seed (same seed, same fits).") = 0,
    jobs: opt.jobs() = 1,
    backend: _Backend = "loky",
    scheduler: _Scheduler = None,
    object_class: _ObjectClass = None,
    volume_projection: _VolumeProjection = "inside",
    plot: opt.path("--plot", "Draw the poses and the suggested models.", "PNG") = None,
    mesh: opt.path("--mesh", "Export the suggested shapes as a mesh scene.", "GLB") = None,
    json_out: opt.json("Print the result as JSON on stdout.") = False,
    target: _Target = None,
    inputs: io_opt.Inputs = None,
    quiet: Quiet = False,
    verbose: Verbose = False,
) -> None:
    """Fit constraint models to each segment and rank them (Table 6.1).

    For every segment, the nine models of §6.2 are fitted with CMA-ES (best of --restarts
    runs; surfaces start from a closed-form estimate) and ranked by cost within each class:
    surfaces by eq. 6.2, volumes by eq. 6.3. The suggested model of a class is the
    model with the lowest BIC, from a likelihood that uses the data's noise estimate (see
    docs/fit.md), so a drawer pull is suggested as Prismatic even though a Plane fits it
    slightly better. Surfaces are scored with one noise scale per segment: the jitter, or 2 %
    of the segment's extent if larger (a hand's path strays smoothly by more than the
    jitter, and that wobble is not evidence for a Plane or a huge arc). A CurvedFunnel whose
    profile departs from a Cone or Cylinder by less than 2 noise σ is suggested as that
    nested model (column 'departs from').

    Position-only recordings skip the orientation models (Planar, Prismatic,
    AxialRotation), said in the output. --models ...,KMP adds the KMP generalized cylinder
    of each segment as a volume (written beside --out as <stem>.seg<K>.kmp.npz; never
    suggested). --backend dask --scheduler ADDRESS fits on a Dask cluster (as 'sctlearn
    rank'; the same fits as a local run).

    Progress goes to stderr (a bar in a terminal, else a line every few seconds).

    Example: sctlearn fit segments.json --out fits.json --plot fits.png
    """
    from sctlearn.fit.fitting import check_options
    from sctlearn.fit.kmp_volume import KMP, write_fits
    from sctlearn.fit.pipeline import check_backend, fit_segments, load_segments, parse_models

    check_options(restarts, alpha, beta, volume_projection)
    names = parse_models(models)
    check_backend(backend, jobs, scheduler)
    if out is None and not json_out:
        raise ArgumentError("give --out FILE to write the fits, or --json to print them")
    if KMP in names and out is None:
        raise ArgumentError("--models KMP writes a .kmp.npz beside the fits: give --out FILE")
    kw = {
        k: v
        for k, v in (inputs or {}).items()
        if v is not None and v is not False and v != "header"  # keep --rate 0 (an error)
    }
    with verbosity(quiet, verbose) as v:
        segments = load_segments(source, object=target, **kw)
        n_seg = len(segments)
        v.status(f"fitting {len(names)} models to {plural(n_seg, 'segment')}", force=True)
        with progress(v.progress_bar(json_out)) as bar:
            task = bar.add_task("fitting", total=None)

            count = {"done": 0, "total": 0}

            def on_progress(done: int, total: int) -> None:
                bar.update(task, completed=done, total=total)
                count.update(done=done, total=total)

            def on_result(r: Any) -> None:
                if not sys.stderr.isatty():
                    done, total = count["done"], count["total"]
                    v.status(
                        f"fitted {done}/{total}: segment {r.segment} {r.model}",
                        force=done == total,
                    )

            report = fit_segments(
                segments,
                models=names,
                restarts=restarts,
                alpha=alpha,
                beta=beta,
                seed=seed,
                jobs=jobs,
                projection=volume_projection,
                on_progress=on_progress,
                on_result=on_result,
                backend=backend,
                scheduler=scheduler,
                kmp_stem=Path(out).name.removesuffix(".json") if out is not None else "fits",
                kmp_object_class=object_class,
            )
    doc = report.document
    written: list[Path] = []
    if out is not None:
        written.extend(write_fits(report, out))
    if plot is not None:
        from sctlearn.viz.fit import plot_fits

        plot_fits(report, segments, plot)
        written.append(plot)
    if mesh is not None:
        from sctlearn.viz.fit import export_meshes

        export_meshes(report, segments, mesh)
        written.append(mesh)
    if json_out:
        emit_json(doc)
    else:
        _print(doc, written)


def register(app: typer.Typer) -> None:
    """Add ``fit`` to the CLI."""
    app.command("fit")(fit)
