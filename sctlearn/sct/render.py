"""Legible drawings of flattened skills (text, Mermaid, Graphviz dot) for ``sctlearn show``.

The thesis names the legibility of the finite-state machine as missing (§8.3.4); each state is
listed with its input mappings, active constraints and the predicates of its transitions.
"""

from __future__ import annotations

from sctlearn.sct.model import Skill, State, Transition

__all__ = ["render_text", "render_mermaid", "render_dot", "render_yaml", "render", "FORMATS"]

FORMATS = ("text", "mermaid", "dot", "yaml")


def _params(st: State) -> list[str]:
    return [f"{k}: {v}" for k, v in st.parameters.items()]


def _adaptation(st: State) -> list[str]:
    """The state's adaptation mode (§7.3.2) in one line, or nothing."""
    a = st.adaptation
    if a is None:
        return []
    how = f"trigger held {a.hold:g} s" if a.trigger == "long_press" else "entered by the API"
    kind = "decorrelated" if a.decorrelate else "NS-KMP"
    return [f"adaptation of its kmp model ({how}, pattern {a.pattern}, {kind})"]


def _preds(t: Transition) -> str:
    return " AND ".join(p.label() for p in t.predicates)


def render_text(skill: Skill) -> str:
    """Indented text: states in order with mappings, constraints, parameters, transitions."""
    lines = [f"skill {skill.name}  (start: {skill.start})"]
    if skill.description:
        lines.append(f"  {skill.description}")
    if skill.entities:
        ents = ", ".join(
            f"{e.name}: {e.cls or 'any'}{' (attached)' if e.attached else ''}"
            for e in skill.entities.values()
        )
        lines.append(f"  entities: {ents}")
    if skill.parameters:
        lines.append("  parameters: " + ", ".join(f"{k}={v}" for k, v in skill.parameters.items()))
    for name, st in skill.states.items():
        mark = " [start]" if name == skill.start else ""
        lines.append(f"state {name}{mark}")
        for p in _params(st):
            lines.append(f"  param       {p}")
        for m in st.mappings:
            lines.append(f"  mapping     {m.label()}")
        if not st.mappings:
            lines.append("  mapping     (none: commands do not move the end-effector)")
        for c in st.active_constraints:
            lines.append(f"  constraint  {c.label()}")
        for a in _adaptation(st):
            lines.append(f"  adapt       {a}")
        for t in st.transitions:
            lines.append(f"  -> {t.to:<14} if {_preds(t)}")
    return "\n".join(lines) + "\n"


def _mid(name: str) -> str:
    return "s_" + "".join(ch if ch.isalnum() else "_" for ch in name)


def _esc(text: str) -> str:
    return text.replace('"', "'").replace("[", "(").replace("]", ")").replace(":", " ")


def render_mermaid(skill: Skill) -> str:
    """A Mermaid ``stateDiagram-v2`` (renders on GitHub and in most Markdown viewers)."""
    out = ["stateDiagram-v2", f"    [*] --> {_mid(skill.start)}"]
    for name, st in skill.states.items():
        out.append(f'    state "{name}" as {_mid(name)}')
        notes = [m.label() for m in st.mappings] + [c.label() for c in st.active_constraints]
        notes += _adaptation(st)
        for n in notes:
            out.append(f"    {_mid(name)} : {_esc(n)}")
    for name, st in skill.states.items():
        for t in st.transitions:
            dst = "[*]" if t.to == "exit" else _mid(t.to)
            out.append(f"    {_mid(name)} --> {dst} : {_esc(_preds(t))}")
    return "\n".join(out) + "\n"


def _dq(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"')


def render_dot(skill: Skill) -> str:
    """A Graphviz ``digraph`` with one record per state."""
    out = [
        f'digraph "{_dq(skill.name)}" {{',
        "  rankdir=LR;",
        '  node [shape=box, fontname="Helvetica", fontsize=10];',
        '  edge [fontname="Helvetica", fontsize=9];',
        '  __start [shape=point]; exit [shape=doublecircle, label="exit"];',
        f'  __start -> "{_dq(skill.start)}";',
    ]
    for name, st in skill.states.items():
        body = [name] + [f"IM {m.label()}" for m in st.mappings]
        body += [f"AC {c.label()}" for c in st.active_constraints]
        body += _adaptation(st) + _params(st)
        label = "\\l".join(_dq(b) for b in body) + "\\l"
        out.append(f'  "{_dq(name)}" [label="{label}"];')
    for name, st in skill.states.items():
        for t in st.transitions:
            out.append(f'  "{_dq(name)}" -> "{_dq(t.to)}" [label="{_dq(_preds(t))}"];')
    out.append("}")
    return "\n".join(out) + "\n"


def render(skill: Skill, fmt: str = "text") -> str:
    """Render in one of :data:`FORMATS`."""
    if fmt == "mermaid":
        return render_mermaid(skill)
    if fmt == "dot":
        return render_dot(skill)
    if fmt == "yaml":
        return render_yaml(skill)
    return render_text(skill)


def render_yaml(skill: Skill) -> str:
    """The flattened skill as a skill file (imports expanded); it loads and runs identically."""
    import yaml

    return yaml.safe_dump(skill.to_dict(), sort_keys=False, allow_unicode=True, width=100)
