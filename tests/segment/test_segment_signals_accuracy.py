"""Accuracy per signal and for ``auto`` on the synthetic generator with ±30 % speed,
pauses, 2 mm / 1° / 1 N noise, short (1-4 cm) in-contact strokes and pure rotations.

Goal: ≥ 95 % of the true boundaries within ±3 % of the demo duration, ≤ 5 % spurious.
Development seeds (looked at while building the detectors): 100-109 of every task shape.
Held out (never run until the detectors were frozen): seeds 7000-7019 of every shape, and the
``pour_task``, ``pick_hold_task`` and ``pour_hold_task`` shapes entirely (the hold phases were
developed on ``random_hold_task`` seeds 100-109 only). The held-out runs are ``slow``; the
default suite runs one development case per shape and checks its boundary kinds exactly.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from segment_generator import (
    drawer_task,
    make_demos,
    pick_hold_task,
    pour_hold_task,
    pour_task,
    random_hold_task,
    random_mixed_task,
    random_press_task,
    random_rotation_task,
    random_task,
    score,
)

from sctlearn.segment.candidates import FAMILY
from sctlearn.segment.pipeline import segment_demonstrations

ROT_NOISE = np.deg2rad(1.0) / np.sqrt(3.0)  # 1° RMS rotation angle per sample
HELD_OUT = range(7000, 7020)

SHAPES = {
    "curvature": lambda rng: random_task(rng, contact=False),
    "orientation": random_rotation_task,
    "contact": lambda rng: random_task(rng, contact=True),
    "contact_change": random_press_task,
    "auto": random_mixed_task,
    "pour": lambda rng: pour_task(),
    "drawer": lambda rng: drawer_task(),
    "hold": random_hold_task,
    "pick_hold": lambda rng: pick_hold_task(),
    "pour_hold": lambda rng: pour_hold_task(),
}
#: boundary kinds (segment_generator.boundary_kinds) each single-signal method must find
KINDS = {
    "curvature": {"turn"},
    "orientation": {"rotation", "turn"},
    "contact": {"contact_on", "contact_off"},
    "contact_change": {"contact_change"},
}
#: what each boundary kind must be opened by under ``auto``
AUTO_FAMILY = {
    "turn": "turn",
    "rotation": "turn",
    "contact_change": "turn",
    "contact_on": "contact_on",
    "contact_off": "contact_off",
    "hold": "hold",
    "hold_end": "hold",
}


def _case(shape: str, seed: int):
    rng = np.random.default_rng(seed)
    spec = SHAPES[shape](rng)
    return make_demos(spec, 6, rng, noise=0.002, rot_noise=ROT_NOISE, force_noise=1.0)


def _run(shape: str, method: str, seeds) -> np.ndarray:
    tot = np.zeros(4, dtype=int)
    for seed in seeds:
        sd = _case(shape, seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            doc = segment_demonstrations(sd.demos, method=method)
        keep = [k for k, kd in enumerate(sd.kinds) if method == "auto" or kd in KINDS[method]]
        found = [np.array([b.times[i] for b in doc.boundaries]) for i in range(len(sd.demos))]
        durs = [d.duration for d in sd.demos]
        hit = score(found, [b[keep] for b in sd.boundaries], durs)
        spur = score(found, sd.boundaries, durs)  # spurious: near no true boundary at all
        tot += (hit[0], hit[1], hit[2], spur[3])
    return tot


@pytest.mark.parametrize(
    "shape",
    ["orientation", "contact_change", "auto", "pour", "hold"],
)
def test_development_case_boundary_kinds(shape):
    sd = _case(shape, 100)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        doc = segment_demonstrations(sd.demos, method="auto")
    assert [FAMILY[b.signal] for b in doc.boundaries] == [AUTO_FAMILY[k] for k in sd.kinds]
    found = [np.array([b.times[i] for b in doc.boundaries]) for i in range(6)]
    n_true, n_hit, n_found, n_spur = score(found, sd.boundaries, [d.duration for d in sd.demos])
    assert n_hit >= n_true - 1 and n_spur <= 1, (n_true, n_hit, n_found, n_spur)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("shape", "method"),
    [
        ("curvature", "curvature"),
        ("orientation", "orientation"),
        ("contact", "contact"),
        ("contact_change", "contact_change"),
        ("auto", "auto"),
        ("pour", "auto"),
        ("pour", "orientation"),
        ("drawer", "auto"),
        ("hold", "auto"),
        ("pick_hold", "auto"),
        ("pour_hold", "auto"),
    ],
)
def test_held_out_accuracy(shape, method):
    n_true, n_hit, n_found, n_spur = _run(shape, method, HELD_OUT)
    print(f"{shape} {method}: true {n_true} hit {n_hit} found {n_found} spurious {n_spur}")
    assert n_hit / n_true >= 0.95, (n_true, n_hit, n_found, n_spur)
    assert n_spur / max(n_found, 1) <= 0.05, (n_true, n_hit, n_found, n_spur)
