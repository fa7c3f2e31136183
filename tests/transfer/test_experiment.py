"""The §6.4 experiment on the bundled recordings (thesis §6.4.1-6.4.3, Table 6.2).

Learn ``open_drawer`` from 3 bundled ``demos/open_drawer`` recordings (segment → fit → build
with the suggested models), rank 1 bundled ``open_cabinet`` recording against it, build
``open_cabinet`` from the transferred approach / push states plus a fitted door swing, and run
both learned skills on the simulated EDAN (20 spacemouse + 20 EMG trials each).

Segments are found by time (the segmenter is allowed to change its count): the cabinet's
approach holds t = 3 s, the push onto the handle t = 9 s and the door swing t = 14 s of the
recording (truth.json: approach 0.44-7.85 s, grasp 7.85-10.41 s, open 10.41-18.33 s); the
drawer's approach t = 2 s and push t = 6.3 s of ``open_drawer_00`` (truth: approach
0.44-4.90 s, push_forward 4.90-7.73 s).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.sct import load_skill
from sctlearn.segment.document import read_segments
from sctlearn.transfer.rank import rank_segments, segments_from_document

REPO = Path(__file__).resolve().parents[2]
runner = CliRunner()
pytestmark = pytest.mark.slow
#: the EMG goal (≥ 80 % of 20 seeded trials) for the trained EMG person of sim/users.py
#: (docs/sim.md "The EMG person"); measured 100 % (drawer) and 85 % (cabinet), docs/transfer.md
RATE_FLOORS = {("drawer", "emg"): 0.80, ("cabinet", "emg"): 0.80}


def _segment_at(doc: dict, t: float) -> int:
    """1-based number of the segment holding time ``t`` of the first demo."""
    for s in doc["segments"]:
        a, b = s["times"][0]
        if a <= t <= b:
            return s["index"] + 1
    raise AssertionError(f"no segment holds t = {t}")


def _fit(segs: Path, out: Path) -> None:
    from sctlearn.fit.pipeline import fit_segments, load_segments

    report = fit_segments(load_segments(segs), restarts=2, seed=0)  # every model
    out.write_text(json.dumps(report.document))


def _learn_and_rank(d: Path, drawer_files: list[str], cabinet: Path) -> dict:
    """Learn ``learned_drawer`` from ``drawer_files`` (segment → fit → build, suggested
    models) in ``d`` and rank the segments of ``cabinet`` against it."""
    dsegs, dfits, learned = d / "drawer_segs.json", d / "drawer_fits.json", d / "drawer.yaml"
    res = runner.invoke(
        app, ["segment", *drawer_files, "--object", "drawer_handle$0", "--out", str(dsegs)]
    )
    assert res.exit_code == 0, res.stderr
    _fit(dsegs, dfits)
    res = runner.invoke(
        app,
        [
            "build", str(dsegs), "--fits", str(dfits), "--name", "learned_drawer",
            "--task", "open_drawer", "--out", str(learned),
        ],
    )  # fmt: skip
    assert res.exit_code == 0, res.stderr
    csegs = d / "cabinet_segs.json"
    res = runner.invoke(
        app,
        [
            "segment", str(cabinet), "--object", "cabinet_door$0", "--force-on", "8",
            "--out", str(csegs),
        ],
    )  # fmt: skip
    assert res.exit_code == 0, res.stderr
    segs, frame = segments_from_document(read_segments(csegs))
    ranked = rank_segments(segs, frame, [load_skill(learned)], max_displacements=150)
    return {
        "dir": d,
        "learned": learned,
        "drawer_doc": json.loads(dsegs.read_text()),
        "cabinet_doc": json.loads(csegs.read_text()),
        "csegs": csegs,
        "rank": ranked,
    }


@pytest.fixture(scope="module")
def experiment(tmp_path_factory) -> dict:
    files = [str(REPO / "demos" / "open_drawer" / f"open_drawer_0{i}.mcap") for i in range(3)]
    cabinet = REPO / "demos" / "open_cabinet" / "open_cabinet_00.mcap"
    return _learn_and_rank(tmp_path_factory.mktemp("sec64"), files, cabinet)


def _argmin(res, row: int, mat) -> str:
    cols = [j for j, c in enumerate(res.constrained) if c]
    return res.states[min(cols, key=lambda j: mat[row, j])]


@pytest.mark.parametrize(
    ("t_cab", "t_drawer"),
    [pytest.param(3.0, 2.0, id="approach"), pytest.param(9.0, 6.3, id="push")],
)
def test_cabinet_segments_match_the_learned_drawer_states(experiment, t_cab, t_drawer):
    res, cab, dr = experiment["rank"], experiment["cabinet_doc"], experiment["drawer_doc"]
    row = _segment_at(cab, t_cab) - 1
    want = f"learned_drawer.segment_{_segment_at(dr, t_drawer)}"
    assert _argmin(res, row, res.l_ac) == want, (t_cab, res.l_ac[row])
    assert _argmin(res, row, res.l_im_ac) == want, (t_cab, res.l_im_ac[row])


def _swing_vs_matched(exp: dict, t_app: float, t_push: float, t_swing: float, t_dr: tuple):
    """The door swing's best cost over the constrained states (min of L_AC, L_IM+AC) and the
    costs of the approach / push at their matching drawer states (max of the two)."""
    res, cab, dr = exp["rank"], exp["cabinet_doc"], exp["drawer_doc"]
    matched = []
    for t_cab, t in zip((t_app, t_push), t_dr, strict=True):
        row = _segment_at(cab, t_cab) - 1
        col = res.states.index(f"learned_drawer.segment_{_segment_at(dr, t)}")
        matched.append(max(res.l_ac[row, col], res.l_im_ac[row, col]))
    swing = _segment_at(cab, t_swing) - 1
    cols = [j for j, c in enumerate(res.constrained) if c]
    best_swing = min(min(res.l_ac[swing, j], res.l_im_ac[swing, j]) for j in cols)
    return best_swing, matched


def test_door_swing_matches_no_state(experiment):
    best_swing, matched = _swing_vs_matched(experiment, 3.0, 9.0, 14.0, (2.0, 6.3))
    # thesis §6.4: the swing's best cost is at least 3x the matched ones (measured with
    # sctlearn fit's defaults on the regenerated demos: swing 0.168, approach 0.004 (L_IM+AC;
    # L_AC 0) — the learned approach funnel reaches twice the farthest demonstrated start;
    # without that the cabinet start 0.70 m from the handle lay 0.31 m beyond the 0.39 m
    # funnel: 0.117, 1.4x — push 0.003)
    assert best_swing >= 3.0 * max(matched), (best_swing, matched)
    # and the ranking says so: even its best state costs half of free motion or more
    assert _segment_at(experiment["cabinet_doc"], 14.0) in experiment["rank"].unmatched()


def _mid(truth: dict, k: int, phase: str) -> float:
    p = next(p for p in truth["demos"][k]["phases"] if p["name"] == phase)
    return 0.5 * (p["t_start"] + p["t_end"])


#: demonstrator seeds held out from every setting of the generator, the fit and the build
#: (the bundled demos are seed 0): measured swing / approach match 9.7x (seed 7), 37.6x
#: (seed 13) and 4.1x (seed 21), push matches 0.0025-0.0026. At seeds 7 and 21 the three
#: drawer approaches turn the hand by < 20°, so the learned approach also fixes the
#: orientation (build.MAX_ORIENTATION_SPREAD) and the cabinet approach, turning from its own
#: start, pays for it: 7° / 19° mean (0.025 / 0.065 of its 0.027 / 0.067; position 0.001)
HELD_OUT_SEEDS = (7, 13, 21)


@pytest.mark.parametrize("seed", HELD_OUT_SEEDS)
def test_sec64_on_held_out_demonstrator_seeds(tmp_path, seed):
    """The §6.4 ranking on freshly recorded demos of other seeds (`sctlearn record`): 3 drawer
    demos, 1 cabinet demo; segments found at the middle of truth.json's phases."""
    for task, n in (("open_drawer", 3), ("open_cabinet", 1)):
        res = runner.invoke(
            app,
            [
                "record", "--task", task, "--demos", str(n), "--seed", str(seed),
                "--out", str(tmp_path / task),
            ],
        )  # fmt: skip
        assert res.exit_code == 0, res.stderr
    files = sorted(str(f) for f in (tmp_path / "open_drawer").glob("*.mcap"))
    exp = _learn_and_rank(tmp_path, files, tmp_path / "open_cabinet" / "open_cabinet_00.mcap")
    dt = json.loads((tmp_path / "open_drawer" / "truth.json").read_text())
    ct = json.loads((tmp_path / "open_cabinet" / "truth.json").read_text())
    t_dr = (_mid(dt, 0, "approach"), _mid(dt, 0, "push_forward"))
    t_cab = [_mid(ct, 0, p) for p in ("approach", "grasp", "open")]
    res, cab, dr = exp["rank"], exp["cabinet_doc"], exp["drawer_doc"]
    for t_c, t_d in zip(t_cab[:2], t_dr, strict=True):
        row = _segment_at(cab, t_c) - 1
        want = f"learned_drawer.segment_{_segment_at(dr, t_d)}"
        assert _argmin(res, row, res.l_ac) == want, (seed, t_c, res.l_ac[row])
        assert _argmin(res, row, res.l_im_ac) == want, (seed, t_c, res.l_im_ac[row])
    best_swing, matched = _swing_vs_matched(exp, *t_cab, t_dr)
    assert best_swing >= 3.0 * max(matched), (seed, best_swing, matched)
    assert _segment_at(cab, t_cab[2]) in res.unmatched()


def test_build_open_cabinet_from_transferred_states_and_a_fitted_swing(experiment):
    d, cab, dr = experiment["dir"], experiment["cabinet_doc"], experiment["drawer_doc"]
    cfits = d / "cabinet_fits.json"
    _fit(experiment["csegs"], cfits)
    k_app, k_push, k_swing = (_segment_at(cab, t) for t in (3.0, 9.0, 14.0))
    learned = experiment["learned"]
    transfer = (
        f"{k_app}={learned}:segment_{_segment_at(dr, 2.0)},"
        f"{k_push}={learned}:segment_{_segment_at(dr, 6.3)}"
    )
    out = d / "cabinet.yaml"
    res = runner.invoke(
        app,
        [
            "build", str(experiment["csegs"]), "--fits", str(cfits), "--transfer", transfer,
            "--select", f"{k_swing}=AxialRotation", "--name", "learned_cabinet",
            "--task", "open_cabinet", "--out", str(out),
        ],
    )  # fmt: skip
    assert res.exit_code == 0, res.stderr
    data = yaml.safe_load(out.read_text())
    states = list(data["states"])
    drawer = yaml.safe_load(learned.read_text())["states"]
    src = f"segment_{_segment_at(dr, 2.0)}"
    got = data["states"][states[k_app - 1]]["active_constraints"]
    assert got == drawer[src]["active_constraints"]
    swing = data["states"][states[k_swing - 1]]["active_constraints"][-1]["explicit_model"]
    assert swing["name"] == "AxialRotation"
    # the fitted hinge axis is vertical (the cabinet door's hinge: truth.json axis_world z)
    axis = np.asarray(swing["kwargs"]["axis_direction"])
    assert abs(axis[2]) / np.linalg.norm(axis) > 0.98
    assert load_skill(out).task == "open_cabinet"


def _rate(skill: Path, user: str) -> float:
    from sctlearn.sim.runner import run_trials

    return run_trials(skill, user=user, trials=20, seed=0).success_rate


@pytest.fixture(scope="module")
def learned_cabinet(experiment) -> Path:
    out = experiment["dir"] / "cabinet.yaml"
    if not out.exists():
        test_build_open_cabinet_from_transferred_states_and_a_fitted_swing(experiment)
    return out


# with the spacemouse both learned skills meet the ≥ 95 % goal, with the trained EMG person the
# ≥ 80 % goal (RATE_FLOORS; docs/transfer.md "Learned skills in simulation")
@pytest.mark.parametrize(
    ("which", "user", "floor"),
    [
        ("drawer", "spacemouse", 0.95),
        ("drawer", "emg", RATE_FLOORS["drawer", "emg"]),
        ("cabinet", "spacemouse", 0.95),
        ("cabinet", "emg", RATE_FLOORS["cabinet", "emg"]),
    ],
)
def test_learned_skills_in_simulation(experiment, learned_cabinet, which, user, floor):
    skill = experiment["learned"] if which == "drawer" else learned_cabinet
    rate = _rate(skill, user)
    print(f"learned {which}, {user}: {rate:.0%} of 20 trials")
    assert rate >= floor
