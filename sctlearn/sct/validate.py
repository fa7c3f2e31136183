"""Skill files, pass 3: check the flattened machine, and the public entry points.

Reachability from ``start``, a path to ``exit`` from every state, frames / entities /
object-database configs, constraint models and their keyword arguments, and (as warnings)
transition pairs A→B, B→A that can hold at once (§4.4.2). :func:`check_skill` runs all three
passes collecting issues; :func:`load_skill` raises the first one.
"""

from __future__ import annotations

import inspect
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from sctlearn.errors import (
    InputFileError,
    ModelError,
    ObjectDatabaseError,
    SkillError,
    SkillWarning,
)
from sctlearn.sct._issues import Issue, Issues
from sctlearn.sct.flatten import _Loader
from sctlearn.sct.frames import EE_VARIANTS, WORLD_NAMES, FrameSpec, split_name
from sctlearn.sct.model import ActiveConstraint, Predicate, Skill, _iter_frames
from sctlearn.sct.odb import ObjectDatabase
from sctlearn.sct.parse import resolve_skill_path
from sctlearn.sct.refs import Attribute, Constant, KwargRef, model_kwargs

__all__ = ["check_skill", "load_skill", "model_kwargs_names"]

# --------------------------------------------------------------------------- semantic checks


def _moves_with_ee(spec: FrameSpec, skill: Skill) -> bool:
    ent, _ = split_name(spec.origin)
    if spec.origin == "EE":
        return True
    es = skill.entities.get(ent)
    return es is not None and es.attached


def model_kwargs_names(model: str, kwargs: dict[str, Any]) -> dict[str, KwargRef]:
    """Typed constructor keywords of ``model`` (its declared name) from a skill's kwargs: the
    model-specific forms of :data:`sctlearn.sct.refs.SKILL_FORMS` (Cone ``point`` → ``apex``;
    Prismatic ``origin``/``axis`` → ``point``, ``direction``, ``orientation``) applied."""
    return model_kwargs(model, kwargs)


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
            if m.kmp is not None:
                _check_kmp_file(
                    m.kmp.model_file,
                    m.kmp.std_threshold,
                    m.kmp.reference,
                    f"{base}.input_mapping[{i}].kmp",
                    skill,
                    odb,
                    issues,
                )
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
            elif c.kind == "kmp":
                _check_kmp(c, f"{p}.kmp", skill, odb, issues)
        if st.adaptation is not None and not any(c.kind == "kmp" for c in st.active_constraints):
            issues.error(
                st.adaptation.path or f"{base}.adaptation",
                "adaptation mode reshapes a kmp active constraint, and this state has none",
            )
        cfg = st.parameters.get("EE_config")
        if (
            isinstance(cfg, dict)
            and set(cfg) == {"entity", "config_name"}
            and all(isinstance(v, str) for v in cfg.values())
        ):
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
    try:
        kw: dict[str, Any] = dict(model_kwargs_names(cls.name, c.kwargs))
    except SkillError as exc:
        issues.error(f"{p}.kwargs", str(exc))
        return
    if c.projection is not None:
        kw["projection"] = Constant(c.projection)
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
        if isinstance(v, Attribute):
            ent, attr = v.entity, v.name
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


def _check_kmp(
    c: ActiveConstraint, p: str, skill: Skill, odb: ObjectDatabase | None, issues: Issues
) -> None:
    _check_kmp_file(c.model_file, c.std_threshold, c.reference, p, skill, odb, issues)


def _check_kmp_file(
    model_file: str,
    std_threshold: float | None,
    reference: FrameSpec | None,
    p: str,
    skill: Skill,
    odb: ObjectDatabase | None,
    issues: Issues,
) -> None:
    """The model file exists, loads, is 3-D and grows a cylinder; its object class fits the
    entity whose frame it is expressed in (a warning otherwise)."""
    from sctlearn.errors import UnsupportedSchemaError
    from sctlearn.kmp.skill import load_cylinder

    try:
        model, _ = load_cylinder(model_file, std_threshold)
    except (InputFileError, UnsupportedSchemaError, ModelError) as exc:
        issues.error(f"{p}.model", str(exc))
        return
    if reference is None:
        return
    ent, _ = split_name(reference.origin)
    es = skill.entities.get(ent)
    want = model.object_class
    if es is None or not es.cls or not want or odb is None or es.cls not in odb:
        return
    if not odb.get(es.cls).is_a(want):
        issues.warn(
            f"{p}.reference",
            f"the model was fitted in the frame of a {want}, entity {ent!r} is a {es.cls}",
        )


def _try_model(cls: type, kw: dict[str, Any], p: str, issues: Issues) -> None:
    """Instantiate the model with frame keywords replaced by stand-ins; report bad numbers."""
    args = {k: v.placeholder() for k, v in kw.items()}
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
