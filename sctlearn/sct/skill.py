"""Skill files: YAML → dataclasses, hierarchical import flattening (§4.4.3), validation.

The format is the one of ``SPEC.md`` ("SCT skill files"), after thesis listings 4.1–4.5. Loading
runs in three passes, each recording path-qualified issues (``states.approach.transitions[0].to:
unknown state 'pul'``):

1. **parse** every field of the file into the dataclasses below (types, ranges, expressions);
2. **flatten** ``import_state`` / ``import_skill`` exactly as §4.4.3 (see :func:`flatten rules
   <_Loader.flatten>`), resolving transition targets;
3. **check** the flattened machine: reachability from ``start``, a path to ``exit`` from every
   state, frames / entities / object-database configs, constraint models and their keyword
   arguments, and (as warnings) transition pairs A→B, B→A that can hold at once (§4.4.2).

Flattening rules (§4.4.3):

* ``import_state: {skill: S, state: X}`` (or ``import_state: X`` for a state of the same skill)
  adopts X as defaults: the importing state's parameters override X's key by key, its input
  mapping (when given) replaces X's, its active constraints are layered after X's; X's
  transitions are not imported.
* ``import_skill: S`` (or ``{skill: S, entities: {sub_entity: my_entity}}``) in state A replaces A
  by one state ``A.s`` per state ``s`` of S, each built as if ``s`` were state-imported into A.
  The transitions of ``s`` come first, renamed into ``A.*``; then A's own transitions (all of
  them, or those whose ``from:`` names ``s``) are appended to every ``A.s``. A transition of S to
  ``exit`` goes to a state ``A.exit`` made of A's own definition and transitions. Transitions to
  ``A`` (and ``start: A``) go to ``A.<start of S>``. S's skill-level parameters travel with its
  states as their lowest-priority defaults, unless the importing skill sets them skill-wide.
  A transition of A with ``from: exit`` applies only to ``A.exit``.
"""

from __future__ import annotations

import difflib
import inspect
import math
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from sctlearn.errors import (
    InputFileError,
    ModelError,
    ObjectDatabaseError,
    SkillError,
    SkillWarning,
)
from sctlearn.sct._issues import Issue, Issues
from sctlearn.sct.expr import ExpressionError, parse_mapping_row
from sctlearn.sct.frames import AXES, EE_VARIANTS, WORLD_NAMES, FrameSpec, parse_frame, split_name
from sctlearn.sct.odb import ObjectDatabase, library_dir, read_text, yaml_error_message

__all__ = [
    "SCHEMA_VERSION",
    "DEFAULT_PARAMETERS",
    "EntitySpec",
    "Predicate",
    "Transition",
    "DistanceScaling",
    "InputMapping",
    "ActiveConstraint",
    "State",
    "Skill",
    "load_skill",
    "check_skill",
    "resolve_skill_path",
]

SCHEMA_VERSION = 1

#: Defaults of the parameters the runtime interprets (SPEC "Reference parameters").
DEFAULT_PARAMETERS: dict[str, Any] = {
    "k_trans": 0.1,  # m/s, eq. 3.7
    "k_rot": 0.5,  # rad/s
    "interpolator_transition_threshold": 0.01,  # Dist (eq. 6.1), §4.4.4.1
    "torque_safety_level": "default",
}
TORQUE_LEVELS = ("low", "default", "high")
VELOCITY_LIMIT_MODES = ("independent", "synchronized")
#: Parameters the runtime interprets (others pass through to the robot unchanged).
KNOWN_PARAMETERS = (
    "k_trans",
    "k_rot",
    "interpolator_transition_threshold",
    "torque_safety_level",
    "EE_config",
    "max_force",
    "velocity_limit_mode",
)
DISTANCE_FUNCTIONS = ("EuclideanDistance", "Displacement", "TiltAngle")
PROJECTIONS = ("surface", "inside", "outside")
FUNCTIONAL_MAPPINGS = ("pour",)
FUNCTIONAL_CONSTRAINTS = ("tilt_towards",)

_SKILL_KEYS = {
    "schema_version",
    "name",
    "description",
    "entities",
    "parameters",
    "start",
    "states",
    "correction",
}
_STATE_KEYS = {
    "parameters",
    "input_mapping",
    "active_constraints",
    "transitions",
    "import_state",
    "import_skill",
    "description",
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
}
_AC_DOF_KEYS = {"mapping", "reference", "frame"}
_AC_MODEL_KEYS = {"name", "frame", "kwargs", "projection", "reference"}
_AC_FUNC_KEYS = {"function", "frame", "target", "distance", "angle"}


# --------------------------------------------------------------------------- dataclasses


@dataclass(frozen=True)
class EntitySpec:
    """An abstract object the skill refers to (``target``, ``grasped``), bound at instantiation.

    ``attached`` entities are held by the end-effector: their frames follow E_SCT (by default
    the entity named ``grasped`` is attached).
    """

    name: str
    cls: str | None = None
    attached: bool = False


@dataclass(frozen=True)
class Predicate:
    """One transition predicate (§4.4.2). Range predicates hold when the value is OUTSIDE ``range``.

    ``kind`` is ``trigger`` (the user trigger's rising edge), ``timeout`` (seconds since entering
    the state), ``distance`` (an ``aux_fct`` between ``frame`` and ``reference``: ``function`` of
    the reference-frame coordinates [dx, dy, dz, rx, ry, rz] weighted by ``weights``) or
    ``wrench`` (``weights · wrench`` in ``wrench_frame``, minus its value on entering the state
    when ``relative``).
    """

    kind: str
    trigger: bool = True
    timeout: float = 0.0
    frame: FrameSpec | None = None
    reference: FrameSpec | None = None
    function: str = "EuclideanDistance"
    weights: tuple[float, ...] = (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
    range: tuple[float, float] = (-math.inf, math.inf)
    wrench_frame: FrameSpec | None = None
    relative: bool = False

    def to_yaml(self) -> dict[str, Any]:
        """The predicate as written in a skill file."""
        if self.kind == "trigger":
            return {"trigger": self.trigger}
        if self.kind == "timeout":
            return {"timeout": self.timeout}
        rng = [_inf_out(x) for x in self.range]
        if self.kind == "wrench":
            d: dict[str, Any] = {"wrench": "EE"}
            if self.wrench_frame is not None:
                d["frame"] = self.wrench_frame.to_yaml()
            if self.relative:
                d["relative"] = "start_of_state"
            d.update(mapping=list(self.weights), range=rng)
            return {"aux_fct": d}
        return {
            "aux_fct": {
                "frame": self.frame.to_yaml() if self.frame else "EE",
                "reference": self.reference.to_yaml() if self.reference else "world",
                "function": self.function,
                "mapping": list(self.weights),
                "range": rng,
            }
        }

    def label(self) -> str:
        """Short text for ``show``."""
        if self.kind == "trigger":
            return "trigger" if self.trigger else "no trigger"
        if self.kind == "timeout":
            return f"timeout {self.timeout:g} s"
        lo, hi = self.range
        w = ",".join(f"{x:g}" for x in self.weights)
        if self.kind == "wrench":
            fr = f" in {self.wrench_frame.label()}" if self.wrench_frame else ""
            rel = " rel. start" if self.relative else ""
            what = f"wrench[{w}]{fr}{rel}"
        else:
            fr_l = self.frame.label() if self.frame else "?"
            ref_l = self.reference.label() if self.reference else "?"
            what = f"{self.function}({fr_l}, {ref_l})[{w}]"
        return f"{what} ∉ [{lo:g}, {hi:g}]"


@dataclass(frozen=True)
class Transition:
    """``{to: STATE, predicates: [...]}``; all predicates must hold (AND)."""

    to: str
    predicates: tuple[Predicate, ...] = ()
    from_: tuple[str, ...] | None = None
    path: str = ""


@dataclass(frozen=True)
class DistanceScaling:
    """Command scale interpolated linearly from ``scale[0]`` at ``distance[0]`` to ``scale[1]`` at
    ``distance[1]`` (clamped), the distance being between the mapping's feature frame and
    ``reference`` (§4.2.2, finer motion close to an insertion point)."""

    reference: FrameSpec
    distance: tuple[float, float]
    scale: tuple[float, float]


@dataclass(frozen=True)
class InputMapping:
    """One input mapping (§4.2).

    Attributes
    ----------
    kind : str
        ``linear`` (a 6×3 matrix over ``tx, ty, tz``) or ``pour`` (§4.2.2: rotation about the
        feature frame's Y axis by ``gain·k_rot·dt·([u1, u2, 0] · x_F)``, where the feature frame's
        X axis points at the target).
        With ``target``, the pointing axis is the horizontal direction from the feature frame to
        the target (or, when right above it, the horizontal part of the feature's Z axis).
    matrix : ndarray (6, 3)
        Rows x, y, z, rx, ry, rz; translations are scaled by ``k_trans``, rotations by ``k_rot``.
    frame : FrameSpec
        Feature frame F of Algorithm 1 (default ``EE``).
    reference : str
        ``user`` (wheelchair frame, default), ``world``, or ``local`` (the feature frame).
    """

    kind: str = "linear"
    matrix: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, 3)))
    frame: FrameSpec = FrameSpec("EE")
    reference: str = "user"
    scale: float = 1.0
    deadzone: float = 0.0
    distance_scaling: DistanceScaling | None = None
    gain: float = 1.0
    target: FrameSpec | None = None
    raw: Any = None

    def label(self) -> str:
        if self.kind == "pour":
            return f"pour about {self.frame.label()} (gain {self.gain:g})"
        raw = self.raw.get("mapping") if isinstance(self.raw, dict) else None
        m = "[" + ", ".join(str(x) for x in raw) + "]" if raw is not None else "?"
        extra = [] if self.frame.is_simple_ee() else [f"frame {self.frame.label()}"]
        if self.reference != "user":
            extra.append(self.reference)
        if self.scale != 1.0:
            extra.append(f"scale {self.scale:g}")
        if self.deadzone:
            extra.append(f"deadzone {self.deadzone:g}")
        if self.distance_scaling:
            extra.append(f"distance-scaled to {self.distance_scaling.reference.label()}")
        return m + (f" ({'; '.join(extra)})" if extra else "")


@dataclass(frozen=True)
class ActiveConstraint:
    """One active constraint (§4.3).

    ``kind`` is ``dof`` (DoF fixing: ``fixed`` has per DoF None = free, a value, or a
    ``(lo, hi)`` range, in ``reference``), ``model`` (``explicit_model``: a registered
    :mod:`sctlearn.constraints` class ``model`` built from ``kwargs``, applied to the feature
    ``frame`` per Algorithm 2 with ``projection``) or ``tilt_towards`` (the feature frame's Z axis
    tilted towards ``target`` by an angle interpolated from the horizontal distance, Fig. 4.1).
    """

    kind: str
    frame: FrameSpec = FrameSpec("EE")
    reference: FrameSpec | None = None
    fixed: tuple[Any, ...] = ()
    model: str = ""
    kwargs: dict[str, Any] = field(default_factory=dict)
    projection: str | None = None
    target: FrameSpec | None = None
    distance: tuple[float, float] = (0.0, 1.0)
    angle: tuple[float, float] = (0.0, 0.0)
    raw: Any = None

    def label(self) -> str:
        fr = "" if self.frame.is_simple_ee() else f" on {self.frame.label()}"
        if self.kind == "dof":
            ent = ", ".join(
                "x" if v is None else (f"[{v[0]:g},{v[1]:g}]" if isinstance(v, tuple) else f"{v:g}")
                for v in self.fixed
            )
            ref = self.reference.label() if self.reference else "world"
            return f"fix [{ent}] in {ref}{fr}"
        if self.kind == "model":
            pr = f", {self.projection}" if self.projection else ""
            kw = ", ".join(f"{k}={_kwarg_label(v)}" for k, v in self.kwargs.items())
            ref = f" in {self.reference.label()}" if self.reference else ""
            return f"{self.model}({kw}){pr}{ref}{fr}"
        tg = self.target.label() if self.target else "?"
        (d0, d1), (a0, a1) = self.distance, self.angle
        return f"tilt towards {tg}: {a0:g} rad at {d0:g} m .. {a1:g} rad at {d1:g} m{fr}"


def _inf_out(x: float) -> float | str:
    if x == math.inf:
        return ".inf"
    if x == -math.inf:
        return "-.inf"
    return x


def _plain(obj: Any) -> Any:
    """Tuples → lists, infinities → '.inf' strings, recursively (for yaml.safe_dump)."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, float) and math.isinf(obj):
        return _inf_out(obj)
    return obj


def _kwarg_label(v: Any) -> str:
    if isinstance(v, FrameSpec):
        return v.label()
    if isinstance(v, tuple) and v and v[0] == "attribute":
        return str(v[1])
    if isinstance(v, tuple):
        return "[" + ", ".join(f"{x:g}" for x in v) + "]"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


@dataclass(frozen=True)
class State:
    """A state: parameters, input mappings, active constraints, transitions (§4.4.1).

    ``input_mapping`` is None when the file does not give one (so state import can tell
    "not specified" from "no mapping").
    """

    name: str
    parameters: dict[str, Any] = field(default_factory=dict)
    input_mapping: tuple[InputMapping, ...] | None = None
    active_constraints: tuple[ActiveConstraint, ...] = ()
    transitions: tuple[Transition, ...] = ()
    import_state: tuple[str | None, str] | None = None
    import_skill: tuple[str, dict[str, str]] | None = None
    description: str = ""
    path: str = ""

    @property
    def mappings(self) -> tuple[InputMapping, ...]:
        return self.input_mapping or ()


@dataclass
class Skill:
    """A flattened skill (one-level finite-state machine, §4.4.3).

    Attributes
    ----------
    name, description : str
    entities : dict of str → EntitySpec
    parameters : dict
        Skill-wide defaults; a state's parameters override them.
    start : str
    states : dict of str → State
        In file order, imported states expanded in place; ``exit`` is implicit.
    path : Path or None
    warnings : list of Issue
    """

    name: str
    description: str = ""
    entities: dict[str, EntitySpec] = field(default_factory=dict)
    parameters: dict[str, Any] = field(default_factory=dict)
    start: str = ""
    states: dict[str, State] = field(default_factory=dict)
    correction: dict[str, Any] | None = None
    path: Path | None = None
    schema_version: int = SCHEMA_VERSION
    warnings: list[Issue] = field(default_factory=list)

    def state(self, name: str) -> State:
        try:
            return self.states[name]
        except KeyError:
            raise SkillError(f"skill {self.name!r}: unknown state {name!r}") from None

    def parameters_of(self, name: str) -> dict[str, Any]:
        """Effective parameters of a state: defaults < skill-wide < state."""
        return {**DEFAULT_PARAMETERS, **self.parameters, **self.state(name).parameters}

    def successors(self, name: str) -> list[str]:
        return [t.to for t in self.state(name).transitions]

    def to_dict(self) -> dict[str, Any]:
        """The flattened skill as a skill-file mapping (``yaml.safe_dump``-able).

        Loading the result gives a skill that behaves identically (same states, mappings,
        constraints and transitions); imports are already expanded.
        """
        ents = {}
        for e in self.entities.values():
            d: dict[str, Any] = {}
            if e.cls is not None:
                d["class"] = e.cls
            if e.attached != (e.name == "grasped"):
                d["attached"] = e.attached
            ents[e.name] = d
        states: dict[str, Any] = {}
        for n, st in self.states.items():
            sd: dict[str, Any] = {}
            if st.description:
                sd["description"] = st.description
            if st.parameters:
                sd["parameters"] = _plain(st.parameters)
            if st.input_mapping is not None:
                sd["input_mapping"] = [_plain(m.raw) for m in st.input_mapping]
            if st.active_constraints:
                sd["active_constraints"] = [_plain(c.raw) for c in st.active_constraints]
            sd["transitions"] = [
                {"to": t.to, "predicates": [p.to_yaml() for p in t.predicates]}
                for t in st.transitions
            ]
            states[n] = sd
        out: dict[str, Any] = {"schema_version": self.schema_version, "name": self.name}
        if self.description:
            out["description"] = self.description
        out["entities"] = ents
        if self.parameters:
            out["parameters"] = _plain(self.parameters)
        if self.correction is not None:
            out["correction"] = _plain(self.correction)
        out["start"] = self.start
        out["states"] = states
        return out

    def frames_used(self) -> dict[str, set[str]]:
        """Entity name → object-database frame names the skill uses."""
        out: dict[str, set[str]] = {}
        for spec, _ in _iter_frames(self):
            for n in spec.names():
                ent, fr = split_name(n)
                if n in EE_VARIANTS or ent in WORLD_NAMES:
                    continue
                out.setdefault(ent, set())
                if fr:
                    out[ent].add(fr)
        return out


# --------------------------------------------------------------------------- parsing helpers


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _num(
    v: Any, path: str, issues: Issues, *, positive: bool = False, nonneg: bool = False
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
    return InputMapping(**kw)


def _parse_dof_entry(v: Any, path: str, issues: Issues) -> Any:
    if isinstance(v, str) and v.strip().lower() == "x":
        return None
    if isinstance(v, list):
        r = _range(v, path, issues)
        return r
    x = _num(v, path, issues)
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
            return ("attribute", a)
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
        if not isinstance(ang, list) or len(ang) != 2 or not all(_is_num(a) for a in ang):
            issues.error(
                f"{path}.angle", f"expected [angle at d0, angle at d1] in rad, got {ang!r}"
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


def _parse_parameters(p: Any, path: str, issues: Issues) -> dict[str, Any]:
    if p is None:
        return {}
    if not isinstance(p, dict):
        issues.error(path, "expected a mapping")
        return {}
    out = dict(p)
    for k in ("k_trans", "k_rot"):
        if k in p:
            v = _num(p[k], f"{path}.{k}", issues, positive=True)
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
        if not isinstance(e, dict) or set(e) != {"entity", "config_name"}:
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
        raw = s["input_mapping"] or []
        if not isinstance(raw, list):
            issues.error(f"{path}.input_mapping", "expected a list")
            raw = []
        ims = tuple(
            x
            for i, m in enumerate(raw)
            if (x := _parse_input_mapping(m, f"{path}.input_mapping[{i}]", issues)) is not None
        )
    acs_raw = s.get("active_constraints") or []
    if not isinstance(acs_raw, list):
        issues.error(f"{path}.active_constraints", "expected a list")
        acs_raw = []
    acs = tuple(
        x
        for i, c in enumerate(acs_raw)
        if (x := _parse_active_constraint(c, f"{path}.active_constraints[{i}]", issues)) is not None
    )
    tr_raw = s.get("transitions") or []
    if not isinstance(tr_raw, list):
        issues.error(f"{path}.transitions", "expected a list")
        tr_raw = []
    trs = tuple(
        x
        for i, t in enumerate(tr_raw)
        if (x := _parse_transition(t, f"{path}.transitions[{i}]", issues)) is not None
    )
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
    return State(
        name, params, ims, acs, trs, imp_state, imp_skill, str(s.get("description", "")), path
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


def _rename_entities(obj: Any, mapping: dict[str, str], key: str | None = None) -> Any:
    if not mapping:
        return obj
    if isinstance(obj, dict):
        return {k: _rename_entities(v, mapping, str(k)) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_rename_entities(v, mapping, key) for v in obj]
    if isinstance(obj, str) and key not in (
        "to",
        "from",
        "name",
        "function",
        "projection",
        "config_name",
        "state",
        "skill",
    ):
        ent, rest = split_name(obj)
        if ent in mapping:
            return mapping[ent] + ("." + rest if rest is not None else "")
    return obj


# --------------------------------------------------------------------------- loader / flattener


class _Loader:
    def __init__(self, issues: Issues) -> None:
        self.issues = issues
        self.cache: dict[tuple[str, tuple[tuple[str, str], ...]], Skill | None] = {}

    def read(self, path: Path, prefix: str) -> dict[str, Any] | None:
        text = read_text(path)
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            msg = yaml_error_message(path.name, exc)
            self.issues.error(prefix.rstrip(": "), msg if prefix else msg.split(": ", 1)[1])
            return None
        if not isinstance(data, dict):
            self.issues.error(prefix.rstrip(": "), "expected a mapping with 'states'")
            return None
        return data

    def load(
        self, path: Path, stack: tuple[str, ...], prefix: str, entity_map: dict[str, str]
    ) -> Skill | None:
        key = (str(path.resolve()), tuple(sorted(entity_map.items())))
        if key[0] in stack:
            chain = " -> ".join(Path(s).stem for s in (*stack, key[0]))
            self.issues.error(prefix.rstrip(": ") or "states", f"import cycle: {chain}")
            return None
        if key in self.cache:
            return self.cache[key]
        data = self.read(path, prefix)
        if data is None:
            return None
        data = _rename_entities(data, entity_map)
        skill = self.parse_and_flatten(data, path, (*stack, key[0]), prefix)
        self.cache[key] = skill
        return skill

    def parse_and_flatten(
        self, data: dict[str, Any], path: Path | None, stack: tuple[str, ...], prefix: str
    ) -> Skill | None:
        iss = _Prefixed(self.issues, prefix)
        _unknown_keys(data, _SKILL_KEYS, "", iss, "skill")  # type: ignore[arg-type]
        sv = data.get("schema_version", SCHEMA_VERSION)
        if sv != SCHEMA_VERSION:
            iss.error(
                "schema_version",
                f"unsupported schema_version {sv!r} (this sctlearn reads {SCHEMA_VERSION})",
            )
        name = str(data.get("name") or (path.stem if path else "skill"))
        entities: dict[str, EntitySpec] = {}
        ents = data.get("entities") or {}
        if not isinstance(ents, dict):
            iss.error("entities", "expected a mapping of entity name to {class: CLASS}")
            ents = {}
        for en, ed in ents.items():
            ed = ed or {}
            if not isinstance(ed, dict) or not set(ed) <= {"class", "attached"}:
                iss.error(f"entities.{en}", "expected {class: CLASS, attached: bool}")
                continue
            entities[str(en)] = EntitySpec(
                str(en), ed.get("class"), bool(ed.get("attached", en == "grasped"))
            )
        params = _parse_parameters(data.get("parameters"), "parameters", iss)  # type: ignore[arg-type]
        states_raw = data.get("states")
        if not isinstance(states_raw, dict) or not states_raw:
            iss.error("states", "expected a non-empty mapping of state name to state")
            return None
        raw_states: dict[str, State] = {}
        for sn, sd in states_raw.items():
            sn = str(sn)
            if sn == "exit":
                iss.error(f"states.{sn}", "'exit' is the implicit final state; do not define it")
                continue
            st = _parse_state(sn, sd, f"states.{sn}", iss)  # type: ignore[arg-type]
            if st is not None:
                raw_states[sn] = st
        start = data.get("start", next(iter(states_raw)))
        if not isinstance(start, str) or start not in raw_states:
            iss.error("start", f"unknown start state {start!r} (states: {', '.join(raw_states)})")
            start = next(iter(raw_states), "")
        corr = data.get("correction")
        if corr is not None:
            if not isinstance(corr, dict) or not set(corr) <= {"entity", "mapping"}:
                iss.error("correction", "expected {entity: ENTITY, mapping: [tx, ty, tz, 0, 0, 0]}")
                corr = None
            elif "mapping" in corr:
                try:
                    parse_mapping_row(corr["mapping"])
                except ExpressionError as exc:
                    iss.error("correction.mapping", str(exc))
        skill = Skill(
            name, str(data.get("description", "")), entities, params, start, {}, corr, path
        )
        base_dir = path.parent if path else None
        self.flatten(skill, raw_states, stack, prefix, base_dir)
        return skill

    # -- §4.4.3.1
    @staticmethod
    def merge(
        base: State, over: State, name: str, extra_params: dict[str, Any] | None = None
    ) -> State:
        params = {**(extra_params or {}), **base.parameters, **over.parameters}
        ims = over.input_mapping if over.input_mapping is not None else base.input_mapping
        return State(
            name,
            params,
            ims,
            base.active_constraints + over.active_constraints,
            over.transitions,
            None,
            None,
            over.description or base.description,
            over.path,
        )

    def sub_skill(
        self,
        ref: str,
        entity_map: dict[str, str],
        path: str,
        stack: tuple[str, ...],
        base_dir: Path | None,
        prefix: str,
    ) -> Skill | None:
        iss = _Prefixed(self.issues, prefix)
        try:
            p = resolve_skill_path(ref, base_dir)
        except InputFileError as exc:
            iss.error(path, str(exc))
            return None
        return self.load(p, stack, f"{prefix}{path}({Path(ref).stem}): ", entity_map)

    def flatten(
        self,
        skill: Skill,
        raw: dict[str, State],
        stack: tuple[str, ...],
        prefix: str,
        base_dir: Path | None,
    ) -> None:
        iss = _Prefixed(self.issues, prefix)
        # 1. state imports
        resolved: dict[str, State] = {}

        def resolve(name: str, chain: tuple[str, ...]) -> State | None:
            if name in resolved:
                return resolved[name]
            st = raw[name]
            if st.import_state is None:
                resolved[name] = st
                return st
            sk, sn = st.import_state
            p = f"{st.path}.import_state"
            if sk is None:
                if sn not in raw:
                    iss.error(p, f"unknown state {sn!r}")
                    return None
                if sn in chain:
                    iss.error(p, f"import cycle: {' -> '.join((*chain, sn))}")
                    return None
                base = resolve(sn, (*chain, sn))
                if base is not None and raw[sn].import_skill is not None:
                    iss.error(p, f"cannot state-import {sn!r}, which imports a skill")
                    return None
            else:
                sub = self.sub_skill(sk, {}, p, stack, base_dir, prefix)
                if sub is None:
                    return None
                if sn not in sub.states:
                    iss.error(
                        p, f"skill {sk!r} has no state {sn!r} (states: {', '.join(sub.states)})"
                    )
                    return None
                base = sub.states[sn]
                for en, es in sub.entities.items():
                    skill.entities.setdefault(en, es)
                base = replace(base, parameters={**_sub_defaults(sub, skill), **base.parameters})
            if base is None:
                return None
            merged = self.merge(base, st, name)
            merged = replace(merged, import_skill=st.import_skill)
            resolved[name] = merged
            return merged

        for n in raw:
            resolve(n, (n,))
        # 2. skill imports
        out: dict[str, State] = {}
        origin: dict[str, str] = {}  # flattened name -> owning outer state

        def _add(name: str, state: State, owner: str) -> None:
            if name in out:
                a, b = sorted((origin[name], owner))
                iss.error(
                    f"states.{b}",
                    f"flattening creates state {name!r} twice (from {a!r} and {b!r}): name clash",
                )
                return
            if name != owner and name in raw:
                iss.error(
                    f"states.{owner}.import_skill",
                    f"flattening creates state {name!r}, which clashes with an existing state",
                )
            out[name] = state
            origin[name] = owner

        sub_start: dict[str, str] = {}
        sub_names: dict[str, set[str]] = {}
        for n, st in resolved.items():
            if st.import_skill is None:
                _add(n, st, n)
                continue
            ref, emap = st.import_skill
            sub = self.sub_skill(ref, emap, f"{st.path}.import_skill", stack, base_dir, prefix)
            if sub is None:
                continue
            for en, es in sub.entities.items():
                skill.entities.setdefault(en, es)
            names = set(sub.states)
            sub_names[n] = names
            sub_start[n] = f"{n}.{sub.start}"
            for t in st.transitions:
                for f in t.from_ or ():
                    if f != "exit" and f not in names and f.removeprefix(f"{n}.") not in names:
                        iss.error(
                            f"{t.path}.from", f"{f!r} is not a state of imported skill {ref!r}"
                        )
            needs_exit = any(t.to == "exit" for s in sub.states.values() for t in s.transitions)
            for sn, sst in sub.states.items():
                new = self.merge(sst, st, f"{n}.{sn}", _sub_defaults(sub, skill))
                own = tuple(
                    replace(
                        t,
                        to=f"{n}.{t.to}"
                        if t.to in names
                        else (f"{n}.exit" if t.to == "exit" else t.to),
                    )
                    for t in sst.transitions
                )
                parent = tuple(
                    t
                    for t in st.transitions
                    if t.from_ is None or sn in t.from_ or f"{n}.{sn}" in t.from_
                )
                new = replace(new, transitions=own + parent)
                _add(new.name, new, n)
            if needs_exit:
                ex_tr = tuple(
                    t
                    for t in st.transitions
                    if t.from_ is None or "exit" in t.from_ or f"{n}.exit" in t.from_
                )
                ex = State(
                    f"{n}.exit",
                    {**_sub_defaults(sub, skill), **st.parameters},
                    st.input_mapping,
                    st.active_constraints,
                    ex_tr,
                    path=st.path,
                )
                _add(ex.name, ex, n)

        # 3. resolve transition targets
        def target(to: str, owner: str, tpath: str) -> str | None:
            if to == "exit":
                return "exit"
            if to in sub_start:
                return sub_start[to]
            if to in out and (origin[to] == to or "." in to):
                return to
            if owner in sub_names and to in sub_names[owner]:
                return f"{owner}.{to}"
            iss.error(f"{tpath}.to", f"unknown state {to!r}")
            return None

        final: dict[str, State] = {}
        for n, st in out.items():
            trs = []
            for t in st.transitions:
                owner = origin[n]
                to = t.to
                # targets inside an imported sub-skill were already renamed
                if to.startswith(f"{owner}.") and to in out:
                    trs.append(replace(t, from_=None))
                    continue
                tt = target(to, owner, t.path)
                if tt is not None:
                    trs.append(replace(t, to=tt, from_=None))
            final[n] = replace(st, transitions=tuple(trs))
        skill.states = final
        if skill.start in sub_start:
            skill.start = sub_start[skill.start]


def _sub_defaults(sub: Skill, parent: Skill) -> dict[str, Any]:
    """Skill-level parameters of an imported skill that the importing skill does not set."""
    return {k: v for k, v in sub.parameters.items() if k not in parent.parameters}


class _Prefixed:
    """Issues proxy adding a prefix (a sub-skill's location) to every path."""

    def __init__(self, issues: Issues, prefix: str) -> None:
        self.issues = issues
        self.prefix = prefix

    def error(self, path: str, message: str) -> None:
        self.issues.error(f"{self.prefix}{path}" if path else self.prefix.rstrip(": "), message)

    def warn(self, path: str, message: str) -> None:
        self.issues.warn(f"{self.prefix}{path}" if path else self.prefix.rstrip(": "), message)


# --------------------------------------------------------------------------- semantic checks


def _iter_frames(skill: Skill):
    """(FrameSpec, path) of every frame reference in the flattened skill."""
    for sn, st in skill.states.items():
        base = st.path or f"states.{sn}"
        for i, m in enumerate(st.mappings):
            yield m.frame, f"{base}.input_mapping[{i}].frame"
            if m.target is not None:
                yield m.target, f"{base}.input_mapping[{i}].target"
            if m.distance_scaling:
                yield (
                    m.distance_scaling.reference,
                    f"{base}.input_mapping[{i}].distance_scaling.reference",
                )
        for i, c in enumerate(st.active_constraints):
            p = f"{base}.active_constraints[{i}]"
            yield c.frame, f"{p}.frame"
            if c.reference:
                yield c.reference, f"{p}.reference"
            if c.target:
                yield c.target, f"{p}.target"
            for k, v in c.kwargs.items():
                if isinstance(v, FrameSpec):
                    yield v, f"{p}.explicit_model.kwargs.{k}"
        for t in st.transitions:
            for j, pr in enumerate(t.predicates):
                for spec, k in (
                    (pr.frame, "frame"),
                    (pr.reference, "reference"),
                    (pr.wrench_frame, "frame"),
                ):
                    if spec is not None:
                        yield spec, f"{t.path}.predicates[{j}].aux_fct.{k}"


def _moves_with_ee(spec: FrameSpec, skill: Skill) -> bool:
    ent, _ = split_name(spec.origin)
    if spec.origin == "EE":
        return True
    es = skill.entities.get(ent)
    return es is not None and es.attached


def model_kwargs_names(model: str, kwargs: dict[str, Any]) -> dict[str, Any]:
    """Rename skill-file keyword forms to the model's constructor names (Cone ``point`` → ``apex``;
    Prismatic ``origin``/``axis`` → ``point``, ``direction``, ``orientation``)."""
    kw = dict(kwargs)
    low = model.replace("_", "").lower()
    if low == "cone" and "point" in kw and "apex" not in kw:
        kw["apex"] = kw.pop("point")
    if low == "prismatic" and "origin" in kw:
        origin = kw.pop("origin")
        axis = kw.pop("axis", "X")
        kw["point"] = ("origin_position", origin)
        kw["direction"] = ("origin_axis", origin, axis)
        kw.setdefault("orientation", ("origin_quaternion", origin))
    return kw


def _check_semantics(skill: Skill, odb: ObjectDatabase | None, issues: Issues) -> None:
    # entities vs object database
    for en, es in skill.entities.items():
        if es.cls is not None and odb is not None and es.cls not in odb:
            issues.error(f"entities.{en}.class", f"unknown object class {es.cls!r}")
    known_ee = set(EE_VARIANTS)
    for spec, path in _iter_frames(skill):
        for n in spec.names():
            if n in known_ee or n in WORLD_NAMES:
                continue
            ent, fr = split_name(n)
            if ent == "EE":
                issues.error(
                    path, f"unknown end-effector frame {n!r} (valid: {', '.join(EE_VARIANTS)})"
                )
                continue
            if ent not in skill.entities:
                issues.error(
                    path,
                    f"unknown entity {ent!r} in frame {n!r} (declared: "
                    f"{', '.join(skill.entities) or 'none'})",
                )
                continue
            cls = skill.entities[ent].cls
            if (
                fr is not None
                and cls is not None
                and odb is not None
                and cls in odb
                and fr not in odb.get(cls).frames
            ):
                issues.error(
                    path,
                    f"unknown frame {fr!r} of entity {ent!r} (class {cls} has: "
                    f"{', '.join(sorted(odb.get(cls).frames)) or 'none'})",
                )
    for sn, st in skill.states.items():
        base = st.path or f"states.{sn}"
        for i, m in enumerate(st.mappings):
            if not _moves_with_ee(m.frame, skill):
                issues.error(
                    f"{base}.input_mapping[{i}].frame",
                    f"feature frame {m.frame.label()!r} does not move with the end-effector (use "
                    "EE or an attached entity)",
                )
        for i, c in enumerate(st.active_constraints):
            p = f"{base}.active_constraints[{i}]"
            if not _moves_with_ee(c.frame, skill):
                issues.error(
                    f"{p}.frame",
                    f"feature frame {c.frame.label()!r} does not move with the end-effector (use "
                    "EE or an attached entity)",
                )
            if c.kind == "model":
                _check_model(c, f"{p}.explicit_model", skill, odb, issues)
        cfg = st.parameters.get("EE_config")
        if isinstance(cfg, dict) and set(cfg) == {"entity", "config_name"}:
            en = cfg["entity"]
            if en not in skill.entities:
                issues.error(f"{base}.parameters.EE_config.entity", f"unknown entity {en!r}")
            else:
                cls = skill.entities[en].cls
                if (
                    cls
                    and odb is not None
                    and cls in odb
                    and cfg["config_name"] not in odb.get(cls).configs
                ):
                    issues.error(
                        f"{base}.parameters.EE_config.config_name",
                        f"class {cls} has no config {cfg['config_name']!r} (has: "
                        f"{', '.join(sorted(odb.get(cls).configs)) or 'none'})",
                    )
    _check_graph(skill, issues)
    _check_oscillation(skill, issues)


def _check_model(
    c: ActiveConstraint, p: str, skill: Skill, odb: ObjectDatabase | None, issues: Issues
) -> None:
    from sctlearn.constraints import get_model_class

    try:
        cls = get_model_class(c.model)
    except ModelError as exc:
        issues.error(f"{p}.name", str(exc))
        return
    kw = model_kwargs_names(cls.name, c.kwargs)
    if c.projection is not None:
        kw["projection"] = c.projection
    try:
        sig = inspect.signature(cls.__init__)
    except (TypeError, ValueError):
        return
    params = {k: v for k, v in sig.parameters.items() if k != "self"}
    if any(v.kind is inspect.Parameter.VAR_KEYWORD for v in params.values()):
        return
    for k in kw:
        if k not in params:
            shown = "projection" if k == "projection" else k
            issues.error(
                f"{p}.kwargs.{shown}" if k != "projection" else f"{p}.projection",
                f"{cls.name} has no parameter {shown!r} (valid: "
                f"{', '.join(n for n in params if n not in ('random_state',))})",
            )
    for k, v in params.items():
        if (
            v.default is inspect.Parameter.empty
            and v.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
            and k not in kw
        ):
            issues.error(f"{p}.kwargs", f"{cls.name} needs parameter {k!r}")
    for k in getattr(cls, "param_names", ()):
        dflt = params[k].default if k in params else None
        if dflt is not None and k not in ("orientation", "range") and k not in kw:
            issues.error(f"{p}.kwargs", f"{cls.name} needs parameter {k!r}")
    _try_model(cls, kw, p, issues)
    for k, v in c.kwargs.items():
        if isinstance(v, tuple) and v and v[0] == "attribute":
            ent, attr = split_name(v[1])
            es = skill.entities.get(ent)
            if es is None:
                issues.error(f"{p}.kwargs.{k}", f"unknown entity {ent!r}")
            elif (
                es.cls
                and odb is not None
                and es.cls in odb
                and attr not in odb.get(es.cls).attributes
            ):
                issues.error(f"{p}.kwargs.{k}", f"class {es.cls} has no attribute {attr!r}")


def _dummy(v: Any) -> Any:
    """Stand-in for a frame-valued keyword so numeric parameters can be checked statically."""
    if isinstance(v, FrameSpec):
        if v.axis == "position":
            return np.zeros(3)
        if v.axis is not None:
            i, s = AXES[v.axis]
            return s * np.eye(3)[i]
        return np.eye(4)
    if isinstance(v, tuple) and v and isinstance(v[0], str):
        tag = v[0]
        if tag == "origin_position":
            return np.zeros(3)
        if tag == "origin_axis":
            return np.array([1.0, 0.0, 0.0])
        if tag == "origin_quaternion":
            return np.array([0.0, 0.0, 0.0, 1.0])
        if tag == "attribute":
            return 1.0
    if isinstance(v, tuple):
        return np.asarray(v, dtype=np.float64)
    return v


def _try_model(cls: type, kw: dict[str, Any], p: str, issues: Issues) -> None:
    """Instantiate the model with frame keywords replaced by stand-ins; report bad numbers."""
    args = {k: _dummy(v) for k, v in kw.items()}
    if isinstance(args.get("orientation"), np.ndarray) and args["orientation"].shape == (4, 4):
        args["orientation"] = (
            None if hasattr(cls, "orientation_from_pose") else np.array([0.0, 0, 0, 1])
        )
    try:
        cls(**args)
    except ModelError as exc:
        issues.error(f"{p}.kwargs", str(exc))
    except (TypeError, ValueError) as exc:
        issues.error(f"{p}.kwargs", f"{cls.__name__}: bad parameters ({exc})")


def _check_graph(skill: Skill, issues: Issues) -> None:
    if not skill.states:
        return
    succ = {n: [t.to for t in s.transitions] for n, s in skill.states.items()}
    seen = {skill.start}
    todo = [skill.start]
    while todo:
        n = todo.pop()
        for m in succ.get(n, []):
            if m != "exit" and m not in seen and m in succ:
                seen.add(m)
                todo.append(m)
    for n, s in skill.states.items():
        if n not in seen:
            issues.error(
                s.path or f"states.{n}", f"state {n!r} is unreachable from start {skill.start!r}"
            )
    # states that can reach exit (reverse BFS)
    can = {"exit"}
    changed = True
    while changed:
        changed = False
        for n, ms in succ.items():
            if n not in can and any(m in can for m in ms):
                can.add(n)
                changed = True
    if skill.start not in can:
        issues.error("start", f"no path from start {skill.start!r} to 'exit'")
    for n in seen:
        if n not in can and n != skill.start:
            issues.error(
                skill.states[n].path or f"states.{n}", f"no path from state {n!r} to 'exit'"
            )


def _pred_key(p: Predicate) -> tuple:
    return (p.kind, p.frame, p.reference, p.function, p.weights, p.wrench_frame, p.relative)


def _exclusive(pa: Predicate, pb: Predicate) -> bool:
    """True when two distance predicates on the same frames can never hold together."""
    if pa.kind != pb.kind or pa.kind not in ("distance", "wrench"):
        return False
    (l1, h1), (l2, h2) = pa.range, pb.range
    if _pred_key(pa) == _pred_key(pb):
        # outside [l1,h1] and outside [l2,h2] is empty iff the union covers the line
        return (
            (l1 <= l2 <= h1 or l2 <= l1 <= h2)
            and min(l1, l2) == -math.inf
            and max(h1, h2) == math.inf
        )
    for e, d in ((pa, pb), (pb, pa)):
        # Euclidean distance below a (range [a, inf]) bounds |d_i| by a for unit weights
        if e.function != "EuclideanDistance" or d.function != "Displacement":
            continue
        if e.range[1] != math.inf:
            continue
        a = e.range[0]
        nz = [i for i, w in enumerate(d.weights) if w != 0]
        if len(nz) == 1 and abs(d.weights[nz[0]]) == 1 and e.weights[nz[0]] >= 1:
            lo, hi = d.range
            if lo <= -a and hi >= a:
                return True
    return False


def _can_hold_together(a: tuple[Predicate, ...], b: tuple[Predicate, ...]) -> bool:
    kinds_a = {p.kind for p in a}
    kinds_b = {p.kind for p in b}
    if "trigger" in kinds_a and "trigger" in kinds_b:
        return False  # one rising edge fires at most one transition
    if any(p.kind == "timeout" and p.timeout > 0 for p in (*a, *b)):
        return False  # timers restart on entry
    for pa in a:
        for pb in b:
            if _exclusive(pa, pb):
                return False
    return True


def _check_oscillation(skill: Skill, issues: Issues) -> None:
    done = set()
    for n, s in skill.states.items():
        for t in s.transitions:
            if t.to not in skill.states or (t.to, n) in done:
                continue
            for u in skill.states[t.to].transitions:
                if u.to == n and _can_hold_together(t.predicates, u.predicates):
                    issues.warn(
                        t.path or f"states.{n}",
                        f"transitions {n} -> {t.to} and {t.to} -> {n} can hold at once (the "
                        "machine may oscillate)",
                    )
                    done.add((n, t.to))


# --------------------------------------------------------------------------- public API


def check_skill(
    skill: str | Path | dict[str, Any], odb: ObjectDatabase | None = None
) -> tuple[Skill | None, Issues]:
    """Load, flatten and validate a skill, collecting every issue instead of raising.

    Parameters
    ----------
    skill
        A path, a bundled skill name (``"open_drawer"``), or an already parsed mapping.
    odb
        Object database used to check entity classes, frames and configs (default: the bundled
        one; pass ``ObjectDatabase.from_dict({})``-like empty databases to skip those checks).

    Returns
    -------
    (Skill or None, Issues)
        The flattened skill (None when it could not be built) and the errors/warnings.

    Raises
    ------
    InputFileError
        When the file does not exist (a usage error, not a skill error).
    """
    issues = Issues()
    loader = _Loader(issues)
    if odb is None:
        try:
            odb = ObjectDatabase.load()
        except (InputFileError, ObjectDatabaseError):
            odb = None
    if isinstance(skill, dict):
        sk = loader.parse_and_flatten(skill, None, (), "")
    else:
        path = resolve_skill_path(skill)
        sk = loader.load(path, (), "", {})
    if sk is not None and not issues.errors:
        _check_semantics(sk, odb, issues)
    if sk is not None:
        sk.warnings = list(issues.warnings)
    return sk, issues


def load_skill(
    path_or_name: str | Path | dict[str, Any], odb: ObjectDatabase | None = None
) -> Skill:
    """Load and validate a skill; names resolve in ``library/skills``.

    Raises
    ------
    SkillError
        With the first issue, path-qualified: ``open_drawer.yaml: states.approach.transitions[0].to:
        unknown state 'pul'``.
    """
    sk, issues = check_skill(path_or_name, odb)
    if issues.errors or sk is None:
        where = ""
        if not isinstance(path_or_name, dict):
            where = f"{resolve_skill_path(path_or_name).name}: "
        first = issues.errors[0] if issues.errors else Issue("", "could not be loaded")
        more = f" (+{len(issues.errors) - 1} more)" if len(issues.errors) > 1 else ""
        raise SkillError(f"{where}{first}{more}")
    for w in issues.warnings:
        warnings.warn(f"skill {sk.name!r}: {w}", SkillWarning, stacklevel=2)
    return sk
