"""Every participant link implements the whole ``ParticipantLink`` protocol with its signatures (the
composition root never asks which link it holds), and the run's options refuse bad values in one line."""
import inspect

import pytest

from react_cosim.orchestrate.links import InProcessLink, NullLink
from react_cosim.orchestrate.options import RunOptions, Topology
from react_cosim.sim.links import ZenohLink
from react_cosim.sim.participants import ParticipantLink

PROTOCOL = {name: inspect.signature(fn) for name, fn in vars(ParticipantLink).items()
            if callable(fn) and not name.startswith("_")}


def test_the_protocol_covers_the_lifecycle():
    assert set(PROTOCOL) == {"wait", "start_episode", "begin", "exchange", "end_episode", "forget", "shutdown",
                             "drop_counts"}


@pytest.mark.parametrize("link", [InProcessLink, NullLink, ZenohLink])
def test_each_link_implements_every_method_with_its_parameters(link):
    for name, sig in PROTOCOL.items():
        got = inspect.signature(getattr(link, name))
        assert list(got.parameters) == list(sig.parameters), (link.__name__, name, got)


def test_the_links_without_messaging_drop_nothing_and_forget_quietly():
    for link in (InProcessLink({}), NullLink()):
        link.wait()
        link.forget(("ego", "ego0"), reported=False)
        link.shutdown()
        assert link.drop_counts() == {}
    with pytest.raises(RuntimeError, match="a replay exchanges no messages"):
        NullLink().exchange({}, 0, 0)


@pytest.mark.parametrize("kw, words", [({"mode": "append"}, "mode 'append': expected one of new, overwrite, resume"),
                                       ({"dump_every": 0}, "dump_every 0: expected 1 or more"),
                                       ({"seeds": [0, 1]}, "seeds: expected a range, got list")])
def test_run_options_refuse_bad_values_in_one_line(kw, words, tmp_path):
    args = {"seeds": range(0, 1), **kw}
    with pytest.raises(ValueError) as exc:
        RunOptions(None, args.pop("seeds"), tmp_path, **args)
    assert words in str(exc.value) and "\n" not in str(exc.value)


def test_joined_roles_need_a_credentials_folder():
    with pytest.raises(ValueError, match="need a folder for their credentials"):
        Topology(spawn=False, secrets_dir=None)
