"""Skill files, pass 2: read a file and flatten ``import_state`` / ``import_skill`` (§4.4.3).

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

from dataclasses import replace
from pathlib import Path
from typing import Any

from sctlearn.errors import InputFileError, SkillError
from sctlearn.sct._issues import Issues
from sctlearn.sct.expr import ExpressionError, parse_mapping_row
from sctlearn.sct.frames import split_name
from sctlearn.sct.model import SCHEMA_VERSION, EntitySpec, Skill, State
from sctlearn.sct.odb import read_text
from sctlearn.sct.parse import (
    _SKILL_KEYS,
    _parse_parameters,
    _parse_state,
    _unknown_keys,
    resolve_skill_path,
)
from sctlearn.textfiles import load_yaml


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
        "model",
        "config_name",
        "state",
        "skill",
    ):
        ent, rest = split_name(obj)
        if ent in mapping:
            return mapping[ent] + ("." + rest if rest is not None else "")
    return obj


def _resolve_model_files(st: State, base_dir: Path | None) -> State:
    """Resolve the model paths of ``kmp`` constraints and input mappings against the folder of
    the skill file that names them (the current directory for a skill given as a mapping)."""

    def resolve(model: str) -> str:
        f = Path(model).expanduser()
        if not f.is_absolute() and base_dir is not None:
            f = base_dir / f
        return str(f)

    acs = tuple(
        replace(c, model_file=resolve(c.model)) if c.kind == "kmp" else c
        for c in st.active_constraints
    )
    changes: dict[str, Any] = {"active_constraints": acs}
    if st.input_mapping is not None:
        changes["input_mapping"] = tuple(
            replace(m, kmp=replace(m.kmp, model_file=resolve(m.kmp.model))) if m.kmp else m
            for m in st.input_mapping
        )
    return replace(st, **changes)


# --------------------------------------------------------------------------- loader / flattener


class _Loader:
    def __init__(self, issues: Issues) -> None:
        self.issues = issues
        self.cache: dict[tuple[str, tuple[tuple[str, str], ...]], Skill | None] = {}

    def read(self, path: Path, prefix: str) -> dict[str, Any] | None:
        text = read_text(path)
        try:  # bounded: alias bombs and absurd nesting are one issue, not a hang
            data = load_yaml(text, path.name, SkillError)
        except SkillError as exc:
            msg = str(exc)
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
            if (
                not isinstance(ed, dict)
                or not set(ed) <= {"class", "attached"}
                or not isinstance(ed.get("class", ""), (str, type(None)))
                or not isinstance(ed.get("attached", False), bool)
            ):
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
                st = _resolve_model_files(st, path.parent if path else None)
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
        task = data.get("task")
        if task is not None and (not isinstance(task, str) or not task):
            iss.error("task", f"expected a task name (a non-empty string), got {task!r}")
        elif task is not None:
            skill.task = task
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
            adaptation=over.adaptation or base.adaptation,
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
