"""The report page of ``sctlearn demo``: one self-contained ``index.html``.

No script, style or font is loaded from the network: the CSS and the few lines of JavaScript
(the YAML copy buttons) are inline, the skills' state machines are drawn as inline SVG by
:func:`fsm_svg`, and the figures are PNG files beside the page (``<task>/segments.png``,
``<task>/fits.png``). Tables follow the thesis: the fit tables as Table 6.1 (models ranked by
cost within each class, the suggested one in bold), the ranking as the Table 6.2 matrix with
a heat-map colouring.
"""

from __future__ import annotations

import html
import math
import textwrap
from pathlib import Path
from typing import Any

from sctlearn.io.atomic import write_text

__all__ = ["write_report", "render_page", "fsm_svg", "fit_table", "rank_table", "skill_yaml"]


def skill_yaml(skill: Any) -> str:
    """A flattened skill as a standalone skill file (imports expanded, so it loads without the
    library beside it), leaf lists in flow style as the hand-written files have them."""
    import yaml

    return yaml.safe_dump(
        skill.to_dict(), sort_keys=False, allow_unicode=True, width=100, default_flow_style=None
    )


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _num(x: Any, fmt: str = ".3g", unit: str = "") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:{fmt}}{unit}"


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.0f} %"


# --------------------------------------------------------------------------- state machine


def _short(text: str, n: int = 64) -> str:
    return text if len(text) <= n else text[: n - 1] + "…"


def fsm_svg(skill: Any, width: int = 1000) -> str:
    """An inline SVG drawing of a flattened skill's finite-state machine (§4.4).

    States are boxes stacked in file order (start at the top, marked by a filled dot), each
    listing its input mappings (IM) and active constraints (AC); ``exit`` is the double circle
    at the bottom. A transition to the next state is a straight arrow with its predicates
    beside it; transitions that skip ahead curve on the right, transitions back (backtracking)
    on the left.

    Parameters
    ----------
    skill : sctlearn.sct.Skill
    width : int
        Drawing width, px.

    Returns
    -------
    str
        ``<svg …>…</svg>`` markup.
    """
    names = list(skill.states)
    box_w, line_h, gap = 540, 14, 58
    x0 = 220  # room on the left for the labels of backward transitions
    boxes: dict[str, tuple[int, int, int]] = {}  # name -> (y_top, height, index)
    body: list[str] = []
    y = 40
    for i, name in enumerate(names):
        st = skill.states[name]
        lines = [f"IM {m.label()}" for m in st.mappings] or ["IM none (commands do not move)"]
        lines += [f"AC {c.label()}" for c in st.active_constraints]
        h = 24 + line_h * len(lines) + 6
        boxes[name] = (y, h, i)
        body.append(
            f'<rect x="{x0}" y="{y}" width="{box_w}" height="{h}" rx="8" class="st"/>'
            f'<text x="{x0 + 10}" y="{y + 17}" class="sn">{_e(name)}</text>'
        )
        for k, ln in enumerate(lines):
            body.append(
                f'<text x="{x0 + 10}" y="{y + 34 + k * line_h}" class="sl">'
                f"<title>{_e(ln)}</title>{_e(_short(ln, 76))}</text>"
            )
        y += h + gap
    exit_y = y + 14
    boxes["exit"] = (exit_y - 14, 28, len(names))
    cx = x0 + box_w // 2
    body.append(
        f'<circle cx="{cx}" cy="{exit_y}" r="13" class="ex"/>'
        f'<circle cx="{cx}" cy="{exit_y}" r="8" class="exi"/>'
        f'<text x="{cx - 20}" y="{exit_y + 4}" class="sl" text-anchor="end">exit</text>'
    )
    first = boxes[names[0]][0] if names else exit_y
    body.append(
        f'<circle cx="{cx}" cy="14" r="6" class="dot"/>'
        f'<line x1="{cx}" y1="20" x2="{cx}" y2="{first - 2}" class="tr" marker-end="url(#ah)"/>'
    )
    right, left = 0, 0
    for name in names:
        ya, ha, ia = boxes[name]
        for t in skill.states[name].transitions:
            yb, hb, ib = boxes.get(t.to, boxes["exit"])
            label = " AND ".join(p.label() for p in t.predicates) or "always"
            tip = f"{name} → {t.to}: {label}"
            if ib == ia + 1:
                y1, y2 = ya + ha, yb - 2
                body.append(
                    f'<line x1="{cx}" y1="{y1}" x2="{cx}" y2="{y2}" class="tr" '
                    f'marker-end="url(#ah)"/>'
                )
                for k, part in enumerate(textwrap.wrap(label, 70)[:3]):
                    body.append(
                        f'<text x="{cx + 8}" y="{y1 + 16 + 12 * k}" class="pl">'
                        f"<title>{_e(tip)}</title>{_e(part)}</text>"
                    )
                continue
            if ib > ia:  # skipping ahead: right side
                right += 1
                xs, off, ys, ye = x0 + box_w, 18 * right, ya + ha / 2, yb + hb / 2
                xe = xs if t.to != "exit" else cx + 13
                d = f"M{xs},{ys} C{xs + 40 + off},{ys} {xs + 40 + off},{ye} {xe + 2},{ye}"
                lx, anchor = xs + 44 + off, "start"
            else:  # back (or to itself): left side
                left += 1
                xs, off, ys, ye = x0, 18 * left, ya + ha / 2, yb + hb / 2
                d = f"M{xs},{ys} C{xs - 40 - off},{ys} {xs - 40 - off},{ye} {xs - 2},{ye}"
                lx, anchor = xs - 44 - off, "end"
            body.append(
                f'<path d="{d}" class="tr" marker-end="url(#ah)"><title>{_e(tip)}</title></path>'
            )
            chars = max(12, int((width - lx - 4) / 5.6) if anchor == "start" else int(lx / 5.6))
            chars = min(chars, 28)
            parts = textwrap.wrap(label, chars)
            if len(parts) > 4:
                parts = [*parts[:3], _short(" ".join(parts[3:]), chars)]
            for k, part in enumerate(parts):
                body.append(
                    f'<text x="{lx}" y="{(ys + ye) / 2 + 12 * (k - len(parts) / 2 + 0.8)}" '
                    f'class="pl" text-anchor="{anchor}"><title>{_e(tip)}</title>{_e(part)}</text>'
                )
    height = exit_y + 24
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" class="fsm" viewBox="0 0 {width} {height}" '
        f'width="{width}" height="{height}" role="img" aria-label="state machine of '
        f'{_e(skill.name)}"><defs><marker id="ah" viewBox="0 0 10 10" refX="9" refY="5" '
        f'markerWidth="7" markerHeight="7" orient="auto-start-reverse"><path d="M0,0 L10,5 '
        f'L0,10 z" class="ahp"/></marker></defs>' + "".join(body) + "</svg>"
    )


# --------------------------------------------------------------------------- tables


def fit_table(seg: dict[str, Any]) -> str:
    """One segment's fit results as thesis Table 6.1: surfaces ranked by eq. 6.2, volumes by
    eq. 6.3, the suggested model of each class in bold."""
    rows = []
    for kind, label, key in (
        ("surface", "Parameterised surfaces (eq. 6.2)", "surfaces"),
        ("volume", "Parameterised volumes (eq. 6.3)", "volumes"),
    ):
        models = seg.get(key) or []
        for j, m in enumerate(models):
            chosen = m["model"] == seg["suggested"].get(kind)
            cls = ' class="chosen"' if chosen else ""
            head = f'<th rowspan="{len(models)}">{_e(label)}</th>' if j == 0 else ""
            vol = _num(1000 * m["volume"], ".2f") if "volume" in m else "n/a"
            rows.append(
                f"<tr{cls}>{head}<td>{_e(m['model'])}{' ✓' if chosen else ''}</td>"
                f"<td class='n'>{_num(m['cost'], '.3g')}</td>"
                f"<td class='n'>({m['dofs'][0]},{m['dofs'][1]})</td><td class='n'>{vol}</td></tr>"
            )
    skipped = "".join(
        f"<tr><th>skipped</th><td>{_e(s['model'])}</td><td colspan='3'>{_e(s['reason'])}</td></tr>"
        for s in seg.get("skipped", [])
    )
    return (
        "<table class='fit'><thead><tr><th>class</th><th>model</th><th>cost</th>"
        "<th>DoF (t,r)</th><th>volume (l)</th></tr></thead><tbody>"
        + "".join(rows)
        + skipped
        + "</tbody></table>"
    )


def _heat(v: float, lo: float, hi: float) -> str:
    """Background colour of a heat-map cell: green (low cost) to red (high)."""
    if not math.isfinite(v) or hi <= lo:
        return "#eee"
    f = min(1.0, max(0.0, (v - lo) / (hi - lo)))
    return f"hsl({120 * (1 - f):.0f}, 65%, {80 - 10 * f:.0f}%)"


def rank_table(rank: dict[str, Any], metric: str) -> str:
    """The Table 6.2 matrix of one metric (rows: segments, columns: library states) as a heat
    map; each row's lowest cost among the states with active constraints in bold. States
    without active constraints (L_AC is 0 by definition) are greyed and not ranked."""
    states = rank["states"]
    free = set(rank.get("unconstrained", []))
    mat = rank[metric]
    ranked = [j for j, s in enumerate(states) if s not in free]
    vals = [row[j] for row in mat for j in ranked if math.isfinite(row[j])]
    lo, hi = (min(vals), max(vals)) if vals else (0.0, 1.0)
    head = "".join(f"<th class='rot'><span>{_e(s)}</span></th>" for s in states)
    segments = rank.get("segments", list(range(1, len(mat) + 1)))
    rows = []
    for seg, row in zip(segments, mat, strict=True):
        finite = [row[j] for j in ranked if math.isfinite(row[j])]
        best = min(finite) if finite else None
        cells = []
        for s, v in zip(states, row, strict=True):
            if s in free:
                cells.append(f"<td class='n free' title='no active constraints'>{v:.3f}*</td>")
            elif not math.isfinite(v):
                cells.append("<td class='n'>n/a</td>")
            else:
                b = " best" if v == best else ""
                cells.append(f"<td class='n{b}' style='background:{_heat(v, lo, hi)}'>{v:.3f}</td>")
        rows.append(f"<tr><th>{_e(seg)}</th>{''.join(cells)}</tr>")
    return (
        f"<table class='heat'><thead><tr><th>segment</th>{head}</tr></thead>"
        f"<tbody>{''.join(rows)}</tbody></table>"
    )


def _summary_table(summary: Any) -> str:
    rows = []
    for t in summary.tasks:
        models = "<br>".join(
            f"{m['segment']}: {_e(m['surface'] or '—')} / {_e(m['volume'] or '—')}"
            for m in t.models
        )
        top = (
            "<br>".join(f"{_e(b['segment'])}: {_e(b['state'])}" for b in t.top_transferred)
            if t.top_transferred
            else "not available in this version"
        )
        tr = t.trials

        def sr(role: str, tr: dict[str, Any] = tr) -> str:
            sm = tr.get(f"{role}/spacemouse")
            emg = tr.get(f"{role}/emg")
            if sm is None:
                return "not available in this version"
            return f"{_pct(sm['success_rate'])} / {_pct(emg['success_rate'] if emg else None)}"

        def med(role: str, tr: dict[str, Any] = tr) -> str:
            sm = tr.get(f"{role}/spacemouse")
            return "—" if sm is None else _num(sm["median_time_s"], ".1f", " s")

        ratio = t.shared_direct_ratio
        ratio_txt = (
            " · ".join(
                f"{role} {ratio[role]:.2f}" for role in ("learned", "library") if ratio.get(role)
            )
            or "no direct baseline"
        )
        rows.append(
            f"<tr><td><a href='#{_e(t.task)}'>{_e(t.task)}</a></td>"
            f"<td class='n'>{t.segments}</td><td>{models}</td><td>{top}</td>"
            f"<td>{sr('learned')}</td><td>{sr('library')}</td>"
            f"<td>{med('learned')} · {med('library')}</td><td>{ratio_txt}</td></tr>"
        )
    return (
        "<table class='summary'><thead><tr><th>task</th><th>segments</th>"
        "<th>chosen models (surface / volume)</th>"
        "<th>top transferable library state (L_IM+AC relative to free motion)</th>"
        "<th>success learned (spacemouse / EMG)</th><th>success library (spacemouse / EMG)</th>"
        "<th>median time learned · library</th><th>shared/direct time ratio</th></tr></thead>"
        f"<tbody>{''.join(rows)}</tbody></table>"
    )


def _trials_table(runs: dict[str, Any]) -> str:
    rows = []
    for key, r in runs.items():
        ts = r["trials"]
        mean = lambda k, ts=ts: sum(t[k] for t in ts) / len(ts)  # noqa: E731
        marks = "".join("●" if t["success"] else "○" for t in ts)
        rows.append(
            f"<tr><td>{_e(key)}</td><td>{_e(r['skill'])}</td><td>{_e(r['control'])}</td>"
            f"<td class='n'>{len(ts)}</td><td class='n'>{_pct(r['success_rate'])}</td>"
            f"<td class='marks' title='● success ○ failure, trial 0 first'>{marks}</td>"
            f"<td class='n'>{_num(r['median_time_s'], '.1f', ' s')}</td>"
            f"<td class='n'>{mean('spill_ml'):.0f}</td>"
            f"<td class='n'>{max(t['max_force_n'] for t in ts):.1f}</td>"
            f"<td class='n'>{sum(t['safety_stops'] for t in ts)}</td>"
            f"<td class='n'>{mean('mode_switches'):.1f}</td></tr>"
        )
    return (
        "<table class='trials'><thead><tr><th>run</th><th>skill</th><th>control</th>"
        "<th>trials</th><th>success</th><th>per trial</th><th>median time (successes)</th>"
        "<th>mean spill (ml)</th><th>max force (N)</th><th>safety stops</th>"
        "<th>mean mode switches</th></tr></thead><tbody>" + "".join(rows) + "</tbody></table>"
    )


def _yaml_block(ident: str, title: str, href: str, text: str) -> str:
    return (
        f"<div class='yaml'><div class='yh'><a href='{_e(href)}'>{_e(title)}</a>"
        f"<button type='button' class='copy' data-target='{_e(ident)}'>copy</button></div>"
        f"<pre id='{_e(ident)}'>{_e(text)}</pre></div>"
    )


def _segments_table(doc: Any) -> str:
    rows = []
    for k, seg in enumerate(doc.segments):
        dur = [t1 - t0 for t0, t1 in seg.times]
        src = "—" if k == 0 else str(doc.boundaries[k - 1].demo)
        rows.append(
            f"<tr><td class='n'>{k}</td><td>{_e(seg.event)}</td><td class='n'>{src}</td>"
            f"<td class='n'>{min(dur):.2f}–{max(dur):.2f}</td></tr>"
        )
    return (
        "<table><thead><tr><th>segment</th><th>opened by</th><th>boundary from demo</th>"
        "<th>duration (s) min–max</th></tr></thead><tbody>" + "".join(rows) + "</tbody></table>"
    )


def _task_section(t: Any, data: dict[str, Any], out_root: Path) -> str:
    f = t.files
    parts = [f"<section id='{_e(t.task)}'><h2>{_e(t.task)}</h2>"]
    secs = ", ".join(f"{k} {v:.1f} s" for k, v in t.stage_seconds.items())
    parts.append(
        f"<p>{t.n_demos} demonstrations of <code>{_e(data['task'].object)}</code>; "
        f"stage times: {_e(secs)}.</p>"
    )
    links = [
        ("segments.json", f["segments"]),
        ("fits.json", f["fits"]),
        ("constraint meshes (.glb)", f["meshes"]),
        ("trials.json", f["trials"]),
        ("trace of one trial (MCAP, opens in Foxglove)", f["trace"]),
    ]
    for extra, label in (("rank", "rank.json"), ("learned_yaml", "learned skill (YAML)")):
        if extra in f:
            links.append((label, f[extra]))
    parts.append(
        "<p class='files'>"
        + " · ".join(f"<a href='{_e(h)}'>{_e(n)}</a>" for n, h in links)
        + "</p>"
    )
    if not t.learned.get("available"):
        parts.append(f"<p class='na'>{_e(t.learned.get('reason', ''))}</p>")

    parts.append("<h3>Segmentation (§6.3.2)</h3>")
    parts.append(
        f"<img src='{_e(f['segments_plot'])}' alt='segmentation of {_e(t.task)}' "
        "class='fig' loading='lazy'>"
    )
    parts.append(_segments_table(data["segments"]))

    parts.append("<h3>Constraint fits (§6.3.3, as Table 6.1)</h3>")
    parts.append(
        f"<img src='{_e(f['fits_plot'])}' alt='fitted models of {_e(t.task)}' "
        "class='fig' loading='lazy'>"
    )
    st = data["fits"]["settings"]
    parts.append(
        f"<p>M = {st['restarts']} restarts, α = {st['alpha']}, β = {st['beta']}, "
        f"seed {st['seed']}; the suggested model of each class is bold.</p>"
    )
    parts.append("<div class='fits'>")
    for seg in data["fits"]["segments"]:
        ev = f" (opened by {_e(seg['event'])})" if seg.get("event") else ""
        parts.append(
            f"<div class='fitcell'><h4>segment {seg['index']}{ev}, {seg['n_poses']} poses</h4>"
            f"{fit_table(seg)}</div>"
        )
    parts.append("</div>")

    if t.kmp is not None:
        km = t.kmp
        seg = km["meta"]["segment"]
        inside = ", ".join(f"{100 * v:.0f} %" for v in km["meta"]["inside_fraction"])
        parts.append(f"<h3>KMP generalized cylinder of segment {seg} (Chapter 7)</h3>")
        parts.append(
            f"<p>GMM/GMR reference of the {km['meta']['n_demos']} aligned demonstrations, "
            f"N = {km['n_inputs']} inputs, kernel {_e(km['settings'].get('kernel', ''))}, "
            f"std threshold {km['std_threshold']:g}; mean path {km['path_length']:.3f} m in "
            f"<code>{_e(km['frame'])}</code>. Samples inside the cylinder per demonstration: "
            f"{_e(inside)}. Files: <a href='{_e(f['kmp'])}'>{_e(Path(f['kmp']).name)}</a> · "
            f"<a href='{_e(f['kmp_mesh'])}'>{_e(Path(f['kmp_mesh']).name)}</a> (mesh). "
            + (
                f"The learned skill's state <code>{_e(km['learned_state'])}</code> is "
                "constrained by this cylinder (a <code>kmp:</code> active constraint, "
                "§7.3.1; <code>sctlearn build --select "
                f"{seg + 1}=KMP</code>).</p>"
                if km.get("learned_state")
                else "No learned skill uses it.</p>"
            )
        )
        parts.append(
            f"<img src='{_e(f['kmp_plot'])}' alt='KMP of segment {seg} of {_e(t.task)}' "
            "class='fig' loading='lazy'>"
        )

    parts.append("<h3>Ranking against the library (§6.3.4, as Table 6.2)</h3>")
    if "rank" in data:
        rk = data["rank"]
        parts.append(
            f"<p>Segments (rows, numbered from 1 as <code>sctlearn build</code> names them) "
            f"against the {len(rk['states'])} states of the bound library skills (columns); "
            "m + 0.2 m/rad · rad, lower is closer; each segment's best state is outlined; "
            "* marks states without active constraints (L_AC is 0 by definition, not "
            "ranked).</p>"
        )
        for metric, label in (("L_AC", "L_AC (eq. 6.4)"), ("L_IM_AC", "L_IM+AC (eq. 6.5)")):
            parts.append(f"<h4>{label}</h4><div class='svgwrap'>{rank_table(rk, metric)}</div>")
        if rk.get("skipped"):
            parts.append(
                "<p>Not ranked: "
                + "; ".join(f"{_e(s['skill'])} ({_e(s['reason'])})" for s in rk["skipped"])
                + "</p>"
            )
    else:
        parts.append("<p class='na'>ranking: not available in this version</p>")

    skills = data["skills"]
    for role in ("learned", "library"):
        if role not in skills:
            continue
        sk = skills[role]
        what = "learned skill" if role == "learned" else "hand-written library skill"
        parts.append(f"<h3>State machine of the {what} <code>{_e(sk.name)}</code></h3>")
        parts.append(f"<div class='svgwrap'>{fsm_svg(sk)}</div>")
        href = f["learned_yaml"] if role == "learned" else f["library_yaml"]
        parts.append(
            _yaml_block(
                f"yaml-{t.task}-{role}",
                Path(href).name,
                href,
                (out_root / href).read_text(encoding="utf-8"),
            )
        )

    parts.append("<h3>Simulated trials (§3.4)</h3>")
    parts.append(
        "<p>Spacemouse and EMG users in shared control, and the spacemouse user in direct "
        "control where the simulator has a baseline; trial k is seeded with (seed, k), as "
        "<code>sctlearn run --seed</code>.</p>"
    )
    parts.append(_trials_table(data["runs"]))
    tr = data["trace"]
    parts.append(
        f"<p>Trace: <a href='{_e(f['trace'])}'>{_e(Path(f['trace']).name)}</a> — trial 0 of the "
        f"{_e(tr['role'])} skill <code>{_e(tr['skill'])}</code> with the spacemouse user "
        f"({'success' if tr['trial']['success'] else 'failure'}, "
        f"{tr['trial']['time_s']:.1f} s); states "
        f"{_e(' → '.join(tr['trial']['states_visited']))}.</p>"
    )
    parts.append("</section>")
    return "\n".join(parts)


CSS = """
body{font:14px/1.45 system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0 auto;
max-width:1200px;padding:0 20px 40px;color:#1d232a}
h1{margin:24px 0 4px} h2{border-top:2px solid #d0d7de;padding-top:18px;margin-top:36px}
table{border-collapse:collapse;margin:8px 0 14px} th,td{border:1px solid #d0d7de;padding:3px 7px;
vertical-align:top} th{background:#f3f5f7;text-align:left} td.n{text-align:right;
font-variant-numeric:tabular-nums} tr.chosen td{font-weight:700}
td.best{font-weight:700;outline:2px solid #1d232a}
td.free{color:#8c959f;background:#f6f8fa} .heat th.rot span{writing-mode:vertical-rl;
transform:rotate(180deg);white-space:nowrap} .marks{letter-spacing:1px}
.fig{max-width:100%;border:1px solid #d0d7de} .fits{display:flex;flex-wrap:wrap;gap:14px}
.fitcell h4{margin:6px 0 0} .na{color:#8a5300;background:#fff8e6;padding:6px 10px;
border-left:3px solid #d4a72c} .files a{white-space:nowrap} code{background:#f3f5f7;
padding:0 3px;border-radius:3px} .yaml{border:1px solid #d0d7de;border-radius:6px;margin:8px 0}
.yh{display:flex;justify-content:space-between;align-items:center;background:#f3f5f7;
padding:4px 8px} .yaml pre{margin:0;padding:8px 10px;max-height:420px;overflow:auto;
font-size:12px} button.copy{cursor:pointer} .svgwrap{overflow-x:auto}
svg.fsm .st{fill:#f6f8fa;stroke:#57606a} svg.fsm .sn{font:bold 13px sans-serif}
svg.fsm .sl{font:11px monospace;fill:#24292f} svg.fsm .pl{font:10px sans-serif;fill:#0550ae}
svg.fsm .tr{stroke:#0550ae;fill:none;stroke-width:1.4} svg.fsm .ahp,svg.fsm .dot,
svg.fsm .exi{fill:#24292f} svg.fsm .ex{fill:none;stroke:#24292f;stroke-width:1.5}
"""

JS = """
document.querySelectorAll('button.copy').forEach(function (b) {
  b.addEventListener('click', function () {
    var text = document.getElementById(b.dataset.target).textContent;
    function done() { b.textContent = 'copied'; setTimeout(function () {
      b.textContent = 'copy'; }, 1500); }
    if (navigator.clipboard && window.isSecureContext) {
      navigator.clipboard.writeText(text).then(done, function () { fallback(text); done(); });
    } else { fallback(text); done(); }
  });
});
function fallback(text) {
  var ta = document.createElement('textarea'); ta.value = text; document.body.appendChild(ta);
  ta.select(); try { document.execCommand('copy'); } catch (e) {} ta.remove();
}
"""


def render_page(summary: Any, datas: list[dict[str, Any]], out_root: Path) -> str:
    """The whole ``index.html`` as a string."""
    st = summary.settings
    sections = "\n".join(
        _task_section(t, d, out_root) for t, d in zip(summary.tasks, datas, strict=True)
    )
    cmd = (
        f"sctlearn demo {' '.join(st['tasks']) if len(st['tasks']) < 4 else 'all'} "
        f"--trials {st['trials']} --jobs {st['jobs']}"
    )
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        "<title>sctlearn demo — skills learned from demonstrations</title>"
        "<link rel='icon' href='data:,'>"
        f"<style>{CSS}</style></head><body>"
        "<h1>Skills learned from demonstrations</h1>"
        f"<p>sctlearn {_e(summary.version)} · <code>{_e(cmd)}</code> · "
        f"M = {st['restarts']} CMA-ES restarts, seed {st['seed']}, {st['trials']} trials per "
        f"run · wall time {summary.wall_seconds:.0f} s · "
        "machine-readable: <a href='summary.json'>summary.json</a></p>"
        "<h2 id='summary'>Summary</h2>"
        + _summary_table(summary)
        + "<p>Success rates are over the simulated trials (task success as in docs/sim.md); "
        "median times over successful trials; the time ratio is the spacemouse median in "
        "shared control over the direct-control median (below 1: the skill is faster).</p>"
        + sections
        + f"<script>{JS}</script></body></html>\n"
    )


def write_report(root: Path, summary: Any, datas: list[dict[str, Any]]) -> Path:
    """Write ``index.html`` into ``root`` (atomically); returns its path."""
    path = Path(root) / "index.html"
    write_text(path, render_page(summary, datas, Path(root)))
    return path
