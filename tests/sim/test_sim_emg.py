"""The EMG user model (docs/sim.md "The EMG person", thesis §3.3.1, §5.1, §5.4) and the task
policies the EMG goals exposed (the drawer person's push → press, fine positioning)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sctlearn.errors import ArgumentError
from sctlearn.sim.users import (
    EMG_PROFILES,
    NOVICE,
    EmgParams,
    EmgUser,
    make_user,
    sample_params,
)


def _steady(user: EmgUser, u: np.ndarray, n: int = 150) -> np.ndarray:
    """Outputs of ``n`` cycles of a constant intention, after 1 s of settling."""
    return np.array([user.command(u, False)[0] for _ in range(n)])[30:]


def test_trained_output_is_proportional_not_quantised():
    # no rest noise and no dropouts: the decoded command follows the effort's size
    p = EmgParams(rest_noise=0.0, dropout_rate=0.0)
    for mag in (0.15, 0.3, 0.6, 0.9):
        out = _steady(EmgUser(1, params=p), np.array([mag, 0.0, 0.0]))
        assert np.mean(out[:, 0]) == pytest.approx(mag, rel=0.1)
    # small commands exist (the old model's smallest was 0.5)
    small = _steady(EmgUser(2, params=p), np.array([0.15, 0.0, 0.0]))
    assert 0.1 < np.median(np.linalg.norm(small, axis=1)) < 0.25


def test_three_axes_at_once():
    out = _steady(EmgUser(4, params=EmgParams(dropout_rate=0.0)), np.array([0.5, -0.5, 0.5]))
    m = out.mean(axis=0)
    np.testing.assert_allclose(m, [0.5, -0.5, 0.5], atol=0.1)


def test_effort_beyond_the_gp_range_decodes_as_null():
    e = EmgUser(5, params=EmgParams(dropout_rate=0.0))
    out = _steady(e, np.array([1.4, 0.0, 0.0]))
    assert not np.any(out)  # §5.4: stronger signals fall outside the training distribution
    assert e.saturated > 0


def test_bandwidth_and_delay_of_a_step():
    p = EmgParams(noise=0.0, rest_noise=0.0, dropout_rate=0.0, direction_error_deg=0.0)
    e = EmgUser(6, params=p)
    x = np.array([e.command(np.array([0.8, 0.0, 0.0]), False)[0][0] for _ in range(60)])
    dt = 1.0 / 30.0
    first = int(np.argmax(x > 0)) * dt
    # nothing before the reaction delay; the threshold (0.1) is crossed right after it
    assert p.delay_s - dt <= first <= p.delay_s + 3 * dt
    # first-order low-pass: 63 % of the step one time constant after the delay
    tau = 1.0 / (2 * math.pi * p.lowpass_hz)
    k63 = int(np.argmax(x >= 0.63 * 0.8)) * dt
    assert k63 - p.delay_s == pytest.approx(tau, abs=2 * dt)


def test_profiles_sample_within_their_documented_ranges():
    rng = np.random.default_rng(0)
    for _ in range(50):
        t = sample_params("emg", rng)
        n = sample_params("emg_novice", rng)
        assert t.experience == "trained" and n.experience == "novice"
        assert 0.2 <= t.delay_s <= 0.35 and 0.3 <= n.delay_s <= 0.5
        assert 0.08 <= t.noise <= 0.15 and 0.25 <= n.noise <= 0.40
        assert 2.0 <= t.lowpass_hz <= 3.0 and 2.0 <= n.lowpass_hz <= 3.0
        assert 0.92 <= t.trigger_reliability <= 0.98 and 0.65 <= n.trigger_reliability <= 0.85
        assert t.min_command == pytest.approx(1.3 * t.threshold) and n.min_command == 0.0
        assert t.overdrive == 1.0 and 1.3 <= n.overdrive <= 1.8
        assert t.false_trigger_rate == 0.0 and n.false_trigger_rate > 0
    assert EMG_PROFILES == ("trained", "novice")
    assert make_user("emg_novice", 0).p == NOVICE
    with pytest.raises(ArgumentError, match="experience"):
        EmgParams.sample(rng, "expert")


def test_novice_triggers_less_reliably_and_spuriously():
    def stats(params):
        hits, false = 0, 0
        for seed in range(40):
            e = EmgUser(seed, params=params)
            for _k in range(60):  # 2 s of driving a command, then a wish to trigger
                e.command(np.array([0.6, 0.0, 0.0]), False)
            false += e.false_triggers
            got = [e.command(np.zeros(3), k < 3)[1] for k in range(30)]
            hits += any(got)
        return hits, false

    th, tf = stats(EmgParams())
    nh, nf = stats(NOVICE)
    assert tf == 0 and nf > 0
    assert th > nh


def test_trained_emg_person_opens_the_drawer_nominally():
    """The nominal trained EMG person (reference values, exact perception) opens the drawer;
    before the policy fix the person pressed down in free air and gave up."""
    from sctlearn.sim import run_trials

    rep = run_trials("open_drawer", "kitchen", "emg", trials=1, seed=0, vary=False)
    t = rep.trials[0]
    assert t.success, t.outcome
    assert t.states_visited[-2:] == ["pull_open", "exit"]
    assert t.outcome["longest_stall_s"] < 10.0


def test_drawer_person_presses_only_at_the_front():
    """The person switches from pushing to pressing only when they see the palm at the drawer
    front (not after standing still anywhere within 5 cm of it)."""
    from sctlearn.sim.perception import Observation
    from sctlearn.sim.tasks import OpenDrawer

    task = OpenDrawer()
    H = np.eye(4)
    H[:3, :3] = np.diag([-1.0, -1.0, 1.0])  # yaw π: the drawer opens along −x
    H[:3, 3] = [0.7, -0.3, 0.55]
    frames = {"grasp_frame": np.eye(4)}
    frames["grasp_frame"][:3, 3] = [0.03, 0.0, 0.02]

    class Ctx:
        target = "d"
        memory: dict = {"phase": "push", "still": 0.0}

    def run(along: float) -> str:
        ctx = Ctx()
        ctx.memory = {"phase": "push", "still": 0.0}
        G = (H @ frames["grasp_frame"])[:3, 3]
        hand = np.eye(4)
        hand[:3, 3] = G + along * H[:3, 0]
        for k in range(30):  # 3 s standing still
            obs = Observation(
                t=0.1 * k,
                hand=hand,
                fingers_closed=False,
                held=None,
                objects={"d": H},
                frames={"d": frames},
                opening={"d": 0.0},
                fill_ml={},
                flow_ml_s={},
                spilled_ml=0.0,
                user2world=np.eye(4),
            )
            task.goal(obs, ctx, EmgParams())
        return ctx.memory["phase"]

    assert run(0.035) == "push"  # 3.5 cm in front of the handle: keeps pushing
    assert run(-0.01) == "press"  # the palm at the front (1 cm behind the grasp frame)
