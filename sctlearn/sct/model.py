"""The skill dataclasses (§4.4.1): entities, predicates, transitions, input mappings (§4.2),
active constraints (§4.3), states and skills, with their ``to_dict`` / labels.

The bottom of the skill-file dependency graph: parsing (:mod:`~sctlearn.sct.parse`), flattening
(:mod:`~sctlearn.sct.flatten`) and validation (:mod:`~sctlearn.sct.validate`) build on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn.constraints.base import PROJECTIONS
from sctlearn.errors import SkillError
from sctlearn.sct._issues import Issue
from sctlearn.sct.frames import EE_VARIANTS, WORLD_NAMES, FrameSpec, split_name
from sctlearn.sct.refs import Attribute

__all__ = [
    "SCHEMA_VERSION",
    "DEFAULT_PARAMETERS",
    "TORQUE_LEVELS",
    "VELOCITY_LIMIT_MODES",
    "KNOWN_PARAMETERS",
    "DISTANCE_FUNCTIONS",
    "PROJECTIONS",
    "FUNCTIONAL_MAPPINGS",
    "FUNCTIONAL_CONSTRAINTS",
    "EntitySpec",
    "Predicate",
    "Transition",
    "DistanceScaling",
    "KMPScaling",
    "InputMapping",
    "ActiveConstraint",
    "State",
    "Skill",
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
#: Largest velocity limits a skill may set (eq. 3.7): far above what an assistive arm moves
#: near a person, small enough that one 30 Hz step stays a small, finite motion.
MAX_K_TRANS = 2.0  # m/s
MAX_K_ROT = 2.0 * math.pi  # rad/s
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
FUNCTIONAL_MAPPINGS = ("pour",)
FUNCTIONAL_CONSTRAINTS = ("tilt_towards",)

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
class KMPScaling:
    """KMP input mapping (§7.3.6, eq. 7.9): the translation a mapping commands is scaled across
    the directrix of the generalized cylinder of the model file ``model`` by
    ``λ_IM = (1 − λ_min)(1 − m) + λ_min`` when it moves away from the directrix (``m`` the
    normalised elliptic radius of the feature frame's position), unchanged along it.

    ``reference`` is the frame the model's positions are in; ``model_file`` is ``model``
    resolved against the skill file's folder; ``std_threshold`` overrides the file's.
    """

    model: str
    reference: FrameSpec | None = None
    lambda_min: float = 0.2
    std_threshold: float | None = None
    model_file: str = ""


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
    kmp: KMPScaling | None = None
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
        if self.kmp:
            ref = self.kmp.reference.label() if self.kmp.reference else "world"
            extra.append(f"kmp-scaled by {self.kmp.model} in {ref} (λ_min {self.kmp.lambda_min:g})")
        return m + (f" ({'; '.join(extra)})" if extra else "")


@dataclass(frozen=True)
class ActiveConstraint:
    """One active constraint (§4.3).

    ``kind`` is ``dof`` (DoF fixing: ``fixed`` has per DoF None = free, a value, or a
    ``(lo, hi)`` range, in ``reference``), ``model`` (``explicit_model``: a registered
    :mod:`sctlearn.constraints` class ``model`` built from ``kwargs``, applied to the feature
    ``frame`` per Algorithm 2 with ``projection``), ``kmp`` (a generalized cylinder grown from the
    KMP model file ``model`` (§7.3.1): its positions are expressed in ``reference``, usually an
    entity's object frame; ``model_file`` is that file resolved against the skill file's folder,
    ``std_threshold`` overrides the one stored in the file) or ``tilt_towards`` (the feature
    frame's Z axis tilted towards ``target`` by an angle interpolated from the horizontal
    distance, Fig. 4.1).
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
    model_file: str = ""
    std_threshold: float | None = None
    raw: Any = None

    def label(self) -> str:
        fr = "" if self.frame.is_simple_ee() else f" on {self.frame.label()}"
        if self.kind == "kmp":
            c = "" if self.std_threshold is None else f", c={self.std_threshold:g}"
            ref = self.reference.label() if self.reference else "world"
            return f"kmp cylinder({self.model}{c}) in {ref}{fr}"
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
    if isinstance(v, Attribute):
        return v.label()
    if isinstance(v, tuple):
        return "[" + ", ".join(f"{x:g}" for x in v) + "]"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


@dataclass(frozen=True)
class State:
    """A state: parameters, input mappings, active constraints, transitions (§4.4.1).

    ``input_mapping`` is None when the file does not give one (so state import can tell
    "not specified" from "no mapping"). ``adaptation`` is the state's
    :class:`~sctlearn.sct.adaptation.AdaptationSpec` (adaptation mode of its ``kmp``
    constraint, §7.3.2) or None.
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
    adaptation: Any = None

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
    task : str or None
        Top-level ``task:`` key: what the skill does, for the simulator's task registry.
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
    #: The task the skill performs (a key of the simulator's task registry, ``sim.tasks``);
    #: learned skills carry it, library skills may leave it to their name.
    task: str | None = None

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
            if st.adaptation is not None:
                a = st.adaptation
                sd["adaptation"] = {
                    "trigger": a.trigger,
                    "hold": a.hold,
                    "pattern": a.pattern,
                    "decorrelate": a.decorrelate,
                }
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
            if m.kmp and m.kmp.reference:
                yield m.kmp.reference, f"{base}.input_mapping[{i}].kmp.reference"
        for i, c in enumerate(st.active_constraints):
            p = f"{base}.active_constraints[{i}]"
            if c.kind == "kmp":
                p = f"{p}.kmp"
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
