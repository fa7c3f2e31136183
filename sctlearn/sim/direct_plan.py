"""The simulated user's plan in direct control (the baseline, §3.4.4): sub-goals per mode."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.sim.tasks import POUR_ML, _Ctx, _receiver_of
from sctlearn.sim.users import DirectUser


def _toward(goal: NDArray, tol: float, slow: float = 0.03) -> Callable:
    def fn(ee: NDArray, ctx: _Ctx) -> tuple[NDArray, bool]:
        d = goal - ee[:3, 3]
        n = float(np.linalg.norm(d))
        R_user = ctx.sim.user2world()[:3, :3]
        u = R_user.T @ d / max(n, slow)
        return u, n < tol

    return fn


def _direct_plan(ctx: _Ctx, user: DirectUser) -> list[tuple[str, str, Callable]]:
    w = ctx.sim.world
    if ctx.task == "open_drawer":
        o = w.get(ctx.target)
        H = o.base
        axis = H[:3, 0]
        g = (H @ o.grasp2obj())[:3, 3]
        pre = g + 0.10 * axis
        grasp = g + np.array([0.0, 0.0, -0.004])

        def pull(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
            # pull along the drawer; the interface's direction error builds a lateral strain
            # that the user only corrects once noticed (DirectUser.strain_correction)
            R_user = c.sim.user2world()[:3, :3]
            f = c.sim.status.wrench[:3]
            fix = user.strain_correction(f - (f @ axis) * axis)
            d = axis if fix is None else (axis + fix) / math.sqrt(2.0)
            return R_user.T @ d, o.q >= 0.30

        return [
            ("to_pre_grasp", "translation", _toward(pre, 0.01)),
            ("to_grasp", "translation", _toward(grasp, 0.006, 0.02)),
            ("close", "gripper", lambda ee, c: (np.array([-1.0, 0, 0]), False)),
            ("pull", "translation", pull),
            ("open", "gripper", lambda ee, c: (np.array([1.0, 0, 0]), False)),
        ]
    # pour: bottle in the hand; spout over the receiver, tilt about the world x axis
    src = w.get(ctx.grasped)
    rec = _receiver_of(ctx)
    hgt = float(src.params.get("height", 0.2))
    theta0 = 1.9 - 1.4 * (src.fill_ml / max(src.capacity_ml, 1.0))
    top = rec.opening2world()

    def spout_after(ee: NDArray, tilt: float) -> NDArray:
        Rx = se3.so3_exp(np.array([-tilt, 0.0, 0.0]))
        obj = ee @ w.obj_in_ee
        rel = obj[:3, 3] + hgt * obj[:3, 2] - ee[:3, 3]
        return ee[:3, 3] + Rx @ rel

    def pre_position(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
        # an expert pre-compensates where the spout will be after tilting
        want = top + np.array([0.0, 0.0, 0.03])
        goal = ee[:3, 3] + (want - spout_after(ee, theta0 + 0.25))
        return _toward(goal, 0.01)(ee, c)

    def tilt_to(target: float, tol: float) -> Callable:
        def fn(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
            th = src.tilt()
            R_user = c.sim.user2world()[:3, :3]
            sgn = 1.0 if target > th else -1.0
            mag = min(1.0, abs(target - th) / 0.1)
            return R_user.T @ np.array([-sgn * mag, 0.0, 0.0]), abs(target - th) < tol

        return fn

    def correct(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
        obj = ee @ w.obj_in_ee
        spout = obj[:3, 3] + hgt * obj[:3, 2]
        d = top + np.array([0.0, 0.0, 0.04]) - spout  # over the centre, at least 4 cm above
        d[2] = max(d[2], 0.0)
        n = float(np.linalg.norm(d))
        R_user = c.sim.user2world()[:3, :3]
        return R_user.T @ d / max(n, 0.02), n < 0.01

    def pour_hold(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
        # watch the stream: tilt further while weak, hold while it flows, ease off on a gush
        q = src.flow_rate
        step = 0.3 if q < 25.0 else (0.0 if q < 70.0 else -0.3)
        R_user = c.sim.user2world()[:3, :3]
        obj = ee @ w.obj_in_ee
        spout = obj[:3, 3] + hgt * obj[:3, 2]
        # the stream moves off the opening, or the spout sinks towards the rim
        drifted = float(np.hypot(*(top[:2] - spout[:2]))) > 0.025 or spout[2] < top[2] + 0.012
        done = rec.received_ml >= 0.97 * POUR_ML
        return R_user.T @ np.array([-step, 0.0, 0.0]), done or drifted

    def upright_axis(ee: NDArray) -> NDArray:
        z = (ee @ w.obj_in_ee)[:3, 2]
        a = np.cross(z, [0.0, 0.0, 1.0])  # rotating about it brings the bottle upright
        n = float(np.linalg.norm(a))
        return a / n if n > 1e-9 else np.zeros(3)

    def stop_flow(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
        # tilt back until the stream stops, before switching modes to re-aim
        R_user = c.sim.user2world()[:3, :3]
        return R_user.T @ (0.5 * upright_axis(ee)), src.flow_rate <= 0.0

    def untilt(ee: NDArray, c: _Ctx) -> tuple[NDArray, bool]:
        th = src.tilt()
        R_user = c.sim.user2world()[:3, :3]
        return R_user.T @ (min(1.0, th / 0.1) * upright_axis(ee)), th < 0.05

    return [
        ("pre_position", "translation", pre_position),
        ("tilt_near", "rotation", tilt_to(theta0 - 0.05, 0.03)),
        ("correct", "translation", correct),
        ("pour", "rotation", pour_hold),
        ("stop_flow", "rotation", stop_flow),
        ("untilt", "rotation", untilt),
    ]
