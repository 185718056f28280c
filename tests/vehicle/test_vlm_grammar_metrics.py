"""Pure parts of the VLM planner: the answer grammar, its token masks, chat text, offline metrics."""
import random

import numpy as np
import pytest

from react_cosim.report import metrics
from react_cosim.vehicle.react import prompt
from react_cosim.vehicle.vlm import chat, grammar
from react_cosim.vehicle.vlm.paths import ModelError, resolve_model_dir


def test_automaton_accepts_exactly_the_grammar():
    a = grammar.AnswerAutomaton(grammar.AnswerGrammar(m=2))
    done = lambda t: (s := a.run(a.start, t)) is not None and a.is_final(s)  # noqa: E731
    assert done("dW: (-1.5,0.0) (3.0,0.2)")
    assert done("dW: (59.9,-59.0) (0.0,0.0)")
    assert not done("dW: (-1.5,0.0)(3.0,0.0)")      # missing space
    assert not done("dW: (60.0,0.0) (1.0,1.0)")     # integer part above 59
    assert not done("dW: (-1.,0.0) (1.0,1.0)")      # no digit after the point
    assert not done("dW: (1.23,0.0) (1.0,1.0)")     # two decimals (one by default)
    assert not done("dW: (1,0.0) (1.0,1.0)")        # no decimal point
    assert grammar.AnswerAutomaton(grammar.AnswerGrammar(m=1, frac_digits=2)).run(a.start, "dW: (1.25,0.0)") is not None
    assert a.run(a.start, "dW: (1.5,0.0) (3.0,0.") is not None and not done("dW: (1.5,0.0) (3.0,0.")
    assert not done("dW: (1.0,1.0) (1.0,1.0) (1.0,1.0)")  # more pairs than m


def _toy_table(m=3):
    vocab = ["<eos>", "\n", "keep", " ", "stop", "dW", ":", "(", ")", ",", " (", "-", ".", "dW:", ".5", "-12", "3",
             "45", "7", "0", "abc", "x\ny", "(1,", "1", ".0"]
    return grammar.TokenTable(vocab, 0, grammar.AnswerGrammar(m=m))


def test_constrained_random_decoding_always_parses():
    """Whatever the logits, picking only allowed tokens yields an answer the strict parser accepts."""
    table = _toy_table(3)
    rng = random.Random(0)
    for _ in range(200):
        state, text = table.automaton.start, ""
        for _ in range(200):
            ids = table.allowed(state)
            tok = rng.choice(ids)
            if tok == table.eos_id:
                break
            text += table.token_strings[tok]
            state = table.advance(state, tok)
        else:
            pytest.fail("decoding did not terminate")
        pairs = prompt.parse_residuals("far keep\n" + text, 3)
        assert len(pairs) == 3 and all(abs(v) < 60 for p in pairs for v in p)


def test_token_table_masks():
    table = _toy_table(1)
    s = table.automaton.start
    assert {table.token_strings[i] for i in table.allowed(s)} == {"dW", "dW:"}
    assert "x\ny" not in [table.token_strings[i] for i in table.reason_ids]
    assert table.newline_ids == [1]
    final = table.automaton.run(s, "dW: (1.0,2.5)")
    assert table.allowed(final) == [0]  # only end of sequence once complete
    with pytest.raises(ValueError, match="newline"):
        grammar.TokenTable(["<eos>", "a"], 0)


def test_chat_text_expands_image_tokens_like_smolvlm():
    assert chat.image_seq_len(64, 8, 2) == 16
    assert chat.image_seq_len(512, 16, 4) == 64  # SmolVLM2-500M without splitting
    text = chat.user_text("P", 3)
    assert text.count(chat.IMAGE) == 6 and text.count(chat.FAKE) == 4 and text.count(chat.GLOBAL_IMG) == 2
    assert text.startswith("<|im_start|>User:<fake_token_around_image><global-img><image>")
    assert text.endswith("P<end_of_utterance>\nAssistant:")
    assert chat.target_text("in reach stop", [(-0.25, 0.0), (-1.04, -0.0)]) == "in reach stop\ndW: (-0.2,0.0) (-1.0,0.0)"
    with pytest.raises(ValueError):
        chat.target_text("two\nlines", [(0, 0)])


def test_offline_trajectory_metrics_against_hand_values():
    ref = [(1.0, 0.0), (2.0, 0.0), (3.0, 0.0), (4.0, 0.0)]
    pred = [(1.0, 0.0), (2.0, 3.0), (3.0, 4.0), (7.0, 4.0)]
    assert metrics.ade(pred, ref, 2) == pytest.approx(1.5)
    assert metrics.ade(pred, ref) == pytest.approx((0 + 3 + 4 + 5) / 4)
    assert metrics.fde(pred, ref) == pytest.approx(5.0)
    per, tube = metrics.footprint_iou(np.array([[10.0, 0.0]]), np.array([[10.0, 0.0]]))
    assert per == [1.0] and tube == 1.0
    # a 4 x 2 m box shifted 2 m forward overlaps half: IoU = 4 / 12
    per, _ = metrics.footprint_iou(np.array([[12.0, 0.0]]), np.array([[10.0, 0.0]]), length_m=4.0, width_m=2.0)
    assert per[0] == pytest.approx(1 / 3, abs=0.01)
    assert metrics.vpq([1.0, 0.8, 0.2]) == pytest.approx(100 * 1.8 / (2 + 0.5 + 0.5))
    assert metrics.vpq([]) == 0.0


def test_model_paths_fail_fast_offline(tmp_path):
    with pytest.raises(ModelError, match="hub name.*offline"):
        resolve_model_dir("HuggingFaceTB/SmolVLM2-500M-Video-Instruct")
    with pytest.raises(ModelError, match="does not exist"):
        resolve_model_dir(str(tmp_path / "nope"))
    with pytest.raises(ModelError, match="no config.json"):
        resolve_model_dir(str(tmp_path))
