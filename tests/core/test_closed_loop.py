"""Full loop on the SYNTHETIC push world: Explorer (10 pushes) then Tracker on a 0.15 m circle."""

import numpy as np
from unopush.core.execution import ExecutionConfig
from unopush.core.gp import PushModels
from unopush.core.mpc import MPCConfig
from unopush.core.session import Explorer, TickInput, Tracker
from unopush.core.synthetic import BOX_B, CYLINDER_X, SyntheticPushWorld
from unopush.core.trajectories import anchor_at, circle, tracking_errors

#: Bound on the circle MAE in the synthetic world (m); measured about 1 mm (seed 0).
MAE_BOUND_M = 0.004
FAST_TRAVEL = ExecutionConfig(travel_speed_mps=0.2)  # quicker repositioning keeps the test short


def explore(obj, seed):
    rng = np.random.default_rng(seed)
    w = SyntheticPushWorld(obj, rng=np.random.default_rng(seed + 100))
    e = Explorer(10, FAST_TRAVEL, rng)
    pose, pusher = w.pose, w.pusher
    for _ in range(5000):
        out = e.tick(TickInput(pose, pusher))
        if out.done or out.phase == "failed":
            break
        pose, pusher = w.step(out.path, out.speed_mps, 0.05)
    assert out.done and len(e.dataset) == 10
    return PushModels().fit(e.dataset, rng=rng)


def track(models, obj, online, seed, mpc):
    w = SyntheticPushWorld(obj, rng=np.random.default_rng(seed + 200))
    ref = anchor_at(circle(0.15), w.pose)
    tr = Tracker(models.copy(), ref, mpc, FAST_TRAVEL, online, np.random.default_rng(seed))
    pose, pusher = w.pose, w.pusher
    while True:
        out = tr.tick(TickInput(pose, pusher))
        if out.phase in ("done", "failed"):
            break
        pose, pusher = w.step(out.path, out.speed_mps, 0.05)
    mae, _ = tracking_errors(np.array(tr.path)[:, :2], ref)
    return out, mae


def test_learn_then_track_circle():
    models = explore(CYLINDER_X, 0)
    out, mae = track(models, CYLINDER_X, True, 0, MPCConfig(samples=0))
    assert out.phase == "done", out.failure
    assert mae < MAE_BOUND_M


def test_online_update_beats_no_update_after_transfer():
    models = explore(CYLINDER_X, 0)
    _, mae_on = track(models, BOX_B, True, 0, MPCConfig(samples=0))
    _, mae_off = track(models, BOX_B, False, 0, MPCConfig(samples=0))
    assert mae_on < mae_off
