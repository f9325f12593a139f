"""The microgrid scenario's events: the equipment failure and the grid sag
(:class:`Events`), none (:data:`NO_EVENTS`), one of the two (:func:`only`)."""
from __future__ import annotations

from dataclasses import dataclass, replace

from ..validation import ParameterError, check


@dataclass(frozen=True)
class Events:
    """The scenario's events, the paper's values as defaults.

    Attributes
    ----------
    t_fail : float
        Time [s] of the equipment failure: the unit's breaker opens, its converter is
        blocked and its PV array switched off. The paper gives no time: 4 s chosen
        here, half-way to the sag, so that both events are seen apart. ``inf``: none.
    failed_unit : str
        The unit that fails; the paper's first PV system.
    t_sag : float
        Time [s] of the grid under-voltage; the paper's 8 s. ``inf``: none.
    V_sag : float
        Grid voltage after the sag [V] (dq amplitude; chapter 08's knob ``V_sag``, a voltage,
        where chapters 01 and 09 give the knob ``sag`` as a fraction); the paper's 640 V (20 %
        of 800 V).
    """

    t_fail: float = 4.0
    failed_unit: str = "PV1"
    t_sag: float = 8.0
    V_sag: float = 640.0

    SOURCES = {
        "t_fail": "chosen here (the paper gives none): half-way to the sag",
        "failed_unit": "paper, Section V-E-1: the first PV system",
        "t_sag": "paper, Section V-E-2: 8 s",
        "V_sag": "paper, Section V-E-2: 800 V -> 640 V (20 %)",
    }

    def __post_init__(self):
        for name in ("t_fail", "t_sag"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v == v and v >= 0):
                raise ParameterError(f"parameter 'Events.{name}' must be a time >= 0 s (inf for "
                                     f"none), got {v!r}")
        check("Events.V_sag", self.V_sag, low=0, low_open=True)

    def as_rows(self):
        return [("t_fail", self.t_fail, "s", self.SOURCES["t_fail"]),
                ("failed_unit", self.failed_unit, "", self.SOURCES["failed_unit"]),
                ("t_sag", self.t_sag, "s", self.SOURCES["t_sag"]),
                ("V_sag", self.V_sag, "V", self.SOURCES["V_sag"])]


NO_EVENTS = Events(t_fail=float("inf"), t_sag=float("inf"))


def only(events: Events, which) -> Events:
    """The events with only ``"failure"`` or ``"sag"`` kept (the paper's two case studies)."""
    if which == "failure":
        return replace(events, t_sag=float("inf"))
    if which == "sag":
        return replace(events, t_fail=float("inf"))
    raise ValueError(f"which must be 'failure' or 'sag', got {which!r}")
