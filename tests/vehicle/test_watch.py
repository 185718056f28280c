"""What an ego leaves for people: annotated views (hazard, plans, labels), episode videos (MP4 and
GIF read back), and in a run: dumps for the nominal planner too, one folder per seed and ego, and
a video of every step that ends on the collision."""
import numpy as np
import pytest
from conftest import ROOT

from react_cosim.vehicle.react import annotate, bev
from react_cosim.vehicle.watch import VIDEO_COLLISION_HOLD_FRAMES, EpisodeVideo

HIGHWAY = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"


def _pair(cfg):
    ego = np.array([0.0, 0.0, 0.0, 4.5, 1.8])
    agents = np.array([[20.0, 0.0, 0.0, 4.5, 1.8]])
    return bev.render_pair((ego, agents), (ego, agents), cfg)


def test_annotated_view_draws_hazard_and_plans_where_they_are():
    cfg = bev.BevConfig()
    pair = _pair(cfg)
    ov = annotate.Overlay(hazards_xy=np.array([[30.0, 0.0]]), nominal_xy=np.array([[0.0, 0.0], [25.0, 0.0]]),
                          fused_xy=np.array([[0.0, 0.0], [10.0, 3.0]]))
    img = annotate.annotated(pair, cfg, (0.0, 0.0, 0.0), 12.3, ov, ["hello"], title="t")
    s = annotate.SCALE
    assert img.shape[0] == cfg.size_px * s and img.shape[1] > 2 * cfg.size_px * s
    m = bev.map_to_bev((0.0, 0.0), 0.0, cfg)
    u, v = (m[:2, :2] @ np.array([30.0, 0.0]) + m[:2, 2]) * s
    patch = img[int(v) - 12:int(v) + 12, int(u) - 12:int(u) + 12].reshape(-1, 3)
    assert (patch == annotate.HAZARD_RGB).all(axis=1).any()  # the hazard box, 30 m ahead
    assert (img[:, : cfg.size_px * s].reshape(-1, 3) == annotate.FUSED_RGB).all(axis=1).any()
    past = img[:, cfg.size_px * s + 6: 2 * cfg.size_px * s + 6].reshape(-1, 3)
    assert not (past == annotate.FUSED_RGB).all(axis=1).any()  # plans only on the "now" panel
    assert (img[:20, :40] == 0).any()  # the black label band of the first panel


@pytest.mark.parametrize("fmt", ["mp4", "gif"])
def test_video_round_trip(tmp_path, fmt):
    import imageio.v2 as imageio

    v = EpisodeVideo(tmp_path / f"x.{fmt}", fmt, 10.0)
    for k in range(6):
        v.add(np.full((40, 70, 3), 40 * k, dtype=np.uint8))
    v.close()
    v.close()  # idempotent
    reader = imageio.get_reader(tmp_path / f"x.{fmt}")
    n = reader.count_frames() if fmt == "mp4" else reader.get_length()
    frames = [reader.get_data(i) for i in range(n)]
    reader.close()
    if fmt == "mp4":
        assert len(frames) == 6 and frames[0].shape[:2] == (48, 80)  # padded to multiples of 16
        assert abs(int(frames[5][0, 0, :3].mean()) - 200) < 30
    else:  # every 2nd frame at half size, 5 frames per second of the 10 offered
        from PIL import Image

        assert len(frames) == 3 and frames[0].shape[:2] == (32, 48)
        assert [abs(int(f[0, 0, :3].mean()) - want) < 30 for f, want in zip(frames, (0, 80, 160))] == [True] * 3
        assert Image.open(tmp_path / "x.gif").info["duration"] == 200


@pytest.mark.sumo
def test_run_leaves_video_dumps_and_speed_plot_without_changing_results(tmp_path):
    import imageio.v2 as imageio

    from react_cosim import scenario
    from react_cosim.orchestrate.options import RunOptions
    from react_cosim.orchestrate.run import run
    from react_cosim.report import plots
    from react_cosim.sim.outputs import OutputOptions

    sc = scenario.load(HIGHWAY)
    plain, watched, dumps = tmp_path / "plain", tmp_path / "watched", tmp_path / "dumps"
    run(RunOptions(sc, range(0, 1), plain, planner="nominal", quiet=True))
    run(RunOptions(sc, range(0, 1), watched, planner="nominal", quiet=True, dump_bev=str(dumps),
               dump_every=50, outputs=OutputOptions(trace=True, video="mp4")))
    assert (plain / "episodes.csv").read_bytes() == (watched / "episodes.csv").read_bytes()
    ep = watched / "episodes" / "0"
    n_frames = imageio.get_reader(ep / "ego0.mp4").count_frames()
    steps_driven = len(plots.read_trace(ep / "trace.csv.gz"))
    assert n_frames == steps_driven + VIDEO_COLLISION_HOLD_FRAMES  # every step, then the collision held
    assert (ep / "speed.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    folder = dumps / sc.name / "nominal" / "seed0" / "ego0"  # the nominal planner dumps too, in its own folder
    views = sorted(folder.glob("step*_view.png"))
    assert views and all(int(p.name[4:9]) % 50 == 0 for p in views)
    assert all((folder / p.name.replace("_view", "_input_now")).exists() for p in views)


def test_bev_draw_hazard_is_off_by_default_and_changes_nothing_then():
    cfg = bev.BevConfig()
    ego = np.array([0.0, 0.0, 0.0, 4.5, 1.8])
    agents = np.array([[20.0, 0.0, 0.0, 4.5, 1.8]])
    hazard = np.array([[30.0, 0.0, 0.0, *bev.HAZARD_BOX_M]])
    plain = bev.render_pair((ego, agents), (ego, agents), cfg)
    assert np.array_equal(plain, bev.render_pair((ego, agents), (ego, agents), cfg, hazards=hazard))
    drawn = bev.render_pair((ego, agents), (ego, agents), bev.BevConfig(draw_hazard=True), hazards=hazard)
    magenta = (drawn == bev.HAZARD_RGB).all(axis=-1)
    assert magenta[0].any() and magenta[1].any() and not (plain == bev.HAZARD_RGB).all(axis=-1).any()


def test_annotated_view_draws_the_ego_over_a_hazard_and_only_outlines_the_hazard():
    """The alert's hazard right on the ego (a crash the ego is in): the ego's pixels stay ego red,
    and the hazard box's inside keeps what lies under it (an outline, no cross)."""
    cfg = bev.BevConfig()
    ego = np.array([0.0, 0.0, 0.0, 4.5, 1.8])
    pair = bev.render_pair((ego, np.zeros((0, 5))), (ego, np.zeros((0, 5))), cfg)
    ov = annotate.Overlay(hazards_xy=np.array([[0.0, 0.0], [25.0, 0.0]]), nominal_xy=np.array([[-5.0, 0.0], [10.0, 0.0]]))
    img = annotate.annotated(pair, cfg, (0.0, 0.0, 0.0), 1.0, ov, [])
    s = annotate.SCALE
    big = np.kron(pair[0], np.ones((s, s, 1), dtype=np.uint8))
    rows, cols = np.nonzero((big == bev.EGO_RGB).all(axis=2))
    assert len(rows) > 20
    box = img[rows.min():rows.max() + 1, cols.min():cols.max() + 1]  # heading up: the ego's box, axes crossing it
    assert (box == bev.EGO_RGB).all()  # the whole ego, over the hazard outline, the plan and the axis strokes
    m = bev.map_to_bev((0.0, 0.0), 0.0, cfg)
    u, v = ((m[:2, :2] @ np.array([25.0, 0.0]) + m[:2, 2]) * s + (s - 1) / 2).astype(int)
    inside = img[v - 3:v + 4, u - 2:u + 3].reshape(-1, 3)  # the middle of the box 25 m ahead
    assert not (inside == annotate.HAZARD_RGB).all(axis=1).any()


def test_answer_text_wraps_between_numbers_never_inside_one():
    answer = "dW: (-0.48,0.00) (-2.05,0.00) (-4.77,0.00) (-8.64,0.00) (-13.70,0.00) (-19.92,0.00)"
    pieces = annotate.wrap_px(answer, 288)
    assert len(pieces) >= 2 and " ".join(pieces) == answer
    words = set(answer.split(" "))
    assert all(w in words for p in pieces for w in p.split(" "))  # every piece is whole words
    assert all(annotate._fits(p, 288) for p in pieces)
    long_word = "(" + ",".join(f"{k}.25" for k in range(40)) + ")"  # no space to break at: cut after commas
    cut = annotate.wrap_px(long_word, 100)
    assert "".join(cut) == long_word and all(p.endswith(",") for p in cut[:-1]) and all(annotate._fits(p, 100) for p in cut)
