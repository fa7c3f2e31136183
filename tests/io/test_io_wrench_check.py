"""check_wrench / wrench_is_informative: can a demonstration's wrench show contact?"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.errors import ArgumentError, UninformativeWrenchWarning
from sctlearn.io import (
    Demonstration,
    Provenance,
    check_wrench,
    load_demonstrations,
    wrench_is_informative,
)


def _demo(wrench, name="demo_a.mcap"):
    n = 200 if wrench is None else len(wrench)
    return Demonstration(
        t=np.arange(n) * 0.01,
        poses=se3.identity(n),
        wrench=wrench,
        source=Provenance(path=name),
    )


def test_live_noisy_wrench_is_informative(rng):
    W = rng.normal(scale=0.05, size=(200, 6))  # sensor noise only: still a live channel
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = check_wrench(_demo(W))
    assert res.informative and res.reason == "" and res.message == ""
    assert res.force_range > 0.1 and res.held_fraction == pytest.approx(1 / 200)


@pytest.mark.parametrize(
    ("make", "reason", "text"),
    [
        (lambda rng: np.zeros((200, 6)), "all zero", "wrench is all zero"),
        (
            lambda rng: (
                np.tile([1.0, -2.0, 12.4, 0.1, 0.0, 0.0], (200, 1))
                + rng.normal(scale=1e-4, size=(200, 6))
            ),
            "constant",
            "wrench is constant (force range",
        ),
        (
            lambda rng: np.where(
                (np.arange(200) < 150)[:, None],
                np.array([1.0, -2.0, 12.4, 0.1, 0.0, 0.0]),
                rng.normal(scale=3.0, size=(200, 6)),
            ),
            "held",
            "held at one value for 75% of the samples",
        ),
        (lambda rng: None, "no wrench", "has no wrench channel"),
    ],
)
def test_uninformative_wrench_warns_naming_the_demo(rng, make, reason, text):
    demo = _demo(make(rng))
    with pytest.warns(UninformativeWrenchWarning, match=r"^demo_a\.mcap: ") as rec:
        res = check_wrench(demo)
    assert not res.informative and res.reason == reason
    assert text in res.message and str(rec[0].message) == res.message
    with pytest.warns(UninformativeWrenchWarning):
        assert wrench_is_informative(demo) is False
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_wrench(demo, warn=False, name="mine").message.startswith("mine: ")


def test_held_fraction_threshold_is_a_parameter(rng):
    W = rng.normal(scale=3.0, size=(100, 6))
    W[:40] = W[0]  # 40 % held
    assert check_wrench(_demo(W), warn=False).informative
    res = check_wrench(_demo(W), warn=False, max_held=0.3)
    assert res.reason == "held" and res.held_fraction == pytest.approx(0.40)


@pytest.mark.parametrize("kw", [{"constant_tol": -1.0}, {"max_held": 0.0}, {"max_held": 1.5}])
def test_bad_thresholds_are_one_line_errors(kw):
    with pytest.raises(ArgumentError, match=r"must be"):
        check_wrench(_demo(np.zeros((10, 6))), **kw)


def test_bundled_demos_have_informative_wrench(repo_dir):
    demos = load_demonstrations(
        [repo_dir / "demos" / "open_drawer", repo_dir / "demos" / "samples" / "drawer_demo.mcap"]
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", UninformativeWrenchWarning)
        assert all(wrench_is_informative(d) for d in demos)


@pytest.mark.shared
def test_figueroa_fender_demos_0_and_1_are_flagged(datasets_dir):
    """SOURCE.txt of the set: demo 1's F/T is constant (dropout), demo 0 nearly constant."""
    folder = datasets_dir / "figueroa_wiping"
    path = folder / "demos_fender_processed_data.mat"
    if not path.is_file():
        pytest.skip("figueroa_wiping fender demos not present")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        demos = load_demonstrations([path])
    assert len(demos) == 3
    res = [check_wrench(d, warn=False) for d in demos]
    assert [r.reason for r in res] == ["held", "constant", ""]
    assert res[0].held_fraction == pytest.approx(0.80, abs=0.01)
    assert res[1].force_range < 1e-3
    assert res[2].force_range > 20.0  # demo 2 is a live 27 N wipe
    with pytest.warns(UninformativeWrenchWarning, match=r"demos_fender_processed_data\.mat\[1\]"):
        check_wrench(demos[1])
    # the circular-wiping demos and the PR2 cabinet doors (torques all zero, forces live) pass
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        others = load_demonstrations(
            [folder / "circular_wiping_dataset.mat", datasets_dir / "hrl_pr2_cabinet_door"]
        )
    assert len(others) == 7
    assert all(check_wrench(d, warn=False).informative for d in others)
