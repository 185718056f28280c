"""The VLM planner counts the answers it uses although they lack the reasoning line the prompt asks
for (``answers_without_reasoning``), apart from the unusable ones (``format_failures``); the count
reaches episodes.csv and summary.json for a VLM run only, and changes no other column."""
from react_cosim.report import metrics, results
from react_cosim.vehicle.react import prompt
from react_cosim.vehicle.vlm import backend as vlm_backend
from react_cosim.vehicle.vlm import chat

ZEROS = [(0.0, 0.0)] * 6
CTX = prompt.Context(hazards=((1, 30.0, 0.0, 0.0, 30.0),), waypoints=((10.0, 0.0),), history=((0.0, 0.0, 0.0, 10.0),),
                     nominal=tuple((0.5 * (k + 1), 5.0 * (k + 1), 0.0) for k in range(6)), speed_mps=10.0,
                     speed_limit_mps=14.0)


class _Runner:
    """Answers the queued texts in turn, as the model (or the planner service) would."""

    def __init__(self, texts):
        self.texts = list(texts)

    def generate(self, prompt_text, bev_pair):
        return self.texts.pop(0), 7, 1.0


class _State:
    bev_pair = None


def _planner(monkeypatch, texts):
    from react_cosim.scenario.settings import VlmSettings

    monkeypatch.setattr(vlm_backend.client, "configured", lambda: "service")
    monkeypatch.setattr(vlm_backend, "resolve_model_dir", lambda model: model)
    monkeypatch.setattr(vlm_backend, "weights_sha256", lambda folder: "0" * 64)
    monkeypatch.setattr(vlm_backend.client, "get_client", lambda service, want: _Runner(texts))
    return vlm_backend.VlmPlanner(VlmSettings(), 6)


def test_answers_without_a_reasoning_line_are_counted_apart(monkeypatch):
    answer = chat.answer_text(ZEROS)
    texts = [f"in reach brake\n{answer}", answer, f"\n{answer}", f"   \n{answer}", "in reach brake\ngarbage",
             f"far keep\n{answer}"]
    p = _planner(monkeypatch, texts)
    got = [p.residuals(CTX, _State()) for _ in range(len(texts))]
    assert [g is None for g in got] == [False, False, False, False, True, False]
    assert p.answers_without_reasoning == 3 and p.format_failures == 1  # the bare, the empty and the blank line


class _Ego:
    def __init__(self, ego_id, **react):
        self.ego_id, self.react, self.v2x = ego_id, react, {}
        self.collided, self.collision_time_s, self.collision_with, self.min_clearance_m = False, None, "", 3.0
        self.arrived, self.arrival_time_s, self.departed_s, self.tracking_n, self.tracking_err_sum_m = False, None, 0.0, 0, 0.0
        self.closest_hazard_s = self.alert_lead_time_s = None
        self.progress_m, self.accident_frames, self.framewise_collision_frames, self.mcd_n, self.mcd_sum_m = 5.0, 0, 0, 0, 0.0


class _Result:
    def __init__(self, planner, egos):
        self.scenario, self.seed, self.planner, self.incidents, self.status, self.message = "s", 0, planner, True, "ok", ""
        self.sim_time_s, self.egos, self.v2x_links = 10.0, egos, {}


def test_the_count_is_a_column_and_a_summary_figure_of_vlm_runs_only():
    vlm = results.episode_rows(_Result("vlm", [_Ego("ego0", calls=5, format_failures=1, answers_without_reasoning=2)]))
    rule = results.episode_rows(_Result("rule", [_Ego("ego0", calls=5, format_failures=0, answers_without_reasoning=0)]))
    assert vlm[0]["answers_without_reasoning"] == 2 and vlm[0]["format_failures"] == 1
    assert "answers_without_reasoning" not in rule[0]
    assert {k: v for k, v in vlm[0].items() if k != "answers_without_reasoning"}.keys() == rule[0].keys()
    assert results.episode_columns(vlm=True) == results.EPISODE_COLUMNS + ["answers_without_reasoning"] + results.BENCH_COLUMNS
    assert results.episode_columns() == results.EPISODE_COLUMNS + results.BENCH_COLUMNS
    as_read = [{k: str(v) for k, v in r.items()} for r in vlm + vlm]
    s = metrics.planner_summary(as_read)
    assert s["answers_without_reasoning"] == 4 and s["format_failures"] == 2
    assert "answers_without_reasoning" not in metrics.planner_summary([{k: str(v) for k, v in r.items()} for r in rule])
