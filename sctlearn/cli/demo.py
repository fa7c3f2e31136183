"""``sctlearn demo``: the main job — learn skills from the bundled recordings, prove them in
simulated trials and write an HTML report (:func:`sctlearn.demo.run_demo`)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Optional

import typer
from rich.table import Table

from sctlearn.cli import _options as opt
from sctlearn.cli._common import console, emit_json, err_console, handle_errors

__all__ = ["register", "demo"]


class _StageLines:
    """One stderr line per finished stage with its time; a live spinner for the running stage
    on a terminal (plain lines elsewhere)."""

    def __init__(self) -> None:
        self.con = err_console()
        self.status: Any = None
        if self.con.is_terminal:
            self.status = self.con.status("starting …")
            self.status.start()

    def __call__(self, ev: Any) -> None:
        if ev.seconds is None:
            if self.status is not None:
                self.status.update(f"{ev.task}: {ev.stage} …")
            return
        self.con.print(
            f"{ev.task:<13} {ev.stage:<9} {ev.seconds:7.1f} s  {ev.detail}",
            highlight=False,
            markup=False,
        )

    def close(self) -> None:
        if self.status is not None:
            self.status.stop()


def _print_summary(summary: Any) -> None:
    con = console()
    table = Table(show_edge=False, pad_edge=False, title="sctlearn demo", title_justify="left")
    for col in (
        "task",
        "segments",
        "models (surface/volume)",
        "transferred",
        "learned (sm/EMG)",
        "library (sm/EMG)",
        "median",
        "shared/direct",
    ):
        table.add_column(col)

    def pct(x: float | None) -> str:
        return "—" if x is None else f"{100 * x:.0f}%"

    for t in summary.tasks:
        models = ", ".join(f"{m['surface'] or '—'}/{m['volume'] or '—'}" for m in t.models)
        top = ", ".join(str(b["state"]) for b in t.top_transferred) if t.top_transferred else "n/a"
        cells = {}
        for role in ("learned", "library"):
            sm, emg = t.trials.get(f"{role}/spacemouse"), t.trials.get(f"{role}/emg")
            cells[role] = (
                "n/a"
                if sm is None
                else f"{pct(sm['success_rate'])}/{pct(emg['success_rate'] if emg else None)}"
            )
        sm = t.trials.get("learned/spacemouse") or t.trials.get("library/spacemouse") or {}
        med = sm.get("median_time_s")
        ratio = t.shared_direct_ratio.get("learned") or t.shared_direct_ratio.get("library")
        table.add_row(
            t.task,
            str(t.segments),
            models,
            top,
            cells["learned"],
            cells["library"],
            "—" if med is None else f"{med:.1f} s",
            "—" if ratio is None else f"{ratio:.2f}",
        )
    if not con.is_terminal:
        # piped or redirected: as wide as the table needs, one line per task (no cell cut)
        from rich.console import Console
        from rich.measure import Measurement

        need = Measurement.get(con, con.options.update_width(10_000), table).maximum
        con = Console(file=con.file, soft_wrap=True, width=max(con.width, need))
    con.print(table)
    con.print(
        "models: suggested per segment; transferred: best library state per segment "
        "(L_IM+AC relative to free motion); "
        "learned/library: success rate of the spacemouse / EMG trials; median: spacemouse time "
        "of the learned (else library) skill; shared/direct: that median over direct control; "
        "n/a: not available in this version."
    )
    con.print(f"report: open {Path(summary.out) / 'index.html'} ({summary.wall_seconds:.0f} s)")


_Tasks = opt.argument(
    Optional[list[str]],  # noqa: UP045 - typer needs Optional at runtime on 3.10
    "open-drawer, open-cabinet, pick-cup, pour or all (default: all).",
)
_Out = opt.option(
    Path,
    "--out",
    "-o",
    help="Report folder (replaced as a whole; an existing non-empty folder that is not a "
    "previous report is refused).",
)
_Trials = opt.option(int, "--trials", "-n", help="Simulated trials per skill, user and control.")
_Jobs = opt.jobs(
    "Worker processes (default: all cores).",
    Optional[int],  # noqa: UP045
    show_default=False,
)


@handle_errors
def demo(
    tasks: _Tasks = None,
    out: _Out = Path("sctlearn-demo"),
    trials: _Trials = 10,
    jobs: _Jobs = None,
    seed: opt.seed("Seed of the fits and the trials.") = 0,
    json_out: opt.json("Print summary.json on stdout instead of the table.") = False,
) -> None:
    """Learn skills from the bundled demonstrations and prove them in simulation.

    For each task, on demos/<task>/*.mcap: ingest → segment → fit every constraint
    model (M = 20) → rank against the library and build the skill (when available)
    → validate → simulated spacemouse, EMG and direct-control trials. Progress is
    one line per stage on stderr; the report is OUT/index.html with segments.json,
    fits.json, meshes (.glb), a trial trace (.mcap) and summary.json beside it.

    Example: sctlearn demo open-drawer --trials 4 --out /tmp/report
    """
    from sctlearn.demo import run_demo

    lines = _StageLines()
    try:
        summary = run_demo(
            tasks or "all", out=out, trials=trials, jobs=jobs, seed=seed, progress=lines
        )
    finally:
        lines.close()
    if json_out:
        emit_json(summary.to_dict())
        return
    _print_summary(summary)
    sys.stdout.flush()


def register(app: typer.Typer) -> None:
    """Add ``demo`` to the CLI."""
    app.command("demo")(demo)
