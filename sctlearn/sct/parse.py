"""Skill files, pass 1: every field of one YAML mapping → the dataclasses of
:mod:`~sctlearn.sct.model` (types, ranges, expressions), with path-qualified issues; and
:func:`resolve_skill_path` (a path or a bundled skill name → file).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from sctlearn.errors import InputFileError
from sctlearn.sct._issues import Issues
from sctlearn.sct.adaptation import parse_adaptation
from sctlearn.sct.expr import ExpressionError, parse_mapping_row
from sctlearn.sct.frames import FrameSpec, parse_frame
from sctlearn.sct.model import (
    DISTANCE_FUNCTIONS,
    FUNCTIONAL_CONSTRAINTS,
    FUNCTIONAL_MAPPINGS,
    KNOWN_PARAMETERS,
    MAX_K_ROT,
    MAX_K_TRANS,
    PROJECTIONS,
    TORQUE_LEVELS,
    VELOCITY_LIMIT_MODES,
    ActiveConstraint,
    DistanceScaling,
    InputMapping,
    KMPScaling,
    Predicate,
    State,
    Transition,
)
from sctlearn.sct.odb import library_dir
from sctlearn.sct.refs import Attribute

__all__ = ["resolve_skill_path"]

T = TypeVar("T")

_SKILL_KEYS = {
    "schema_version",
    "name",
    "description",
    "entities",
    "parameters",
    "start",
    "states",
    "correction",
    "task",
}
_STATE_KEYS = {
    "parameters",
    "input_mapping",
    "active_constraints",
    "transitions",
    "import_state",
    "import_skill",
    "description",
    "adaptation",
}
_TRANSITION_KEYS = {"to", "predicates", "from"}
_IM_KEYS = {
    "mapping",
    "frame",
    "reference",
    "scale",
    "deadzone",
    "distance_scaling",
    "function",
    "gain",
    "target",
    "kmp",
}
_AC_DOF_KEYS = {"mapping", "reference", "frame"}
_AC_MODEL_KEYS = {"name", "frame", "kwargs", "projection", "reference"}
_AC_FUNC_KEYS = {"function", "frame", "target", "distance", "angle"}
_AC_KMP_KEYS = {"model", "frame", "reference", "std_threshold"}
_IM_KMP_KEYS = {"model", "reference", "lambda_min", "std_threshold"}


# --------------------------------------------------------------------------- parsing helpers


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _num(
    v: Any,
    path: str,
    issues: Issues,
    *,
    positive: bool = False,
    nonneg: bool = False,
    finite: bool = False,
    maximum: float | None = None,
) -> float | None:
    if isinstance(v, str):
        try:
            v = float(v)
        except ValueError:
            pass
    if not _is_num(v) or math.isnan(float(v)):
        issues.error(path, f"expected a number, got {v!r}")
        return None
    x = float(v)
    if positive and not x > 0:
        issues.error(path, f"must be > 0, got {v!r}")
        return None
    if nonneg and x < 0:
        issues.error(path, f"must be >= 0, got {v!r}")
        return None
    if (finite or maximum is not None) and not math.isfinite(x):
        issues.error(path, f"must be finite, got {v!r}")
        return None
    if maximum is not None and x > maximum:
        issues.error(path, f"must be <= {maximum:g}, got {v!r}")
        return None
    return x


def _range(v: Any, path: str, issues: Issues) -> tuple[float, float] | None:
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        issues.error(path, f"expected [lo, hi], got {v!r}")
        return None
    lo = _num(_inf(v[0]), f"{path}[0]", issues)
    hi = _num(_inf(v[1]), f"{path}[1]", issues)
    if lo is None or hi is None:
        return None
    if lo > hi:
        issues.error(path, f"lo > hi in range [{lo:g}, {hi:g}]")
        return None
    return (lo, hi)


def _inf(v: Any) -> Any:
    if isinstance(v, str) and v.strip().lower() in (
        "inf",
        "+inf",
        ".inf",
        "-inf",
        "-.inf",
        "infinity",
        "-infinity",
    ):
        return -math.inf if v.strip().startswith("-") else math.inf
    return v


def _unknown_keys(d: dict[str, Any], valid: set[str], path: str, issues: Issues, what: str) -> None:
    for k in d:
        if k not in valid:
            issues.error(f"{path}.{k}", f"unknown {what} key (valid: {', '.join(sorted(valid))})")


def _frame(v: Any, path: str, issues: Issues) -> FrameSpec | None:
    return parse_frame(v, path, issues)


# --------------------------------------------------------------------------- parse one file


def _parse_predicate(p: Any, path: str, issues: Issues) -> Predicate | None:
    if not isinstance(p, dict) or len(p) != 1:
        issues.error(
            path, "a predicate is one of {trigger: true}, {timeout: SECONDS}, {aux_fct: {...}}"
        )
        return None
    ((key, val),) = p.items()
    if key == "trigger":
        if not isinstance(val, bool):
            issues.error(f"{path}.trigger", f"expected true or false, got {val!r}")
            return None
        return Predicate("trigger", trigger=val)
    if key == "timeout":
        t = _num(val, f"{path}.timeout", issues, nonneg=True)
        return Predicate("timeout", timeout=t) if t is not None else None
    if key != "aux_fct":
        issues.error(f"{path}.{key}", "unknown predicate (valid: trigger, timeout, aux_fct)")
        return None
    path = f"{path}.aux_fct"
    if not isinstance(val, dict):
        issues.error(path, "expected a mapping")
        return None
    weights = None
    if "mapping" in val:
        m = val["mapping"]
        if not isinstance(m, list) or len(m) != 6 or not all(_is_num(x) for x in m):
            n = len(m) if isinstance(m, list) else "?"
            issues.error(
                f"{path}.mapping",
                f"expected 6 numeric weights [x, y, z, rx, ry, rz], got {n} entries"
                if isinstance(m, list)
                else f"expected 6 numeric weights, got {m!r}",
            )
        elif not all(math.isfinite(float(x)) for x in m):
            issues.error(f"{path}.mapping", f"weights must be finite, got {m!r}")
        elif "wrench" not in val and any(float(x) < 0 for x in m):
            # a distance is a weighted norm: a negative weight has no meaning (and no root)
            issues.error(f"{path}.mapping", f"distance weights must be >= 0, got {m!r}")
        else:
            weights = tuple(float(x) for x in m)
    if "range" not in val:
        issues.error(path, "aux_fct needs a 'range' [lo, hi] (the predicate holds outside it)")
        rng = None
    else:
        rng = _range(val["range"], f"{path}.range", issues)
    if "wrench" in val:
        _unknown_keys(
            val, {"wrench", "frame", "relative", "mapping", "range"}, path, issues, "wrench aux_fct"
        )
        if val["wrench"] != "EE":
            issues.error(f"{path}.wrench", f"only 'EE' is supported, got {val['wrench']!r}")
        wf = _frame(val["frame"], f"{path}.frame", issues) if "frame" in val else None
        rel = val.get("relative", False)
        if rel not in (False, None, "start_of_state", True):
            issues.error(f"{path}.relative", f"expected 'start_of_state', got {rel!r}")
        if weights is None and "mapping" not in val:
            issues.error(f"{path}.mapping", "a wrench aux_fct needs 6 weights")
        if rng is None or weights is None:
            return None
        return Predicate("wrench", weights=weights, range=rng, wrench_frame=wf, relative=bool(rel))
    _unknown_keys(
        val, {"frame", "reference", "function", "mapping", "range"}, path, issues, "aux_fct"
    )
    fn = val.get("function", "EuclideanDistance")
    if fn not in DISTANCE_FUNCTIONS:
        issues.error(
            f"{path}.function", f"unknown function {fn!r} (valid: {', '.join(DISTANCE_FUNCTIONS)})"
        )
    for req in ("frame", "reference"):
        if req not in val:
            issues.error(path, f"aux_fct needs '{req}'")
    fr = _frame(val["frame"], f"{path}.frame", issues) if "frame" in val else None
    ref = _frame(val["reference"], f"{path}.reference", issues) if "reference" in val else None
    if fr is None or ref is None or rng is None or fn not in DISTANCE_FUNCTIONS:
        return None
    return Predicate(
        "distance",
        frame=fr,
        reference=ref,
        function=fn,
        weights=weights or Predicate.weights,
        range=rng,
    )


def _parse_transition(t: Any, path: str, issues: Issues) -> Transition | None:
    if not isinstance(t, dict):
        issues.error(path, "expected {to: STATE, predicates: [...]}")
        return None
    _unknown_keys(t, _TRANSITION_KEYS, path, issues, "transition")
    to = t.get("to")
    if not isinstance(to, str) or not to:
        issues.error(f"{path}.to", f"expected a state name, got {to!r}")
        return None
    preds_raw = t.get("predicates")
    if not isinstance(preds_raw, list) or not preds_raw:
        issues.error(f"{path}.predicates", "expected a non-empty list of predicates")
        return None
    preds = []
    for i, p in enumerate(preds_raw):
        pr = _parse_predicate(p, f"{path}.predicates[{i}]", issues)
        if pr is not None:
            preds.append(pr)
    frm = t.get("from")
    frm_t = None
    if frm is not None:
        frm_t = (frm,) if isinstance(frm, str) else tuple(frm) if isinstance(frm, list) else None
        if frm_t is None or not all(isinstance(x, str) for x in frm_t):
            issues.error(f"{path}.from", "expected a sub-state name or a list of them")
            frm_t = None
    return Transition(to, tuple(preds), frm_t, path)


def _parse_input_mapping(m: Any, path: str, issues: Issues) -> InputMapping | None:
    if not isinstance(m, dict):
        issues.error(path, "expected {mapping: [x, y, z, rx, ry, rz], ...}")
        return None
    _unknown_keys(m, _IM_KEYS, path, issues, "input mapping")
    kw: dict[str, Any] = {"raw": m}
    fn = m.get("function")
    if fn is not None:
        if fn not in FUNCTIONAL_MAPPINGS:
            issues.error(
                f"{path}.function",
                f"unknown input mapping function {fn!r} (valid: {', '.join(FUNCTIONAL_MAPPINGS)})",
            )
            return None
        kw["kind"] = fn
        if "frame" not in m:
            issues.error(path, "the pour mapping needs a 'frame' whose X axis points at the target")
    elif "mapping" not in m:
        issues.error(path, "input mapping needs 'mapping' (or 'function')")
        return None
    else:
        try:
            kw["matrix"] = parse_mapping_row(m["mapping"])
        except ExpressionError as exc:
            issues.error(f"{path}.mapping", str(exc))
            return None
    if "frame" in m:
        f = _frame(m["frame"], f"{path}.frame", issues)
        if f is None:
            return None
        kw["frame"] = f
    if "target" in m:
        tg = _frame(m["target"], f"{path}.target", issues)
        if tg is not None:
            kw["target"] = tg
    if "reference" in m:
        r = m["reference"]
        if r not in ("user", "local", "world"):
            issues.error(f"{path}.reference", f"expected user, local or world, got {r!r}")
        else:
            kw["reference"] = r
    for key in ("scale", "gain"):
        if key in m:
            v = _num(m[key], f"{path}.{key}", issues)
            if v is not None:
                kw[key] = v
    if "deadzone" in m:
        v = _num(m["deadzone"], f"{path}.deadzone", issues, nonneg=True)
        if v is not None and v >= 1:
            issues.error(f"{path}.deadzone", f"must be < 1, got {v:g}")
        elif v is not None:
            kw["deadzone"] = v
    if "distance_scaling" in m:
        d = m["distance_scaling"]
        p = f"{path}.distance_scaling"
        if not isinstance(d, dict) or not {"reference", "distance", "scale"} <= set(d):
            issues.error(p, "expected {reference: FRAME, distance: [d0, d1], scale: [s0, s1]}")
        else:
            _unknown_keys(d, {"reference", "distance", "scale"}, p, issues, "distance_scaling")
            ref = _frame(d["reference"], f"{p}.reference", issues)
            dr = _range(d["distance"], f"{p}.distance", issues)
            sc = d["scale"]
            ok = isinstance(sc, list) and len(sc) == 2 and all(_is_num(x) and x >= 0 for x in sc)
            if not ok:
                issues.error(f"{p}.scale", f"expected [s0, s1] with s >= 0, got {sc!r}")
            if ref and dr and ok:
                kw["distance_scaling"] = DistanceScaling(ref, dr, (float(sc[0]), float(sc[1])))
    if "kmp" in m:
        if fn is not None:
            issues.error(f"{path}.kmp", "KMP scaling applies to linear mappings, not 'function'")
        else:
            ks = _parse_kmp_scaling(m["kmp"], f"{path}.kmp", issues)
            if ks is None:
                return None
            kw["kmp"] = ks
    return InputMapping(**kw)


def _parse_kmp_scaling(d: Any, p: str, issues: Issues) -> KMPScaling | None:
    """``kmp: {model: FILE.kmp.npz, reference: FRAME, lambda_min: 0.2, std_threshold: c}``."""
    expected = "{model: FILE.kmp.npz, reference: FRAME, lambda_min: L}"
    model = _kmp_model(d, p, issues, _IM_KMP_KEYS, "kmp input mapping", expected)
    if model is None:
        return None
    ref = _frame(d["reference"], f"{p}.reference", issues) if "reference" in d else None
    lam = _optional_num(d, "lambda_min", p, issues, 0.2, nonneg=True, maximum=1.0)
    if lam is _INVALID:
        return None
    c_std = _optional_num(d, "std_threshold", p, issues, positive=True, finite=True)
    if c_std is _INVALID or ("reference" in d and ref is None):
        return None
    return KMPScaling(model, ref, lam, c_std, model)


#: What :func:`_optional_num` returns for a value that fails its checks (error recorded).
_INVALID: Any = object()


def _optional_num(
    d: dict[str, Any], key: str, p: str, issues: Issues, default: Any = None, **checks: Any
) -> Any:
    """``d[key]`` checked by :func:`_num` (``checks``), ``default`` when the key is absent,
    :data:`_INVALID` when the value fails (the error is in ``issues``)."""
    if key not in d:
        return default
    v = _num(d[key], f"{p}.{key}", issues, **checks)
    return _INVALID if v is None else v


def _kmp_model(
    e: Any, p: str, issues: Issues, keys: set[str], what: str, expected: str
) -> str | None:
    """The ``model`` file of a ``kmp:`` entry, kept as written (the loader resolves it against
    the skill file's folder), once the entry is a mapping of known keys; None (error recorded)
    otherwise."""
    if not isinstance(e, dict):
        issues.error(p, f"expected {expected}")
        return None
    _unknown_keys(e, keys, p, issues, what)
    model = e.get("model")
    if isinstance(model, str) and model.strip():
        return model
    issues.error(f"{p}.model", f"expected the path of a *.kmp.npz model file, got {model!r}")
    return None


def _parse_dof_entry(v: Any, path: str, issues: Issues) -> Any:
    if isinstance(v, str) and v.strip().lower() == "x":
        return None
    if isinstance(v, list):
        r = _range(v, path, issues)
        return r
    x = _num(v, path, issues, finite=True)  # a fixed coordinate: m or rad
    return x


def _parse_kwarg(v: Any, path: str, issues: Issues) -> Any:
    if isinstance(v, dict):
        if "origin_frame" in v:
            return _frame(v, path, issues)
        if set(v) == {"attribute"}:
            a = v["attribute"]
            if not isinstance(a, str) or "." not in a:
                issues.error(f"{path}.attribute", f"expected 'entity.attribute_name', got {a!r}")
                return None
            return Attribute.parse(a)
        issues.error(
            path,
            "expected a number, a list, a frame {origin_frame: ...} or {attribute: entity.name}",
        )
        return None
    if isinstance(v, list):
        vals = [_inf(x) for x in v]
        if not all(_is_num(x) for x in vals):
            issues.error(path, f"expected a list of numbers, got {v!r}")
            return None
        return tuple(float(x) for x in vals)
    if isinstance(v, str):
        return _inf(v)
    return v


def _parse_active_constraint(c: Any, path: str, issues: Issues) -> ActiveConstraint | None:
    if not isinstance(c, dict):
        issues.error(path, "expected a DoF-fixing {mapping: [...]} or {explicit_model: {...}}")
        return None
    if "kmp" in c:
        return _parse_kmp_constraint(c, path, issues)
    if "explicit_model" in c:
        _unknown_keys(c, {"explicit_model"}, path, issues, "active constraint")
        e = c["explicit_model"]
        p = f"{path}.explicit_model"
        if not isinstance(e, dict):
            issues.error(p, "expected {name, frame, kwargs, projection}")
            return None
        _unknown_keys(e, _AC_MODEL_KEYS, p, issues, "explicit_model")
        name = e.get("name")
        if not isinstance(name, str):
            issues.error(f"{p}.name", f"expected a model name, got {name!r}")
            return None
        frame = _frame(e.get("frame", "EE"), f"{p}.frame", issues)
        proj = e.get("projection")
        if proj is not None and proj not in PROJECTIONS:
            issues.error(
                f"{p}.projection", f"expected one of {', '.join(PROJECTIONS)}, got {proj!r}"
            )
            proj = None
        kwargs_raw = e.get("kwargs", {}) or {}
        if not isinstance(kwargs_raw, dict):
            issues.error(f"{p}.kwargs", "expected a mapping")
            kwargs_raw = {}
        kwargs = {str(k): _parse_kwarg(v, f"{p}.kwargs.{k}", issues) for k, v in kwargs_raw.items()}
        ref = _frame(e["reference"], f"{p}.reference", issues) if "reference" in e else None
        if frame is None:
            return None
        return ActiveConstraint(
            "model",
            frame=frame,
            reference=ref,
            model=name,
            kwargs=kwargs,
            projection=proj,
            raw=c,
        )
    if "function" in c:
        _unknown_keys(c, _AC_FUNC_KEYS, path, issues, "functional constraint")
        fn = c["function"]
        if fn not in FUNCTIONAL_CONSTRAINTS:
            issues.error(
                f"{path}.function",
                f"unknown constraint function {fn!r} (valid: {', '.join(FUNCTIONAL_CONSTRAINTS)})",
            )
            return None
        frame = _frame(c.get("frame", "EE"), f"{path}.frame", issues)
        if "target" not in c:
            issues.error(path, "tilt_towards needs a 'target' frame")
            return None
        target = _frame(c["target"], f"{path}.target", issues)
        dist = _range(c.get("distance", [0.0, 1.0]), f"{path}.distance", issues)
        ang = c.get("angle", [0.0, 0.0])
        if (
            not isinstance(ang, list)
            or len(ang) != 2
            or not all(_is_num(a) and abs(float(a)) <= math.pi for a in ang)
        ):
            issues.error(
                f"{path}.angle",
                f"expected [angle at d0, angle at d1] in rad, each in [-pi, pi], got {ang!r}",
            )
            return None
        if frame is None or target is None or dist is None:
            return None
        return ActiveConstraint(
            "tilt_towards",
            frame=frame,
            target=target,
            distance=dist,
            angle=(float(ang[0]), float(ang[1])),
            raw=c,
        )
    if "mapping" not in c:
        issues.error(
            path,
            "expected a DoF-fixing {mapping: [...]}, {explicit_model: {...}} or {function: ...}",
        )
        return None
    _unknown_keys(c, _AC_DOF_KEYS, path, issues, "DoF-fixing constraint")
    m = c["mapping"]
    if not isinstance(m, list) or len(m) != 6:
        n = len(m) if isinstance(m, list) else type(m).__name__
        issues.error(
            f"{path}.mapping", f"expected 6 entries [x, y, z, rx, ry, rz] (x = free), got {n}"
        )
        return None
    fixed = tuple(_parse_dof_entry(v, f"{path}.mapping[{i}]", issues) for i, v in enumerate(m))
    ref = _frame(c["reference"], f"{path}.reference", issues) if "reference" in c else None
    frame = _frame(c.get("frame", "EE"), f"{path}.frame", issues)
    if frame is None:
        return None
    return ActiveConstraint("dof", frame=frame, reference=ref, fixed=fixed, raw=c)


def _parse_kmp_constraint(c: dict[str, Any], path: str, issues: Issues) -> ActiveConstraint | None:
    """``{kmp: {model: FILE.kmp.npz, frame: F, reference: R, std_threshold: c}}`` (§7.3.1).

    ``model`` is kept as written; the loader resolves it against the skill file's folder
    (:attr:`ActiveConstraint.model_file`).
    """
    _unknown_keys(c, {"kmp"}, path, issues, "active constraint")
    e, p = c["kmp"], f"{path}.kmp"
    expected = "{model: FILE.kmp.npz, frame: FRAME, reference: FRAME}"
    model = _kmp_model(e, p, issues, _AC_KMP_KEYS, "kmp constraint", expected)
    if model is None:
        return None
    frame = _frame(e.get("frame", "EE"), f"{p}.frame", issues)
    ref = _frame(e["reference"], f"{p}.reference", issues) if "reference" in e else None
    c_std = _optional_num(e, "std_threshold", p, issues, positive=True, finite=True)
    if c_std is _INVALID or frame is None or ("reference" in e and ref is None):
        return None
    return ActiveConstraint(
        "kmp", frame=frame, reference=ref, model=model, model_file=model, std_threshold=c_std, raw=c
    )


def _parse_parameters(p: Any, path: str, issues: Issues) -> dict[str, Any]:
    if p is None:
        return {}
    if not isinstance(p, dict):
        issues.error(path, "expected a mapping")
        return {}
    out = dict(p)
    for k, top in (("k_trans", MAX_K_TRANS), ("k_rot", MAX_K_ROT)):
        if k in p:
            v = _num(p[k], f"{path}.{k}", issues, positive=True, maximum=top)
            if v is not None:
                out[k] = v
    if "interpolator_transition_threshold" in p:
        v = p["interpolator_transition_threshold"]
        if v is not None:
            x = _num(_inf(v), f"{path}.interpolator_transition_threshold", issues, nonneg=True)
            if x is not None:
                out["interpolator_transition_threshold"] = x
    for k in p:
        if k not in KNOWN_PARAMETERS:
            close = difflib.get_close_matches(str(k), KNOWN_PARAMETERS, n=1, cutoff=0.8)
            if close:
                issues.warn(f"{path}.{k}", f"unknown parameter (did you mean {close[0]!r}?)")
    if "velocity_limit_mode" in p and p["velocity_limit_mode"] not in VELOCITY_LIMIT_MODES:
        issues.error(
            f"{path}.velocity_limit_mode",
            f"expected one of {', '.join(VELOCITY_LIMIT_MODES)}, got {p['velocity_limit_mode']!r}",
        )
    if "torque_safety_level" in p and p["torque_safety_level"] not in TORQUE_LEVELS:
        issues.error(
            f"{path}.torque_safety_level",
            f"expected one of {', '.join(TORQUE_LEVELS)}, got {p['torque_safety_level']!r}",
        )
    if "EE_config" in p:
        e = p["EE_config"]
        if (
            not isinstance(e, dict)
            or set(e) != {"entity", "config_name"}
            or not all(isinstance(v, str) for v in e.values())
        ):
            issues.error(f"{path}.EE_config", "expected {entity: NAME, config_name: NAME}")
    if "max_force" in p:
        mf = p["max_force"]
        if not isinstance(mf, dict) or not set(mf) <= {"x", "y", "z"}:
            issues.error(
                f"{path}.max_force", "expected {x: [lo, hi], y: [lo, hi], z: [lo, hi]} in N"
            )
        else:
            walls = {}
            for ax, r in mf.items():
                rr = _range(r, f"{path}.max_force.{ax}", issues)
                if rr is not None:
                    walls[ax] = rr
            out["max_force"] = walls
    return out


def _parse_list(
    raw: Any, path: str, issues: Issues, parse: Callable[[Any, str, Issues], T | None]
) -> tuple[T, ...]:
    """Each item of a list of a state (``path[i]``) parsed by ``parse``; items it rejects (it
    recorded why in ``issues``) are left out. An empty value is an empty list; another
    non-list is an error."""
    raw = raw or []
    if not isinstance(raw, list):
        issues.error(path, "expected a list")
        raw = []
    return tuple(
        x for i, v in enumerate(raw) if (x := parse(v, f"{path}[{i}]", issues)) is not None
    )


def _parse_state(name: str, s: Any, path: str, issues: Issues) -> State | None:
    if s is None:
        s = {}
    if not isinstance(s, dict):
        issues.error(
            path, "expected a mapping (parameters, input_mapping, active_constraints, transitions)"
        )
        return None
    _unknown_keys(s, _STATE_KEYS, path, issues, "state")
    params = _parse_parameters(s.get("parameters"), f"{path}.parameters", issues)
    ims: tuple[InputMapping, ...] | None = None
    if "input_mapping" in s:
        ims = _parse_list(s["input_mapping"], f"{path}.input_mapping", issues, _parse_input_mapping)
    acs = _parse_list(
        s.get("active_constraints"), f"{path}.active_constraints", issues, _parse_active_constraint
    )
    trs = _parse_list(s.get("transitions"), f"{path}.transitions", issues, _parse_transition)
    imp_state = None
    if "import_state" in s:
        v = s["import_state"]
        if isinstance(v, str):
            imp_state = (None, v)
        elif (
            isinstance(v, dict)
            and set(v) == {"skill", "state"}
            and all(isinstance(x, str) for x in v.values())
        ):
            imp_state = (v["skill"], v["state"])
        else:
            issues.error(f"{path}.import_state", "expected STATE or {skill: SKILL, state: STATE}")
    imp_skill = None
    if "import_skill" in s:
        v = s["import_skill"]
        if isinstance(v, str):
            imp_skill = (v, {})
        elif (
            isinstance(v, dict)
            and "skill" in v
            and set(v) <= {"skill", "entities"}
            and isinstance(v.get("entities", {}), dict)
        ):
            imp_skill = (
                str(v["skill"]),
                {str(a): str(b) for a, b in (v.get("entities") or {}).items()},
            )
        else:
            issues.error(
                f"{path}.import_skill", "expected SKILL or {skill: SKILL, entities: {sub: mine}}"
            )
    if imp_state and imp_skill:
        issues.error(path, "a state cannot have both import_state and import_skill")
    adapt = parse_adaptation(s.get("adaptation"), f"{path}.adaptation", issues)
    return State(
        name,
        params,
        ims,
        acs,
        trs,
        imp_state,
        imp_skill,
        str(s.get("description", "")),
        path,
        adaptation=adapt,
    )


def resolve_skill_path(ref: str | Path, base_dir: Path | None = None) -> Path:
    """Path of a skill given as a path or a bare name (``approach`` → ``library/skills/…``).

    Names are looked up next to the importing file first (``base_dir``), then in the bundled
    library.
    """
    p = Path(ref)
    if p.suffix in (".yaml", ".yml") or p.is_file():
        if not p.is_absolute() and base_dir is not None and (base_dir / p).is_file():
            return base_dir / p
        return p
    dirs = ([base_dir] if base_dir is not None else []) + [library_dir() / "skills"]
    for d in dirs:
        for ext in (".yaml", ".yml"):
            cand = d / f"{ref}{ext}"
            if cand.is_file():
                return cand
    raise InputFileError(
        f"skill {str(ref)!r} not found (looked in {', '.join(str(d) for d in dirs)})"
    )
