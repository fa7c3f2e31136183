"""Tabular demonstrations: CSV, whitespace text, NPZ / NPY and MATLAB ``.mat`` files.

Columns are named by a *column spec*: a space-separated list with one name per column, in
file order (``_`` skips a column)::

    t | t_ns                 timestamp in seconds | in nanoseconds
    x y z                    position (m)
    qx qy qz qw              orientation quaternion (any order of the four names)
    roll pitch yaw           orientation as extrinsic XYZ Euler angles (rad)
    fx fy fz tx ty tz        wrench (N, N·m; missing torque is zero)
    gripper                  gripper opening
    _                        ignored column

Without a spec the layout follows the column count: 3 ``x y z``, 4 ``t x y z``,
7 ``x y z qx qy qz qw``, 8 ``t x y z qx qy qz qw``. A timestamp column in seconds is
taken as nanoseconds when its values exceed 1e14 (epoch nanoseconds). Files without one need
``rate`` (Hz). Position-only data gives ``has_orientation=False`` (identity rotations).

Named presets (``format=``) read the real recordings of ``../shared/datasets`` — see
``docs/io.md`` for each: ``sturm``, ``ccl``, ``hrl_pr2``, ``niekum``, ``lasa``, ``figueroa``,
``andps``. Files holding several demonstrations (``.mat`` cell arrays, concatenated demos)
give one :class:`Demonstration` each via :func:`load_tables`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn._wording import plural
from sctlearn.errors import ArgumentError, DataError, InputFileError
from sctlearn.io.checks import poses_from_arrays, require_samples
from sctlearn.io.demonstration import Demonstration, Provenance, clean_samples

__all__ = [
    "COLUMN_NAMES",
    "PRESETS",
    "parse_columns",
    "load_table",
    "load_tables",
    "demo_from_columns",
]

COLUMN_NAMES = (
    "t",
    "t_ns",
    "x",
    "y",
    "z",
    "qx",
    "qy",
    "qz",
    "qw",
    "roll",
    "pitch",
    "yaw",
    "fx",
    "fy",
    "fz",
    "tx",
    "ty",
    "tz",
    "gripper",
    "_",
)
_DEFAULT_LAYOUTS = {3: "x y z", 4: "t x y z", 7: "x y z qx qy qz qw", 8: "t x y z qx qy qz qw"}


@dataclass(frozen=True)
class Preset:
    """How to read one dataset family (see ``docs/io.md``)."""

    name: str
    description: str
    columns: str | None = None  # None: by column count
    rate: float | None = None  # default sample rate when the file has no timestamps


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset(
            "sturm",
            "Sturm articulation *.log / *.txt: 'x y z' or 'x y z qx qy qz qw' "
            "(+ 'width height'), no timestamps (default 1 Hz = sample index)",
            None,
            1.0,
        ),
        Preset(
            "ccl",
            "CCL Trakstar CSV: header, 't_ns x y z qx qy qz qw' at 50 Hz",
            "t_ns x y z qx qy qz qw",
        ),
        Preset(
            "hrl_pr2",
            "HRL PR2 cabinet door .npz: ee_list positions, f_list_ati force, "
            "about 100 Hz, no timestamps",
            None,
            100.0,
        ),
        Preset(
            "niekum",
            "Niekum artic_data .npz: 'x y z qx qy qz qw' per key (traj1 by "
            "default), no timestamps (default 1 Hz)",
            "x y z qx qy qz qw",
            1.0,
        ),
        Preset(
            "lasa",
            "LASA/ds-opt .mat: data{i} 6xT (position, velocity), dt in file (else 0.01 s)",
            "x y z _ _ _",
            100.0,
        ),
        Preset(
            "figueroa",
            "Figueroa wiping .mat: proc_data{i}.X 13xT; the quaternion is "
            "stored w first (checked against proc_data.H)",
            "x y z qw qx qy qz fx fy fz tx ty tz",
            100.0,
        ),
        Preset(
            "andps",
            "ANDPS pouring .npy: 'roll pitch yaw x y z' + 6-D velocity, 4 demos "
            "concatenated (split at position jumps > 5 cm), 100 Hz",
            "roll pitch yaw x y z _ _ _ _ _ _",
            100.0,
        ),
    )
}


def parse_columns(columns: str | Sequence[str], n_cols: int, where: str) -> list[str]:
    """Validate a column spec against the number of columns in the file."""
    names = columns.replace(",", " ").split() if isinstance(columns, str) else list(columns)
    bad = [c for c in names if c not in COLUMN_NAMES]
    if bad:
        raise ArgumentError(
            f"{where}: unknown column name(s) {bad}; known: {' '.join(COLUMN_NAMES)}"
        )
    if len(names) > n_cols:
        raise ArgumentError(
            f"{where}: column spec names {plural(len(names), 'column')}, file has {n_cols}"
        )
    dup = {c for c in names if c != "_" and names.count(c) > 1}
    if dup:
        raise ArgumentError(f"{where}: column spec repeats {sorted(dup)}")
    for group in (("x", "y", "z"),):
        if not set(group) <= set(names):
            raise ArgumentError(f"{where}: column spec needs x y z, got {' '.join(names)}")
    quat = {"qx", "qy", "qz", "qw"} & set(names)
    if quat and len(quat) != 4:
        raise ArgumentError(f"{where}: column spec has {sorted(quat)}; needs all of qx qy qz qw")
    eul = {"roll", "pitch", "yaw"} & set(names)
    if eul and len(eul) != 3:
        raise ArgumentError(f"{where}: column spec needs all of roll pitch yaw")
    if quat and eul:
        raise ArgumentError(f"{where}: give quaternion or Euler columns, not both")
    return names


def demo_from_columns(
    data: NDArray[np.float64],
    names: list[str],
    *,
    where: str,
    rate: float | None = None,
    source: Provenance | None = None,
    force_only: bool = False,
) -> Demonstration:
    """Build a demonstration from a numeric table ``(N, C)`` and its column names.

    Parameters
    ----------
    data : ndarray, shape (N, C)
    names : list of str
        One name per leading column (see module docstring).
    rate : float, optional
        Sample rate (Hz) for tables without ``t``/``t_ns``; with a timestamp column the
        result is resampled to it.
    force_only
        Wrench given as force only (torque columns absent) is accepted silently.
    """
    col = {n: i for i, n in enumerate(names) if n != "_"}
    n = data.shape[0]
    require_samples(n, where)
    has_time = "t" in col or "t_ns" in col
    notes: list[str] = []
    if has_time:
        raw = data[:, col["t_ns"] if "t_ns" in col else col["t"]]
        if "t_ns" in col or np.nanmax(np.abs(raw)) > 1e14:
            t = raw * 1e-9
        else:
            t = raw.astype(np.float64)
    else:
        if rate is None:
            raise ArgumentError(f"{where}: no timestamp column; pass a rate (--rate HZ)")
        if not rate > 0:
            raise ArgumentError(f"{where}: rate must be positive, got {rate}")
        t = np.arange(n) / float(rate)
        notes.append(f"no timestamps; t = sample index / {rate:g} Hz")
    p = data[:, [col["x"], col["y"], col["z"]]]
    has_orientation = True
    if "qx" in col:
        q = data[:, [col["qx"], col["qy"], col["qz"], col["qw"]]]
    elif "roll" in col:
        rpy = data[:, [col["roll"], col["pitch"], col["yaw"]]]
        if not np.isfinite(rpy).all():
            i = int(np.flatnonzero(~np.isfinite(rpy).all(axis=1))[0])
            raise DataError(f"{where}: NaN or inf in pose at t={t[i]:.6f} s (row {i})")
        q = se3.quaternions_from_matrices(se3.matrices_from_euler_xyz(rpy))
    else:
        q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        has_orientation = False
    if not np.isfinite(t).all():
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise DataError(f"{where}: timestamp of row {i} is NaN or inf")
    H = poses_from_arrays(t, p, q, where)
    wrench = None
    if {"fx", "fy", "fz"} <= set(col):
        wrench = np.zeros((n, 6))
        for k, c in enumerate(("fx", "fy", "fz", "tx", "ty", "tz")):
            if c in col:
                wrench[:, k] = data[:, col[c]]
        if not {"tx", "ty", "tz"} <= set(col) and not force_only:
            notes.append("no torque columns; torque set to zero")
        if not np.isfinite(wrench).all():
            i = int(np.flatnonzero(~np.isfinite(wrench).all(axis=1))[0])
            raise DataError(f"{where}: NaN or inf in wrench at t={t[i]:.6f} s (row {i})")
    gripper = data[:, col["gripper"]].astype(np.float64) if "gripper" in col else None
    t, order = clean_samples(t, where)
    require_samples(t.shape[0], where)
    src = source or Provenance(path=where)
    src = Provenance(
        path=src.path,
        topics=dict(src.topics),
        time_base="file",
        notes=tuple(src.notes) + tuple(notes),
    )
    demo = Demonstration(
        t=t,
        poses=H[order],
        wrench=None if wrench is None else wrench[order],
        gripper=None if gripper is None else gripper[order],
        frame="world",
        has_orientation=has_orientation,
        source=src,
    )
    if has_time and rate is not None:
        demo = demo.resample(rate)
    return demo


# ---------------------------------------------------------------------- file readers
def _read_text(path: Path) -> tuple[NDArray[np.float64], list[str] | None]:
    """Numeric table from CSV / whitespace text; returns (data, header names or None)."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read ({exc.strerror})") from exc
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise DataError(f"{path}: empty table (no data rows)")
    delim = "," if "," in lines[0] else ("\t" if "\t" in lines[0] else None)
    header = None
    first = lines[0].split(delim)
    try:
        [float(v) for v in first]
    except ValueError:
        header = [h.strip() for h in first]
        lines = lines[1:]
    try:
        rows = [[float(v) if v.strip() else np.nan for v in ln.split(delim)] for ln in lines]
    except ValueError as exc:
        raise InputFileError(f"{path}: not a numeric table ({exc})") from exc
    widths = {len(r) for r in rows}
    if len(widths) > 1:
        bad = next(i for i, r in enumerate(rows) if len(r) != len(rows[0]))
        raise DataError(
            f"{path}: ragged table (row {bad + 1 + (header is not None)} has "
            f"{plural(len(rows[bad]), 'value')}, the first row {len(rows[0])})"
        )
    if not rows:
        raise DataError(f"{path}: fewer than two samples (0)")
    return np.asarray(rows, dtype=np.float64), header


def _header_names(header: list[str]) -> list[str] | None:
    """Use a header as a column spec when every name is a known column name."""
    names = [h.strip().lower() for h in header]
    alias = {"time": "t", "timestamp": "t", "stamp": "t"}
    names = [alias.get(h, h) for h in names]
    if all(h in COLUMN_NAMES for h in names) and len(set(names) - {"_"}) == len(
        [h for h in names if h != "_"]
    ):
        return names
    return None


def _auto_names(n_cols: int, where: str) -> list[str]:
    if n_cols not in _DEFAULT_LAYOUTS:
        raise ArgumentError(
            f"{where}: {plural(n_cols, 'column')} and no column spec; give columns (e.g. "
            "'t x y z qx qy qz qw') or a format preset"
        )
    return _DEFAULT_LAYOUTS[n_cols].split()


def _detect_format(path: Path, arrays: dict | None) -> str | None:
    if arrays is None:
        return None
    keys = set(arrays)
    if path.suffix == ".mat":
        if "proc_data" in keys:
            return "figueroa"
        if "data" in keys:
            return "lasa"
    if "ee_list" in keys:
        return "hrl_pr2"
    if {"traj1", "m1"} <= keys:
        return "niekum"
    return None


def _load_arrays(path: Path) -> dict | None:
    suffix = path.suffix.lower()
    try:
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        if suffix == ".npy":
            return {"": np.load(path, allow_pickle=False)}
        if suffix == ".mat":
            import scipy.io

            return {k: v for k, v in scipy.io.loadmat(path).items() if not k.startswith("__")}
    except (OSError, ValueError, EOFError) as exc:
        raise InputFileError(f"{path}: cannot read {suffix} file ({exc})") from exc
    except Exception as exc:  # noqa: BLE001 - scipy raises assorted errors on bad .mat
        raise InputFileError(f"{path}: cannot read {suffix} file ({exc})") from exc
    return None


def _mat_dt(arrays: dict, struct: object | None = None) -> float | None:
    for src in (struct, arrays):
        try:
            v = np.asarray(src["dt"])  # type: ignore[index]
            dt = float(np.asarray(v.item() if v.dtype == object else v).squeeze())
            if dt > 0:
                return dt
        except (KeyError, ValueError, TypeError, IndexError):
            continue
    return None


def load_tables(
    path: str | os.PathLike[str],
    *,
    columns: str | Sequence[str] | None = None,
    rate: float | None = None,
    format: str | None = None,  # noqa: A002
    key: str | None = None,
) -> list[Demonstration]:
    """All demonstrations in one table file (several for ``lasa``/``figueroa``/``andps``).

    Parameters
    ----------
    path
        ``.csv``/``.tsv``/``.txt``/``.log``/``.dat`` text, ``.npz``, ``.npy`` or ``.mat``.
    columns
        Column spec (module docstring); default from the preset, the header, or the
        column count.
    rate
        Sample rate (Hz) for files without timestamps (default: the preset's); resampling
        rate for files with timestamps.
    format
        Preset name (:data:`PRESETS`); auto-detected for the ``.mat``/``.npz`` layouts.
    key
        Array name inside an ``.npz`` (e.g. ``"traj2"`` for ``niekum``).
    """
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: no such file or directory")
    where = str(p)
    if format is not None and format not in PRESETS:
        raise ArgumentError(f"unknown format {format!r}; known: {', '.join(PRESETS)}")
    arrays = _load_arrays(p)
    fmt = format or _detect_format(p, arrays)
    preset = PRESETS.get(fmt) if fmt else None
    spec = columns if columns is not None else (preset.columns if preset else None)
    use_rate = rate if rate is not None else (preset.rate if preset else None)
    src = Provenance(path=where, notes=(f"format {fmt}",) if fmt else ())

    def build(table: NDArray, names_spec, w: str, r: float | None, **kw) -> Demonstration:
        names = (
            parse_columns(names_spec, table.shape[1], w)
            if names_spec is not None
            else _auto_names(table.shape[1], w)
        )
        return demo_from_columns(
            table, names, where=w, rate=r, source=Provenance(path=w, notes=src.notes), **kw
        )

    if arrays is None:  # text
        data, header = _read_text(p)
        if spec is None and header is not None:
            spec = _header_names(header)
        if fmt == "sturm" and spec is None and data.shape[1] == 9:
            spec = "x y z qx qy qz qw _ _"
        return [build(data, spec, where, use_rate)]
    if fmt == "hrl_pr2":
        ee = np.asarray(arrays["ee_list"], dtype=np.float64)
        table, names = ee, ["x", "y", "z"]
        if "f_list_ati" in arrays:
            table = np.concatenate([ee, np.asarray(arrays["f_list_ati"], np.float64)], axis=1)
            names += ["fx", "fy", "fz"]
        return [
            demo_from_columns(
                table,
                names,
                where=where,
                rate=use_rate,
                source=Provenance(
                    path=where,
                    notes=src.notes + ("wrench = f_list_ati force; torque not recorded (0)",),
                ),
                force_only=True,
            )
        ]
    if fmt == "lasa":
        cells = np.asarray(arrays["data"]).reshape(-1)
        dt = _mat_dt(arrays)
        r = rate if rate is not None else (1.0 / dt if dt else use_rate)
        return [
            build(np.asarray(c, np.float64).T, spec, f"{where}[{i}]", r)
            for i, c in enumerate(cells)
        ]
    if fmt == "figueroa":
        cells = np.asarray(arrays["proc_data"]).reshape(-1)
        out = []
        for i, s in enumerate(cells):
            dt = _mat_dt(arrays, s)
            r = rate if rate is not None else (1.0 / dt if dt else use_rate)
            X = np.asarray(s["X"]).item() if np.asarray(s["X"]).dtype == object else s["X"]
            out.append(build(np.asarray(X, np.float64).T, spec, f"{where}[{i}]", r))
        return out
    if fmt == "niekum":
        name = key or "traj1"
        if name not in arrays:
            raise ArgumentError(f"{where}: no array {name!r}; arrays: {', '.join(sorted(arrays))}")
        return [build(np.asarray(arrays[name], np.float64), spec, f"{where}[{name}]", use_rate)]
    # generic .npz / .npy / .mat, and andps
    if key is None:
        two_d = [
            k
            for k, v in arrays.items()
            if np.asarray(v).ndim == 2 and np.asarray(v).dtype.kind == "f"
        ]
        if len(two_d) != 1:
            raise ArgumentError(
                f"{where}: choose the array with --key NAME (key=...); 2-D float arrays: "
                f"{', '.join(sorted(two_d)) or 'none'}"
            )
        key = two_d[0]
    if key not in arrays:
        raise ArgumentError(f"{where}: no array {key!r}; arrays: {', '.join(sorted(arrays))}")
    table = np.asarray(arrays[key], dtype=np.float64)
    if table.ndim != 2:
        raise DataError(f"{where}: array {key!r} has shape {table.shape}; expected (N, C)")
    if fmt == "andps":
        pos = table[:, 3:6]
        cuts = np.flatnonzero(np.linalg.norm(np.diff(pos, axis=0), axis=1) > 0.05) + 1
        parts = np.split(table, cuts)
        return [build(part, spec, f"{where}[{i}]", use_rate) for i, part in enumerate(parts)]
    return [build(table, spec, where, use_rate)]


def load_table(
    path: str | os.PathLike[str],
    *,
    columns: str | Sequence[str] | None = None,
    rate: float | None = None,
    format: str | None = None,  # noqa: A002
    key: str | None = None,
    index: int | None = None,
) -> Demonstration:
    """One demonstration from a table file (see :func:`load_tables`).

    ``index`` selects one demonstration of a multi-demonstration file; without it such a
    file raises :class:`~sctlearn.errors.ArgumentError` (use :func:`load_tables`).
    """
    demos = load_tables(path, columns=columns, rate=rate, format=format, key=key)
    if index is not None:
        if not -len(demos) <= index < len(demos):
            raise ArgumentError(
                f"{path}: index {index} out of range ({plural(len(demos), 'demo')})"
            )
        return demos[index]
    if len(demos) != 1:
        raise ArgumentError(
            f"{path}: file holds {len(demos)} demonstrations; load them all "
            "with load_demonstrations / load_tables, or pick one with index="
        )
    return demos[0]
