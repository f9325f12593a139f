"""The identification set-up of the estimation chapters: :class:`IdentificationSettings`
and :data:`ESTIMATION_DEFAULTS`, each value with its reason.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from .. import seeding
from ..knobs import catalogue as C
from ..knobs.knob import KEEP, keep_if_none
from ..simulate import Excitation
from ..validation import ParameterError, check
from .fit import SELECTIONS, identify
from .libraries import LIBRARIES


#: The support rules of :func:`pvdse_helpers.identify.identify`.

ESTIMATION_EXCITATION = (("vc_dither", 30.0), ("grid", 0.03), ("pv_voltage", 0.03))


_EXCITATION_REASON = (
    "chosen here: Vcd, Vcq dithered by 30 V RMS (default 10 V), both grid-voltage axes by 3 % "
    "(default 1 %) and Vpv by 3 % (default 1 %), the rest as simulate.Excitation. With the "
    "default excitation, sensor noise of std 0.1 leaves spurious DC-link power terms and "
    "coefficients off by up to tens of percent in the ac rows on most seeds, and spurious "
    "terms in the Ipv row: the excitation must move the states well above the noise. The "
    "duty cycle cannot be moved by its own dither (the boost current loop cancels it); it "
    "follows Vpv, since d is close to 1 - Vpv/Vdc (chapter 02 measures how d follows Vpv and "
    "the ac motion; chapter 04 compares this set-up with the default excitation)")


@dataclass(frozen=True)
class IdentificationSettings:
    """One named, validated set-up of the identification phase (SI units).

    Attributes
    ----------
    library : str
        A name of :data:`LIBRARIES`.
    selection : {"contribution", "gamma"}
        The support rule. ``"contribution"`` (the default):
        :class:`pvdse_helpers.identify.selection.ContributionSelection`, no gamma, the
        same rule on every plant. ``"gamma"``: the paper's Algorithm 1 at ``gamma``
        (:meth:`algorithm1` names its two variants).
    gamma : float or None
        Sparsity factor of Algorithm 1 [1], in the range of the knob ``gamma``
        (:data:`pvdse_helpers.knobs.catalogue.GAMMA`); required by ``"gamma"``, refused
        by ``"contribution"``.
    method : {"single", "stls"} or None
        Algorithm 1 as printed, or re-fitted until its support is stable; required by
        ``"gamma"``, refused by ``"contribution"``.
    savgol_window : int
        Savitzky-Golay window [samples], in the range of the knob ``savgol_window``.
    savgol_order : int
        Savitzky-Golay polynomial order [1], in the range of the knob ``savgol_order`` and
        below ``savgol_window``.
    ident_noise_std : float
        Standard deviation of the white sensor noise added to every state of the
        identification record [A or V], in the range of the knob ``ident_noise_std``.
    excitation : tuple of (str, float)
        Fields of :class:`pvdse_helpers.simulate.Excitation` that differ from its
        defaults (its seed excluded: :meth:`excitation_for` sets it).
    ident_window : float
        Length of the identification window [s], in the range of the knob ``ident_window``
        (the field is named by its knob, as every field here).
    settle : float
        Excited time dropped before the window [s], in the range of the knob ``settle``.
    reasons : tuple of (str, str)
        The source of each value, ``(field, reason)``; shown by :meth:`as_rows`.

    Examples
    --------
    >>> IdentificationSettings(library="linear+rational").selection
    'contribution'
    >>> s = ESTIMATION_DEFAULTS["two_stage"]
    >>> (s.library, s.selection, s.gamma, s.method, s.ident_noise_std)
    ('linear+rational+d*dc', 'gamma', 15.0, 'stls', 0.1)
    >>> s.with_(gamma=30.0).gamma
    30.0
    >>> s.contribution().gamma is None
    True
    """

    library: str
    selection: str = "contribution"
    gamma: float | None = None
    method: str | None = None
    savgol_window: int = 51
    savgol_order: int = 3
    ident_noise_std: float = 0.1
    excitation: tuple = ()
    ident_window: float = 0.5
    settle: float = 0.2
    reasons: tuple = field(default=(), compare=False)

    FIELDS = ("library", "selection", "gamma", "method", "savgol_window", "savgol_order", "ident_noise_std",
              "excitation", "ident_window", "settle")

    def __post_init__(self):
        # the knobs' own ranges (pvdse_helpers.knobs.catalogue), the one declaration of each
        check("library", self.library, choices=tuple(LIBRARIES))
        check("selection", self.selection, choices=SELECTIONS)
        if self.selection == "gamma":
            C.GAMMA.require(self.gamma)
            C.METHOD.require(self.method)
        else:
            for name in ("gamma", "method"):
                if getattr(self, name) is not None:
                    raise ParameterError(
                        f"parameter {name!r} belongs to selection='gamma' (Algorithm 1); with "
                        f"selection='contribution' it must be None, got {getattr(self, name)!r}")
        C.check_savgol(self.savgol_window, self.savgol_order)
        C.IDENT_NOISE_STD.require(self.ident_noise_std, name="ident_noise_std")
        C.IDENT_WINDOW.require(self.ident_window, name="ident_window")
        C.SETTLE.check(self.settle)
        exc = dict(self.excitation)
        if "seed" in exc:
            raise ParameterError("parameter 'excitation' must not set 'seed' "
                                 "(excitation_for(seed) sets it)")
        self.excitation_for(0)        # simulate.Excitation validates every value by name
        for name, _ in self.reasons:
            if name not in self.FIELDS:
                raise ParameterError(f"parameter 'reasons' names an unknown setting {name!r}; "
                                     f"known: {list(self.FIELDS)}")

    def with_(self, *, library=KEEP, selection=KEEP, gamma=KEEP, method=KEEP, savgol_window=KEEP,
              savgol_order=KEEP, ident_noise_std=KEEP, excitation=KEEP, ident_window=KEEP,
              settle=KEEP, reasons=KEEP) -> "IdentificationSettings":
        """A copy with the settings given changed, validated again (each field's unit and
        range as in the class docstring; a keyword left out keeps its value, and a name
        that is not a setting raises TypeError naming it).

        A changed value's reason becomes "changed here from the default"; ``reasons``, when
        given, replaces them all.
        """
        given = (("library", library), ("selection", selection), ("gamma", gamma), ("method", method),
                 ("savgol_window", savgol_window), ("savgol_order", savgol_order),
                 ("ident_noise_std", ident_noise_std), ("excitation", excitation),
                 ("ident_window", ident_window), ("settle", settle))
        changes = {name: value for name, value in given if value is not KEEP}
        if reasons is KEEP:
            moved = [name for name, value in changes.items() if getattr(self, name) != value]
            reasons = (tuple((k, v) for k, v in self.reasons if k not in moved)
                       + tuple((k, "changed here from the default") for k in moved))
        return replace(self, **changes, reasons=reasons)

    def algorithm1(self, gamma, refit=False) -> "IdentificationSettings":
        """The paper's Algorithm 1 at ``gamma`` with these other settings: one threshold
        pass as printed (``refit=False``, method ``"single"``) or re-fitted on its support
        until it is stable (``refit=True``, ``"stls"``)."""
        return self.with_(selection="gamma", gamma=float(gamma), method="stls" if refit else "single")

    def contribution(self) -> "IdentificationSettings":
        """The contribution rule (no gamma) with these other settings."""
        return self.with_(selection="contribution", gamma=None, method=None)

    def excitation_for(self, seed):
        """The :class:`pvdse_helpers.simulate.Excitation` of an identification record."""
        return Excitation.changed(self.excitation, seed=seeding.derive(int(seed), "ident_excitation"))

    def add_noise(self, x, seed):
        """``x`` plus white noise of std ``ident_noise_std`` [A or V], drawn from ``seed``.

        The draw is the stream ``(seed, "ident_noise")`` of :mod:`pvdse_helpers.seeding`.
        """
        x = np.asarray(x, dtype=float)
        if self.ident_noise_std == 0:
            return x.copy()
        return x + self.ident_noise_std * seeding.rng(int(seed), "ident_noise").standard_normal(x.shape)

    def identify(self, x, u, dt, state_names, input_names, *, derivative="savgol", xdot=None,
                 conditioned=False, smooth_inputs=True, input_alignment="none", trim=None,
                 compute_cond=True):
        """:func:`pvdse_helpers.identify.identify` of a record with these settings.

        The settings fix the library, the selection rule and the smoothing; the keyword
        parameters are the record's own (as for ``identify``): exact derivatives, the
        conditioned library, whether the inputs are smoothed too and how they are
        aligned, the trimmed edges, whether to compute condition numbers.
        The warning that ``w0`` never varies is expected here and silenced; others pass
        through.
        """
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=r"input .* never varies", category=UserWarning)
            return identify(x, u, dt, state_names, input_names, library=self.library,
                            selection=self.selection, gamma=self.gamma, method=self.method,
                            savgol_window=self.savgol_window, savgol_order=self.savgol_order,
                            derivative=derivative, xdot=xdot, conditioned=conditioned,
                            smooth_inputs=smooth_inputs, input_alignment=input_alignment,
                            trim=trim, compute_cond=compute_cond)

    def reason(self, name):
        """The source of one setting's value."""
        return dict(self.reasons).get(name, "")

    def value_text(self, name):
        """A setting's value as text (the excitation as ``name value`` pairs)."""
        v = getattr(self, name)
        if v is None:
            return "not used (selection contribution)"
        if name == "excitation":
            return excitation_text(v)
        return f"{v:g}" if isinstance(v, float) else str(v)

    def as_rows(self):
        """(setting, value, reason) rows for a chapter's settings table."""
        return [(k, self.value_text(k), self.reason(k)) for k in self.FIELDS]


#: each setting in words, with its unit, as the chapters' settings tables name it
FIELD_WORDS = {
    "library": "library",
    "selection": "selection rule",
    "gamma": "\u03b3 of Algorithm 1 [1]",
    "method": "Algorithm 1: single pass or re-fitted (stls)",
    "savgol_window": "Savitzky-Golay window [samples]",
    "savgol_order": "Savitzky-Golay order",
    "ident_noise_std": "sensor noise std of the identification data [A or V]",
    "excitation": "excitation (factors on simulate.Excitation)",
    "ident_window": "identification window [s]",
    "settle": "excited time dropped before the window [s]",
}


#: the fields of :class:`pvdse_helpers.simulate.Excitation` in words: (what, how its value
#: reads); a relative field reads in percent
EXCITATION_WORDS = {
    "vc_dither": ("Vcd, Vcq dither", lambda v: f"{v:g} V RMS"),
    "grid": ("grid voltage", lambda v: f"{100 * v:g} % RMS"),
    "pv_current": ("PV current", lambda v: f"{100 * v:g} % RMS"),
    "pv_steps": ("PV-current steps", lambda v: f"{100 * v:g} %"),
    "pv_voltage": ("Vpv", lambda v: f"{100 * v:g} % RMS"),
    "duty": ("duty-cycle dither", lambda v: f"{v:g} RMS"),
}


def excitation_text(fields) -> str:
    """An excitation's changed fields in words: ``(("vc_dither", 30.0), ("grid", 0.03))``
    reads "Vcd, Vcq dither 30 V RMS, grid voltage 3 % RMS, the rest as simulate.Excitation".

    >>> excitation_text((("vc_dither", 30.0), ("grid", 0.03)))
    'Vcd, Vcq dither 30 V RMS, grid voltage 3 % RMS, the rest as simulate.Excitation'
    >>> excitation_text(())
    'simulate.Excitation defaults'
    """
    parts = []
    for k, val in fields:
        what, how = EXCITATION_WORDS.get(k, (k, lambda v: f"{v:g}"))
        parts.append(f"{what} {how(val)}")
    return ", ".join(parts) + ", the rest as simulate.Excitation" if parts else "simulate.Excitation defaults"


_COMMON_REASONS = (
    ("method", "chosen here: on data with sensor noise the single pass keeps the "
               "least-squares values of a support chosen before the re-fit, and the DC-link power "
               "terms where they do not belong (nearly collinear with Iod, Ioq, since Vod/Vdc "
               "barely moves); re-fitting on the support removes them (chapter 02)"),
    ("savgol_window", "chosen here: 5.1 ms at dt = 1e-4 s, which differentiates the excitation "
                      "band (2-50 Hz) to 0.08 % (simulate.Excitation)"),
    ("savgol_order", "chosen here: cubic, the usual Savitzky-Golay order for derivatives"),
    ("ident_noise_std", "chosen here: the paper gives no identification noise level; 0.1 is the std "
                  "of its estimation-phase measurement noise (covariance 1e-2, Section V-A), "
                  "applied here to every state sensor of the identification phase"),
    ("excitation", _EXCITATION_REASON),
    ("ident_window", "the paper, Section III-4: 0.5 s at 1e-4 s"),
    ("settle", "chosen here: the excitation switches on at t = 0 and its transient has died by 0.2 s"),
)


_SELECTION_REASON = (
    "the paper's rule, kept here because the estimation chapters reproduce the paper's set-up: "
    "Algorithm 1 at Table 2's gamma. The package's default, the contribution rule (no gamma), "
    "runs beside it in chapters 02 and 05")


_GAMMA_REASON = (
    "Table 2's value, chosen here for the estimation chapters: the exact Xi needs "
    "gamma > 4000/377 = 10.6 to keep every physical term, and on noisy identification data "
    "a larger gamma keeps spurious terms more often (chapter 02's gamma sweep of the "
    "single-stage plant)")


#: The identification set-up of the estimation chapters (03, 04, 05, 07, 08), per system.
#: Chapter 02 reproduces the paper's Tables 1 and 2 with the paper's own settings instead
#: (Algorithm 1 as printed, gamma 8 and 15, the default excitation) and shows this table.
ESTIMATION_DEFAULTS = {
    "single_stage": IdentificationSettings(
        library="linear+rational", selection="gamma", gamma=15.0, method="stls",
        excitation=ESTIMATION_EXCITATION,
        reasons=(("library", "chosen here: linear terms and the DC-link power terms "
                             "Iod*Vod/Vdc, Ioq*Voq/Vdc hold every term of the plant; the paper's "
                             "full library (degree 3 and sinusoids) is numerically singular on "
                             "these data (chapter 02)"),
                 ("selection", _SELECTION_REASON), ("gamma", _GAMMA_REASON)) + _COMMON_REASONS),
    "two_stage": IdentificationSettings(
        library="linear+rational+d*dc", selection="gamma", gamma=15.0, method="stls",
        excitation=ESTIMATION_EXCITATION,
        reasons=(("library", "chosen here: the single-stage library plus d*Vdc and d*Ipv, the "
                             "products of the boost equations, without a linear d: d barely moves, "
                             "so as a linear feature it is collinear with the constant input w0 "
                             "and with d*Vdc, takes huge cancelling coefficients and dominates "
                             "the relative threshold (chapter 02)"),
                 ("selection", _SELECTION_REASON), ("gamma", _GAMMA_REASON)) + _COMMON_REASONS),
}


def estimation_settings(system, *, gamma=None, method=None, savgol_window=None, savgol_order=None,
                        ident_noise_std=None, excitation=None, ident_window=None,
                        settle=None) -> IdentificationSettings:
    """``ESTIMATION_DEFAULTS[system]`` with the values given changed
    (:meth:`IdentificationSettings.with_`: the same fields, units and ranges); a value left
    at ``None`` keeps the estimation default, as a notebook parameter left at ``None``
    means "the estimation default".
    """
    check("system", system, choices=tuple(ESTIMATION_DEFAULTS))
    base = ESTIMATION_DEFAULTS[system]
    given = (gamma, method, savgol_window, savgol_order, ident_noise_std, excitation, ident_window, settle)
    if all(v is None for v in given):
        return base
    return base.with_(gamma=keep_if_none(gamma), method=keep_if_none(method),
                      savgol_window=keep_if_none(savgol_window), savgol_order=keep_if_none(savgol_order),
                      ident_noise_std=keep_if_none(ident_noise_std), excitation=keep_if_none(excitation),
                      ident_window=keep_if_none(ident_window), settle=keep_if_none(settle))


def settings_table(defaults=None):
    """The estimation settings of every system side by side, with the reason of each.

    Returns
    -------
    pandas.DataFrame
        Index: setting; one column per system (values as text) and ``reason`` (the
        reasons joined per system where they differ).
    """
    defaults = ESTIMATION_DEFAULTS if defaults is None else defaults
    rows = []
    for k in IdentificationSettings.FIELDS:
        row = {name: s.value_text(k) for name, s in defaults.items()}
        reasons = {name: s.reason(k) for name, s in defaults.items()}
        if len(set(reasons.values())) == 1:
            row["reason"] = next(iter(reasons.values()))
        else:
            row["reason"] = " | ".join(f"{n.replace('_', '-')}: {r}" for n, r in reasons.items())
        rows.append(dict(setting=k, **row))
    return pd.DataFrame(rows).set_index("setting")
