"""The BEV pair and the single frame are drawn by one path: the pair's frames equal two single renders."""
import numpy as np

from react_cosim.vehicle.react import bev


def test_pair_frames_equal_single_renders_anchored_at_now():
    cfg = bev.BevConfig()
    rng = np.random.default_rng(3)
    ego_now = np.array([100.0, 50.0, 0.3, 4.6, 1.9])
    ego_past = ego_now - np.array([5.0, 1.5, 0.02, 0.0, 0.0])
    agents = np.column_stack([100 + rng.uniform(-10, 40, 12), 50 + rng.uniform(-20, 20, 12),
                              rng.uniform(0, 6.28, 12), np.full(12, 4.6), np.full(12, 1.8)])
    past = agents - np.array([3.0, 0.5, 0.0, 0.0, 0.0])
    pair = bev.render_pair((ego_now, agents), (ego_past, past), cfg)
    pose = (ego_now[0], ego_now[1], ego_now[2])
    assert np.array_equal(pair[0], bev.render(ego_now, agents, cfg, anchor_pose=pose))
    assert np.array_equal(pair[1], bev.render(ego_past, past, cfg, anchor_pose=pose))
    assert not np.array_equal(pair[0], pair[1])
    assert (pair[0] == bev.EGO_RGB).all(axis=-1).sum() > 4 and (pair[0] == bev.AGENT_RGB).all(axis=-1).sum() > 4
