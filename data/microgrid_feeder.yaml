# The seven-unit PV microgrid of the paper's Section V-E, as data.
#
# Provenance: chosen here, because the paper's topology figure (Fig. "Solar microgrid
# testbed") is missing from its source. The paper fixes only: seven PV units, three
# single-stage and four two-stage, and a grid at 800 V that sags to 640 V. Everything
# else below is a plausible low-voltage radial feeder, with the reason for each value.
#
# Units (SI): voltages are dq amplitudes [V] (the convention of the single-unit
# chapters, where Vgd = 800 V), resistances [ohm], inductances [H].
#
# The network is radial: every bus has one upstream branch (to its parent bus, or to
# the grid source for the feeder head), an R-L series impedance. Buses carry no
# capacitance: each bus voltage is then algebraic (see pvdse_helpers.microgrid).
# Each unit connects to its bus through its own grid-side filter (Rg, Lg of PVParams),
# which in the single-unit chapters stood for the grid impedance.
provenance: >-
  chosen here, because the paper's figure of the microgrid topology is missing from its
  source; the paper gives only the number and kinds of units and the 800 V grid voltage
grid:
  V: 800.0        # [V] dq amplitude of the grid source; the paper's 800 V (sags to 640 V)
buses:
  # name, parent (a bus, or "grid" for the feeder head), and R [ohm], L [H] of the
  # branch from the bus to its parent.
  # B1's branch is the grid's own impedance (the distribution transformer and the
  # upstream network): chosen here, 0.1 ohm and 0.5 mH (X/R about 1.9, usual for a
  # distribution transformer).
  # The other branches are feeder sections: chosen here, about 0.35 km of low-voltage
  # overhead line each (0.3 ohm/km, 0.85 mH/km), so that the units see distinct bus
  # voltages (a few per cent apart at the seven units' 210 kW) and feel each other's
  # injections.
  - {name: B1, parent: grid, R: 0.1, L: 0.5e-3}
  - {name: B2, parent: B1, R: 0.1, L: 0.3e-3}
  - {name: B3, parent: B2, R: 0.1, L: 0.3e-3}
  - {name: B4, parent: B3, R: 0.1, L: 0.3e-3}
  - {name: B5, parent: B2, R: 0.1, L: 0.3e-3}   # a lateral off B2
units:
  # name, kind (single_stage | two_stage), bus. Chosen here: single-stage units near the
  # head (B2), at the far end (B4) and on the lateral (B5), so that units 1 (single-stage,
  # the one that fails) and 6 (two-stage, on the lateral) -- the two the paper shows --
  # differ in kind and in place.
  - {name: PV1, kind: single_stage, bus: B2}
  - {name: PV2, kind: two_stage, bus: B2}
  - {name: PV3, kind: two_stage, bus: B3}
  - {name: PV4, kind: single_stage, bus: B4}
  - {name: PV5, kind: two_stage, bus: B4}
  - {name: PV6, kind: two_stage, bus: B5}
  - {name: PV7, kind: single_stage, bus: B5}
