"""The one home of every setting: one frozen dataclass per concern, its defaults and its limits.

Scenario files (``sim:``, ``rsus[i].detection:``, ``v2x:``, ``channel:``, ``egos[i].planner:``,
``egos[i].planner.vlm:``), the CLI overrides and the episode messages sent to the ego and RSU
processes all read these through ``fields.read`` / ``fields.from_wire``, so a new setting is one
edit here. Units are in the names. Pure.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from react_cosim.scenario import plugins
from react_cosim.scenario.fields import choice, flag, from_wire, integer, nested, number, text, to_wire, wire

BOUND_PLANNERS = ("alert_oracle", "oracle")
"""The benchmark's privileged bounds (never REACT): ``oracle`` knows every road user and the
incident from its trigger time, ``alert_oracle`` the same from the ego's first accepted alert
(``react_cosim.vehicle.react.bound``)."""
PLANNERS = ("nominal", "alert_brake", "rule", "vlm", *BOUND_PLANNERS)
"""Every ego planner name: ``nominal`` (no REACT), the REACT backends ``alert_brake``, ``rule`` and
``vlm``, and the bounds. The implementations register under these names in ``react_cosim.vehicle.planners``."""
LABEL_PLANNERS = ("alert_brake", "rule")
"""Planners that can label recorded samples (``react-cosim dataset --label``): the transparent ones."""
LOSS_MODELS = ("bernoulli", "gilbert_elliott")
VLM_DTYPES = ("fp32", "bf16", "int8")
VLM_ATTN = ("sdpa", "eager")
PROMPT_VARIANTS = ("full", "compact")


@wire
@dataclass(frozen=True)
class SimSettings:
    """Lockstep of the sim host. A live participant is never failed for being slow: the bounds
    below are generous limits for a hung one (see ``react_cosim.sim.links``)."""

    startup_timeout_s: float = number(600.0, lo=1, hi=86400)    # to connect, and to get ready (imports, model)
    step_budget_s: float = number(600.0, lo=1, hi=86400)        # for one step's reply of a live participant
    liveness_timeout_s: float = number(30.0, lo=1, hi=3600)     # a remote participant's heartbeats may pause this long
    stop_when_egos_done: bool = flag(True)


@wire
@dataclass(frozen=True)
class DetectionSettings:
    """Incident detection in the RSU (``react_cosim.rsu.detector``)."""

    stationary_delay_s: float = number(2.0, lo=0, hi=120)
    delay_s: float = number(0.0, lo=0, hi=60)
    miss_prob: float = number(0.0, lo=0, hi=1)
    false_alarm_per_min: float = number(0.0, lo=0, hi=600)
    conflict_ttc_s: float = number(0.0, lo=0, hi=10)  # 0: no collision-risk prediction


@wire
@dataclass(frozen=True)
class V2xSettings:
    """Alert validation in the ego (``react_cosim.vehicle.v2x``). Which RSU keys it trusts is read beside
    these (``v2x.trusted``, a list of RSU ids) because it refers to the scenario's RSUs."""

    max_age_s: float = number(1.0, lo=0, lo_open=True, hi=60)
    delta_t_s: float = number(5.0, lo=0, lo_open=True, hi=600)
    lookahead_m: float = number(400.0, lo=0, lo_open=True, hi=10000)
    behind_margin_m: float = number(10.0, lo=0, hi=1000)


@wire
@dataclass(frozen=True)
class ChannelSettings:
    """The V2X channel model in the sim (``react_cosim.sim.channel``): latency with jitter, and
    Bernoulli or Gilbert-Elliott loss per message. Probabilities are within 0..1 (NaN refused)."""

    latency_s: float = number(0.02, lo=0, hi=10)
    jitter_s: float = number(0.005, lo=0, hi=10)
    loss_model: str = choice("bernoulli", LOSS_MODELS)
    loss_p: float = number(0.0, lo=0, hi=1)
    ge_p_good_to_bad: float = number(0.05, lo=0, hi=1)
    ge_p_bad_to_good: float = number(0.3, lo=0, hi=1)
    ge_loss_good: float = number(0.0, lo=0, hi=1)
    ge_loss_bad: float = number(0.8, lo=0, hi=1)
    # on top of the loss above: the probability that a termination DENM (the hazard is gone) is lost,
    # drawn from a stream of its own so the other messages' fate is unchanged. Omitted from the
    # resolved record while 0 (scenarios without it keep their config_hash)
    termination_loss_p: float = number(0.0, lo=0, hi=1, omit_if_default=True)


@wire
@dataclass(frozen=True)
class VlmSettings:
    """The VLM backend (``react_cosim.vehicle.vlm``). ``model`` '' means the shipped react-tiny."""

    model: str = text("", allow_empty=True)
    dtype: str = choice("fp32", VLM_DTYPES)   # int8: dynamic quantization of Linear layers, CPU only
    attn: str = choice("sdpa", VLM_ATTN)
    prompt: str = choice("compact", PROMPT_VARIANTS)
    max_new_tokens: int = integer(96, lo=8, hi=1024)
    max_reason_tokens: int = integer(12, lo=0, hi=256)
    device: str = text("cpu")
    threads: int = integer(1, lo=1, hi=64)    # torch intra-op threads per ego process

    def __post_init__(self) -> None:
        if self.dtype == "int8" and self.device != "cpu":
            raise ValueError("dtype int8 (dynamic quantization) runs on the CPU only: expected device cpu")


def planner_names() -> tuple[str, ...]:
    """The one planner name list: ``PLANNERS`` and the registered plug-ins' names (entry-point group
    ``react_cosim.planners``, found without loading them: ``plugins.discover``)."""
    return plugins.names(PLANNERS)


def is_plugin(name: str) -> bool:
    """Whether planner ``name`` is a plug-in (registered, or a ``module:factory`` reference), not a built-in."""
    return plugins.is_plugin(name, PLANNERS)


def _builtin_or_reference(name: str) -> bool:
    """A built-in planner or a ``module:factory`` reference (no need to read the installed plug-ins)."""
    return name in PLANNERS or plugins.is_reference(name)


@wire
@dataclass(frozen=True)
class PlannerSettings:
    """The ego's planner: the nominal stack's parameters and the REACT backend's latency (in sim
    time; None: the backend's own default)."""

    # a module:factory reference only from the command line or a study file (parts.read_ego refuses it)
    name: str = choice("nominal", planner_names, accept=_builtin_or_reference,
                       accept_text="a plug-in's module:factory (command line and study files only)")
    desired_speed_mps: float | None = number(None, lo=0, lo_open=True, hi=70, optional=True)
    time_headway_s: float = number(1.5, lo=0.5, hi=5)
    min_gap_m: float = number(2.5, lo=0.5, hi=20)
    max_accel_mps2: float = number(2.0, lo=0.1, hi=6)
    comfort_decel_mps2: float = number(3.0, lo=0.5, hi=8)
    horizon_s: float = number(3.0, lo=0.5, hi=10)
    latency_s: float | None = number(None, lo=0, hi=10, optional=True)
    # draw the accepted alerts' hazards into the BEV the model is given (off: the shipped model was trained without)
    bev_draw_hazard: bool = flag(False)
    vlm: VlmSettings = nested(VlmSettings)


@wire
@dataclass(frozen=True)
class RecordSettings:
    """Training-sample recording in the ego (``react-cosim dataset``): the folder, every how many
    steps a REACT query is recorded, and which planner labels the samples ('' = the driving one)."""

    dir: str = text("", allow_empty=True)  # the data set folder (react-cosim dataset sets it)
    every_steps: int = integer(3, lo=1, hi=10000)
    label: str = text("", allow_empty=True)


def with_overrides(planner: PlannerSettings, *, name: str | None = None, latency_s: float | None = None,
                   vlm: dict[str, Any] | None = None) -> PlannerSettings:
    """``planner`` with a run's overrides (CLI flags): another planner name, a latency (s), VLM
    options; validated like a scenario file (raise ``fields.SettingsError`` naming the problem)."""
    data = to_wire(planner)
    if name is not None:
        data["name"] = name
    if latency_s is not None:
        data["latency_s"] = latency_s
    if vlm:
        data["vlm"] = {**data["vlm"], **vlm}
    return from_wire(PlannerSettings, data, "planner")
