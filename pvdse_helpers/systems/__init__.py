"""The PV plants of the paper's Section II, as named, vectorised right-hand sides.

``get_system("single_stage")`` / ``get_system("two_stage")`` return a :class:`System`
with the state and input names, the plant ``rhs(x, u, p)``, the exact Xi
(``true_model(p)``) and the paper's measured states.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from . import single_stage, two_stage
from .parameters import PVParams


@dataclass(frozen=True)
class System:
    """One PV plant: names, equations and the paper's measurement set."""

    name: str
    states: tuple
    inputs: tuple
    measured: tuple
    units: dict
    rhs: Callable
    true_model: Callable
    corrections: tuple

    @property
    def n(self) -> int:
        return len(self.states)

    @property
    def d(self) -> int:
        return len(self.inputs)


SYSTEMS = {
    mod.__name__.rsplit(".", 1)[-1]: System(
        mod.__name__.rsplit(".", 1)[-1], mod.STATES, mod.INPUTS, mod.MEASURED, mod.UNITS,
        mod.rhs, mod.true_model, mod.CORRECTIONS)
    for mod in (single_stage, two_stage)
}


def get_system(name) -> System:
    """The system called ``name`` (``"single_stage"`` or ``"two_stage"``), or a System as is."""
    if isinstance(name, System):
        return name
    try:
        return SYSTEMS[name]
    except KeyError:
        raise ValueError(f"system must be one of {sorted(SYSTEMS)}, got {name!r}") from None


__all__ = ["PVParams", "System", "SYSTEMS", "get_system", "single_stage", "two_stage"]
