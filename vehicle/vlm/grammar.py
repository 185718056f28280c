"""The fixed output grammar of the VLM planner and the per-state token masks that enforce it. Pure.

Output = reasoning line + ``"\\n"`` + answer + end-of-sequence, where the reasoning is at most
``max_reason_tokens`` tokens without a newline, and the answer is::

    dW: (NUM,NUM) (NUM,NUM) ... (NUM,NUM)      # exactly M pairs
    NUM = -?D{1,int_digits}.D{1,frac_digits}     with an integer part of at most ``max_int``

(one decimal by default: the training targets' format, and every character the grammar forces
is one forward pass less).

A character automaton walks the answer; ``TokenTable`` caches, per automaton state, which
vocabulary tokens keep the text a valid prefix. A decoder that only picks allowed tokens therefore
always produces text that ``react_cosim.vehicle.react.prompt.parse_residuals`` accepts (up to the +-60 m range
check). Works with any tokenizer whose tokens can be decoded to strings one by one.
"""
from __future__ import annotations

from dataclasses import dataclass, field

DIGITS = frozenset("0123456789")


@dataclass(frozen=True)
class AnswerGrammar:
    """The answer's shape: ``m`` residual pairs, at most ``int_digits`` integer and ``frac_digits`` fraction digits
    per number, integer part at most ``max_int`` (m)."""

    m: int = 6
    int_digits: int = 2
    frac_digits: int = 1
    max_int: int = 59  # keeps |value| < 60 m, the parser's range

    def items(self) -> tuple:
        """The answer as literal characters and ``None`` number slots."""
        out: list = list("dW:")
        for _ in range(self.m):
            out += [" ", "(", None, ",", None, ")"]
        return tuple(out)


# number sub-states (kind, n, value): 0 start, 1 after '-', 2 in the integer part (n digits, value
# so far), 3 after '.', 4 in the fraction (n digits)
def _num_step(sub: tuple, ch: str, g: AnswerGrammar) -> tuple | None:
    kind, n, val = sub
    if kind == 0:
        if ch == "-":
            return (1, 0, 0)
        return (2, 1, int(ch)) if ch in DIGITS else None
    if kind == 1:
        return (2, 1, int(ch)) if ch in DIGITS else None
    if kind == 2:
        if ch in DIGITS and n < g.int_digits and val * 10 + int(ch) <= g.max_int:
            return (2, n + 1, val * 10 + int(ch))
        return (3, 0, 0) if ch == "." else None
    if kind == 3:
        return (4, 1, 0) if ch in DIGITS else None
    if kind == 4:
        return (4, n + 1, 0) if ch in DIGITS and n < g.frac_digits else None
    return None


def _num_can_end(sub: tuple) -> bool:
    return sub[0] == 4


class AnswerAutomaton:
    """State = ``(item_index, number_substate)``; ``step`` returns the next state or None."""

    def __init__(self, grammar: AnswerGrammar):
        self.g = grammar
        self.items = grammar.items()
        self.start = (0, (0, 0, 0))

    def step(self, state, ch: str):
        """The state after character ``ch``, or None when ``ch`` cannot follow."""
        i, sub = state
        while i < len(self.items):
            item = self.items[i]
            if item is None:
                nxt = _num_step(sub, ch, self.g)
                if nxt is not None:
                    return (i, nxt)
                if sub[0] != 0 and _num_can_end(sub):
                    i, sub = i + 1, (0, 0, 0)  # the number ended; the char must match what follows
                    continue
                return None
            return (i + 1, (0, 0, 0)) if ch == item else None
        return None

    def run(self, state, text: str):
        """The state after every character of ``text``, or None as soon as one cannot follow."""
        for ch in text:
            state = self.step(state, ch)
            if state is None:
                return None
        return state

    def is_final(self, state) -> bool:
        """Whether the whole answer has been read in ``state``."""
        return state[0] == len(self.items)  # the answer ends with ')', a literal


@dataclass
class TokenTable:
    """Token strings of a vocabulary and cached allowed-token lists per automaton state.

    ``token_strings[i]`` is the decoded text of token id i ('' for special tokens);
    ``newline_ids``: tokens whose text is exactly ``"\\n"``; ``eos_id``: end of sequence."""

    token_strings: list
    eos_id: int
    grammar: AnswerGrammar = field(default_factory=AnswerGrammar)

    def __post_init__(self) -> None:
        self.automaton = AnswerAutomaton(self.grammar)
        self.newline_ids = [i for i, s in enumerate(self.token_strings) if s == "\n"]
        if not self.newline_ids:
            raise ValueError("the tokenizer has no token for a bare newline, which the answer grammar needs")
        chars = set("dW: (),.-") | DIGITS
        self._answer_ids = [i for i, s in enumerate(self.token_strings) if s and set(s) <= chars]
        self.reason_ids = [i for i, s in enumerate(self.token_strings) if s and "\n" not in s and i != self.eos_id]
        self._cache: dict = {}
        self._forced: dict = {}

    def allowed(self, state) -> list[int]:
        """Token ids allowed in answer state ``state`` (EOS only once the answer is complete)."""
        if state in self._cache:
            return self._cache[state]
        if self.automaton.is_final(state):
            ids = [self.eos_id]
        else:
            ids = [i for i in self._answer_ids if self.automaton.run(state, self.token_strings[i]) is not None]
        self._cache[state] = ids
        return ids

    def forced(self, state) -> int | None:
        """The token to feed without a decision in ``state``, or None when the model must choose.
        At a literal of the grammar (``dW: (``, ``,``, ``) (``) the text is fixed, so the longest
        token spelling a prefix of it is forced (``dW`` rather than ``d`` then ``W``); elsewhere a
        token is forced when it is the only one allowed (never the end of sequence)."""
        if state in self._forced:
            return self._forced[state]
        tok = None
        i, sub = state
        items = self.automaton.items
        if i < len(items) and items[i] is not None and sub == (0, 0, 0):
            j = i
            while j < len(items) and items[j] is not None:
                j += 1
            literal = "".join(items[i:j])
            best = [k for k in self._answer_ids if literal.startswith(self.token_strings[k])]
            tok = max(best, key=lambda k: len(self.token_strings[k])) if best else None
        else:
            ids = self.allowed(state)
            tok = ids[0] if len(ids) == 1 and ids[0] != self.eos_id else None
        self._forced[state] = tok
        return tok

    def advance(self, state, token_id: int):
        """The answer state after token ``token_id``'s text, or None when it is not allowed there."""
        return self.automaton.run(state, self.token_strings[token_id])
