"""L_AC (eq. 6.4), L_IM+AC (eq. 6.5) and the evolution strategy of Algorithm 3 on synthetic
segments with known truth."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import line_segment

from sctlearn import se3
from sctlearn.errors import FrameError
from sctlearn.transfer import (
    ESConfig,
    SegmentData,
    SegmentFrame,
    StateProbe,
    bind_skill,
    closest_command,
    l_ac,
    score_state,
)
from sctlearn.transfer.metrics import displacement_indices

NOISE = 0.001  # m, per axis


def _seg(rng, **kw) -> SegmentData:
    H, t = line_segment(rng, **kw)
    return SegmentData(0, [H], [t])


def test_l_ac_inside_the_constraint_is_the_noise(rng, line_skill, line_binding):
    # perpendicular noise in 2 axes: E|d| = sigma*sqrt(pi/2) = 1.25 mm
    v = l_ac(line_skill, "slide", line_binding, _seg(rng, noise=NOISE))
    assert 0.8e-3 < v < 1.7e-3


def test_l_ac_grows_with_the_offset_from_the_constraint(rng, line_skill, line_binding):
    v = l_ac(line_skill, "slide", line_binding, _seg(rng, noise=0.0, offset=(0, 0.05, 0)))
    assert v == pytest.approx(0.05, abs=1e-9)


def test_l_ac_counts_the_orientation_with_alpha(rng, line_skill, line_binding):
    H, t = line_segment(rng, noise=0.0)
    H[:, :3, :3] = H[:, :3, :3] @ se3.so3_exp([0.0, 0.0, 0.1])  # 0.1 rad off the fixed RPY
    v = l_ac(line_skill, "slide", line_binding, SegmentData(0, [H], [t]))
    assert v == pytest.approx(se3.ALPHA * 0.1, abs=1e-9)


def test_state_without_constraints_has_l_ac_zero_by_definition(rng, line_skill, line_binding):
    s = score_state(line_skill, "free", line_binding, _seg(rng, offset=(0, 0.1, 0)), 0)
    assert s.l_ac == 0.0 and not s.constrained
    # a free translational mapping reproduces a translation: only the noise is left
    assert s.l_im_ac < 3 * NOISE


def test_l_im_ac_inside_the_constraint_is_small(rng, line_skill, line_binding):
    s = score_state(line_skill, "slide", line_binding, _seg(rng, noise=NOISE), 0)
    assert s.constrained and s.n_displacements == 119
    assert s.l_im_ac < 3 * NOISE
    off = score_state(
        line_skill, "slide", line_binding, _seg(rng, noise=NOISE, offset=(0, 0, 0.04)), 0
    )
    assert off.l_im_ac == pytest.approx(0.04, abs=3 * NOISE)


def test_l_im_ac_sees_a_mapping_that_cannot_move_along_the_path(rng, line_binding):
    from conftest import line_skill_dict

    from sctlearn.sct import load_skill

    blocked = load_skill(line_skill_dict(mapping=(0, "ty", "tz", 0, 0, 0)))
    seg = _seg(rng, noise=0.0)
    free = score_state(load_skill(line_skill_dict()), "slide", line_binding, seg, 0).l_im_ac
    stuck = score_state(blocked, "slide", line_binding, seg, 0).l_im_ac
    # each displacement along x is 1.2 mm; the x-less mapping cannot produce it
    assert free < 2e-4
    assert stuck == pytest.approx(0.06 / 50.0, rel=0.05)


def test_es_is_reproducible_with_a_seed(rng, line_skill, line_binding):
    seg = _seg(rng, n=60, noise=NOISE)
    a = score_state(line_skill, "slide", line_binding, seg, 7)
    b = score_state(line_skill, "slide", line_binding, seg, 7)
    c = score_state(line_skill, "slide", line_binding, seg, 8)
    assert a == b
    assert c.l_im_ac == pytest.approx(a.l_im_ac, rel=0.05)


def test_es_finds_the_command_of_a_known_displacement(line_skill, line_binding):
    H0, _ = line_segment(np.random.default_rng(0), n=2, noise=0.0)
    probe = StateProbe(line_skill, "slide", line_binding, H0[0])
    u_true = np.array([0.6, 0.0, 0.0])  # user frame = kitchen wheelchair frame
    dt = 1 / 30
    target = probe.step(u_true[None], H0[0], dt)[0]
    res = closest_command(probe, H0[0], target, np.zeros(3), dt, np.random.default_rng(1))
    assert res.cost < 2e-5  # 20 µm of a 4.8 mm step
    assert res.generations >= 2 and res.evaluations == 64 * res.generations


def test_batched_step_equals_looped_previews(rng, line_skill, line_binding):
    H, _ = line_segment(rng, n=3, noise=0.003)
    probe = StateProbe(line_skill, "slide", line_binding, H[0])
    U = np.clip(rng.normal(0, 0.6, (64, 3)), -1, 1)
    a = probe.step(U, H[1], 0.02, batched=True)
    b = probe.step(U, H[1], 0.02, batched=False)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_batched_es_equals_looped_es(rng, line_skill, line_binding):
    seg = _seg(rng, n=30, noise=NOISE)
    a = score_state(line_skill, "slide", line_binding, seg, 3, batched=True)
    b = score_state(line_skill, "slide", line_binding, seg, 3, batched=False)
    assert a.l_im_ac == pytest.approx(b.l_im_ac, abs=1e-12)
    assert a.evaluations == b.evaluations


def test_displacement_subsampling_is_even_and_bounded():
    idx = displacement_indices([101, 51], 30)
    assert sum(len(i) for i in idx) == 30
    assert idx[0][0] == 0 and idx[0][-1] == 99 and idx[1][-1] == 49
    assert [len(i) for i in displacement_indices([10], None)] == [9]


def test_es_config_is_checked():
    from sctlearn.errors import ArgumentError

    with pytest.raises(ArgumentError, match="popsize"):
        ESConfig(popsize=1)


def test_segments_not_in_an_object_frame_are_refused(line_skill):
    with pytest.raises(FrameError, match="not in an object frame"):
        bind_skill(line_skill, SegmentFrame(None))


def test_segments_in_the_frame_of_an_unrelated_object_are_refused(line_skill):
    with pytest.raises(FrameError, match=r"'red_mug\$0' \(class red_mug\), which is not"):
        bind_skill(line_skill, SegmentFrame("red_mug$0"))


def test_a_handle_of_another_class_binds_by_its_frames(line_skill):
    b = bind_skill(line_skill, SegmentFrame("cabinet_door$0"))
    assert b.bindings == {"target": "cabinet_door$0"}
    assert b.world.get("cabinet_door$0").cls.is_a("_drawer_handle")


def _orientation_only_skill():
    from conftest import line_skill_dict

    from sctlearn.sct import load_skill

    d = line_skill_dict()
    d["states"]["slide"]["active_constraints"] = d["states"]["slide"]["active_constraints"][:1]
    return load_skill(d)


def test_free_motion_baseline_of_a_line_state_is_the_part_it_removes(line_skill, line_binding):
    from sctlearn.transfer.metrics import MIN_SCALE, motion_scale

    seg = _seg(np.random.default_rng(0), noise=0.0)
    e_t, e_r = motion_scale(seg)
    # 120 poses 1.2 mm apart: p95 distance from the centroid is 0.95 of the half-length
    assert e_t == pytest.approx(0.95 * 119 * 1.2e-3 / 2, rel=0.02)
    assert e_r == pytest.approx(MIN_SCALE / se3.ALPHA)  # the orientation does not change
    s = score_state(line_skill, "slide", line_binding, seg, 0)
    # uniform directions: the Line keeps the along-track part, E|t_perp| = (pi/4) e_t, and
    # the orientation fix removes the whole rotation, alpha * e_r
    want = np.pi / 4 * e_t + se3.ALPHA * e_r
    assert s.baseline == pytest.approx(want, rel=0.04)
    assert s.motion == pytest.approx(e_t + se3.ALPHA * e_r, rel=1e-9)
    assert s.relative < 0.01 and s.restriction > 0.75


def test_free_motion_baseline_says_a_state_hardly_restricts(line_binding):
    from sctlearn.transfer.rank import MIN_RESTRICTION

    seg = _seg(np.random.default_rng(0), noise=0.0)
    # orientation fixed, position free: only the small rotational part of the negatives goes
    weak = score_state(_orientation_only_skill(), "slide", line_binding, seg, 0)
    assert weak.l_ac < 1e-9 and weak.restriction < MIN_RESTRICTION
    free = score_state(_orientation_only_skill(), "free", line_binding, seg, 0)
    assert free.baseline == 0.0 and free.restriction == 0.0 and free.relative == np.inf


def test_the_negatives_are_the_same_for_every_state(line_skill, line_binding):
    from sctlearn.transfer.metrics import free_motion_negatives

    seg = _seg(np.random.default_rng(0), noise=NOISE)
    a, b = free_motion_negatives(seg), free_motion_negatives(seg)
    np.testing.assert_array_equal(a[0][0], b[0][0])
    assert len(a[0][0]) == 8 * 120  # every pose (fewer than 240), 8 negatives each
