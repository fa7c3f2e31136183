"""Success tests of the known tasks (SPEC "Task success"), per trial."""

from __future__ import annotations

import math
from typing import Any

from sctlearn.sim.tasks import POUR_ML, _Ctx, _receiver_of


def _success(ctx: _Ctx, done: bool) -> tuple[bool, dict[str, Any]]:
    """SPEC "Task success" for the known tasks; reaching ``exit`` otherwise."""
    w = ctx.sim.world
    t = ctx.task
    out: dict[str, Any] = {"reached_exit": bool(done)}
    ok = bool(done)
    if t == "open_drawer" and ctx.target:
        q = w.get(ctx.target).q
        out["drawer_opening_m"] = q
        ok = q >= 0.25
    elif t == "open_cabinet" and ctx.target:
        q = w.get(ctx.target).q
        out["door_angle_deg"] = math.degrees(q)
        ok = q >= math.radians(60)
    elif t == "pour" and ctx.grasped:
        rec = _receiver_of(ctx)
        got = rec.received_ml if rec is not None else 0.0
        tilt = w.get(ctx.grasped).tilt()
        out.update(poured_ml=got, upright=tilt < math.radians(15))
        ok = got >= 0.9 * POUR_ML and w.spilled_ml == 0.0 and tilt < math.radians(15)
    elif t == "pick" and ctx.target:
        o = w.get(ctx.target)
        lifted = float(o.pose()[2, 3] - ctx.start_pose[ctx.target][2, 3])
        out["lifted_m"] = lifted
        ok = lifted >= 0.05 and w.attached == ctx.target
    elif t == "release" and ctx.grasped:
        o = w.get(ctx.grasped)
        bottom = w._lowest_point(o.pose(), o)
        on = w.attached is None and abs(bottom[2] - w.support_height(bottom)) < 0.01
        out.update(upright=o.tilt() < math.radians(10), on_surface=bool(on))
        ok = bool(on and o.tilt() < math.radians(10) and w.support_height(bottom) > 0)
    elif t == "drink" and ctx.grasped and ctx.drink_point is not None:
        out.update(rim_to_mouth_m=ctx.min_rim, max_tilt_deg=math.degrees(ctx.max_tilt))
        ok = bool(done) and ctx.min_rim < 0.03 and ctx.max_tilt < math.radians(20)
    return bool(ok), out
