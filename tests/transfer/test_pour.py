"""A learned pour: demos that carry their object (the bundled ``demos/pour`` recordings).

The pour demos are recorded in the frame of ``bottle$0`` where it stood (its static ``/tf``),
with the bottle in the hand from the first sample. The build makes the bottle a held entity,
finds the mug it is poured into in the world file, re-expresses every number in the mug's
frame and turns the tilt into an AxialRotation of the bottle's tip (truth.json: a rotation
about the world x axis, 80-90 deg).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.errors import FrameError
from sctlearn.segment.document import read_segments
from sctlearn.transfer import build as B
from sctlearn.transfer.probe import default_world

REPO = Path(__file__).resolve().parents[2]
POUR = REPO / "demos" / "pour"


@pytest.fixture(scope="module")
def pour(tmp_path_factory) -> dict:
    from sctlearn.fit.pipeline import fit_segments, load_segments
    from sctlearn.io.load import load_demonstrations
    from sctlearn.segment.document import write_segments
    from sctlearn.segment.pipeline import segment_demonstrations

    d = tmp_path_factory.mktemp("pour")
    demos, records = [], []
    for path in sorted(POUR.glob("pour_0*.mcap")):
        for dm in load_demonstrations([path], time_base="header", object="bottle$0"):
            demos.append(dm.to_object_frame("bottle$0"))
            records.append({"time_base": "header", "path": str(path), "object": "bottle$0"})
    doc = segment_demonstrations(demos, method="auto", records=records)
    segs = d / "segs.json"
    write_segments(doc, segs)
    report = fit_segments(load_segments(segs), restarts=2, seed=0)
    fits = json.loads(json.dumps(report.document))
    doc = read_segments(segs, demos)
    built = B.build_skill(doc, fits, name="learned_pour", task="pour")
    out = d / "learned_pour.yaml"
    built.write(out)
    return {"doc": doc, "fits": fits, "built": built, "file": out}


def test_pour_demos_carry_the_bottle_to_the_mug(pour):
    stats = B._stats(pour["doc"])
    held = B._held_object(stats, "bottle$0", "bottle", default_world())
    assert held is not None
    assert held.receiver == "red_mug$0"
    assert (held.held_class, held.receiver_class) == ("bottle", "_mug")
    assert held.gap < 0.03  # truth: the spout ends 2 cm above the mug's opening
    # the bottle's tip in the hand: grasp_frame -> tip_frame of the bottle class
    assert np.linalg.norm(held.ee2tip[:3, 3]) == pytest.approx(np.hypot(0.045, 0.15), abs=1e-6)


def test_learned_pour_turns_the_tip_on_an_arc(pour):
    data = pour["built"].data
    assert data["entities"] == {
        "grasped": {"class": "bottle", "attached": True},
        "target": {"class": "_mug"},
    }
    assert data["correction"]["entity"] == "target"
    # approach, then tilt + pour + turn back on one arc (the pause and the turn back lie on it)
    assert pour["built"].states == ["segment_1", "segment_2"]
    tilt = data["states"]["segment_2"]
    assert tilt["parameters"]["velocity_limit_mode"] == "synchronized"
    box, arc = (ac["explicit_model"] for ac in tilt["active_constraints"])
    assert box["name"] == "Box" and arc["name"] == "AxialRotation"
    assert arc["frame"] == box["frame"] == "grasped.tip_frame"
    kw = arc["kwargs"]
    # truth: rotation about world x; the mug's frame is yawed by 90 deg (world x = -y of it)
    assert abs(kw["axis_direction"][1]) > 0.99
    # the tip's radius about the pivot: the spout moves from 10 cm beside / 19 cm above the
    # opening to 2 cm above it while turning by 80-90 deg (chord 0.19 m -> r 0.13-0.15 m)
    assert 0.12 < kw["radius"] < 0.17
    assert pour["built"].text.count("lies on this arc") == 2
    assert "-> the same state" not in pour["built"].text


def test_reexpressed_params_round_trip():
    rng = np.random.default_rng(0)
    M = se3.make_pose(se3.so3_exp(rng.normal(size=3)), rng.normal(size=3))
    params = {
        "point": [0.1, 0.2, 0.3],
        "direction": [0.0, 0.6, 0.8],
        "orientation": [0.0, 0.0, 0.0, 1.0],
        "range": [-0.1, 0.2],
    }
    back = B._reexpress("Prismatic", B._reexpress("Prismatic", params, M), se3.inv(M))
    for key in ("point", "direction", "orientation"):
        assert np.allclose(back[key], params[key], atol=1e-12)
    assert back["range"] == params["range"]
    moved = B._reexpress("Prismatic", params, M)
    assert np.allclose(moved["point"], (M @ np.r_[params["point"], 1.0])[:3])


def test_carried_object_without_a_receiver_is_one_error(pour):
    world = default_world()
    del world.instances["red_mug$0"]
    for oid in [i for i in world.instances if i.startswith("thermos")]:
        del world.instances[oid]
    with pytest.raises(FrameError) as exc:
        B._held_object(B._stats(pour["doc"]), "bottle$0", "bottle", world)
    msg = str(exc.value)
    assert "\n" not in msg and "carry 'bottle$0'" in msg and "nothing to express" in msg


@pytest.mark.filterwarnings("ignore:only one demonstration")
def test_drawer_demos_are_not_carried():
    from sctlearn.io.load import load_demonstrations
    from sctlearn.segment.pipeline import segment_demonstrations

    path = REPO / "demos" / "open_drawer" / "open_drawer_00.mcap"
    dm = load_demonstrations([path], time_base="header", object="drawer_handle$0")[0]
    doc = segment_demonstrations([dm.to_object_frame("drawer_handle$0")], method="auto")
    doc = doc.with_demos([dm.to_object_frame("drawer_handle$0")])
    assert (
        B._held_object(B._stats(doc), "drawer_handle$0", "kitchen_drawer", default_world()) is None
    )


#: 20 seeded spacemouse trials of the learned pour (fits at the thesis setting M = 20, as
#: ``sctlearn demo``) reach this: measured 75-80 %, asserted at 70 % so that a regression
#: shows; the goal (95 %) is not met (docs/transfer.md "Learned pour")
POUR_SPACEMOUSE_FLOOR = 0.70


@pytest.mark.slow
def test_learned_pour_in_simulation(pour, tmp_path):
    from sctlearn.fit.pipeline import fit_segments, load_segments
    from sctlearn.segment.document import write_segments
    from sctlearn.sim.runner import run_trials

    segs = tmp_path / "segs.json"
    write_segments(pour["doc"], segs)
    fits = json.loads(json.dumps(fit_segments(load_segments(segs), seed=0).document))
    built = B.build_skill(pour["doc"], fits, name="learned_pour", task="pour")
    assert built.states == ["segment_1", "segment_2"]
    built.write(tmp_path / "learned_pour.yaml")
    rate = run_trials(tmp_path / "learned_pour.yaml", user="spacemouse", trials=20, seed=0)
    print(f"learned pour, spacemouse: {rate.success_rate:.0%} of 20 trials")
    assert rate.success_rate >= POUR_SPACEMOUSE_FLOOR
