"""Planner plug-ins for the tests, named as ``planner_plugin_helper:<factory>`` (this folder is on
sys.path in the tests, and on PYTHONPATH for the processes they start)."""

__version__ = "1.0"
M = 6


class Stop:
    """Holds every nominal point 1 m back per second ahead (a mild brake), or answers ``answer`` when given."""

    name = "helper_stop"
    latency_s = 0.2
    needs_bev = False

    def __init__(self, answer=None, raises=False):
        self.format_failures = 0
        self.answer, self.raises = answer, raises
        self.calls = 0
        self.reason = "helper"

    def residuals(self, ctx, state):
        self.calls += 1
        if self.raises:
            raise RuntimeError("planner crashed")
        if self.answer is not None:
            return self.answer
        return [(-1.0 * t, 0.0) for t, _x, _y in ctx.nominal]


def make_stop(settings):
    return Stop()


def make_nan(settings):
    return Stop(answer=[(float("nan"), 0.0)] * M)


def make_short(settings):
    return Stop(answer=[(0.0, 0.0)] * (M - 1))


def make_text(settings):
    return Stop(answer="brake")


def make_raising_residuals(settings):
    return Stop(raises=True)


def make_raises(settings):
    raise RuntimeError("no model file")


def make_not_a_backend(settings):
    return object()


def make_bad_latency(settings):
    s = Stop()
    s.latency_s = float("nan")
    return s


class Nested:
    factory = staticmethod(make_stop)


NOT_CALLABLE = 3
