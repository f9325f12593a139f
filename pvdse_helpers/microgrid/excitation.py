"""The excitation of every microgrid unit and of the grid source
(:class:`FeederExcitation`)."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .. import seeding
from ..simulate import Excitation
from ..systems import control


@dataclass(frozen=True)
class FeederExcitation:
    """Excitation of every unit's channels and of the grid source.

    ``unit[i]`` holds unit ``i``'s ``(tones, steps, shape)`` arrays in the format of
    :mod:`systems.control` (rows are :data:`systems.control.EXC_CHANNELS`; tones
    ``(C, K, 3)`` of angular frequency [rad/s], amplitude and phase [rad]; smooth
    steps ``(C, S, .)`` of time [s], amplitude (and what control's format adds);
    ``shape = [t_on, ramp, step_ramp]`` [s]). The ``Vgd``/``Vgq`` rows must stay zero: a unit's grid voltage comes out of the
    network. ``source`` holds the same three arrays for the grid source's d and q axes
    (two rows) [V].
    """

    unit: tuple
    source: tuple

    @classmethod
    def none(cls, n_units) -> "FeederExcitation":
        tones, steps, shape = control.no_excitation()
        return cls(tuple(control.no_excitation() for _ in range(n_units)),
                   (tones[:2].copy(), steps[:2].copy(), shape))

    @classmethod
    def identification(cls, microgrid, t_end, base=None, seed=0) -> "FeederExcitation":
        """The single-unit chapters' identification excitation, unit by unit.

        Every unit gets :class:`pvdse_helpers.simulate.Excitation` (``base``, default
        its defaults) with its own seed, so the units' dithers are uncorrelated; its
        grid-voltage rows are moved to the grid source (drawn with a seed of its own),
        because a unit's terminal voltage comes out of the network: the source
        perturbation is what moves every unit's ``Vgd, Vgq`` independently of the
        units, as identification needs.

        Parameters
        ----------
        microgrid : Microgrid
        t_end : float
            Length of the run [s] (the PV-current steps are laid out up to it).
        base : pvdse_helpers.simulate.Excitation, optional
        seed : int
            Unit ``i``'s excitation is the stream ``(seed, "ident_excitation", i)``, the
            source's ``(seed, "source_excitation")`` (:mod:`pvdse_helpers.seeding`).
        """
        base = Excitation() if base is None else base
        units = []
        for i, u in enumerate(microgrid.units):
            tones, steps, shape = replace(base, seed=seeding.derive(seed, "ident_excitation", i)).arrays(
                u.kind, microgrid.operating_points[i], t_end)
            tones[2:4, :, 1] = 0.0
            steps[2:4, :, 1:] = 0.0
            units.append((tones, steps, shape))
        op = control.OperatingPoint(Vgd=microgrid.feeder.V_grid)
        tones, steps, shape = replace(base, seed=seeding.derive(seed, "source_excitation")).arrays("single_stage", op, t_end)
        source = (np.ascontiguousarray(tones[2:4]), control.no_excitation()[1][:2].copy(), shape)
        return cls(tuple(units), source)

    def packed(self):
        U = len(self.unit)
        C = len(control.EXC_CHANNELS)
        K = max(e[0].shape[1] for e in self.unit)
        S = max(e[1].shape[1] for e in self.unit)
        D = np.asarray(self.unit[0][1]).shape[2]
        ET, ES, EH = np.zeros((U, C, K, 3)), np.zeros((U, C, S, D)), np.zeros((U, 3))
        ES[..., 0] = np.inf            # padding: steps that never come (times stay sorted)
        for i, (tn, st, sh) in enumerate(self.unit):
            tn, st = np.asarray(tn, float), np.asarray(st, float)
            if np.any(tn[2:4, :, 1] != 0) or np.any(st[2:4, :, 1] != 0):
                raise ValueError(f"excitation of unit {i + 1}: the Vgd/Vgq rows must be zero "
                                 "(a unit's grid voltage comes out of the network; excite the source)")
            ET[i, :, :tn.shape[1]] = tn
            ES[i, :, :st.shape[1]] = st
            EH[i] = sh
        st, ss, sh = (np.ascontiguousarray(np.asarray(a, float)) for a in self.source)
        return ET, ES, EH, st, ss, sh
