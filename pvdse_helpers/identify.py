"""Data-driven identification of the PV plants: the paper's Section III and Algorithm 1.

The pieces, each on pysindy:

* :func:`build_library`: a pysindy ``GeneralizedLibrary`` made of pysindy's own
  libraries (``PolynomialLibrary``, ``FourierLibrary``, ``CustomLibrary`` for the
  rational DC-link terms ``Iod*Vod/Vdc`` and ``Ioq*Voq/Vdc``) together with the
  :class:`~pvdse_helpers.features.FeatureSet` that describes the same columns in the
  integer encoding the filters evaluate. The correspondence is checked numerically
  every time a library is built.
* :class:`Algorithm1`: the paper's feature-selection threshold as a pysindy optimizer
  (``BaseOptimizer`` subclass): least squares, then in every equation zero each
  coefficient with ``|xi| < max|xi| / gamma``. ``mode="single"`` is the algorithm as
  printed (one pass, no re-fit); ``mode="stls"`` re-fits on the support and repeats
  until the support stops changing (sequentially thresholded least squares with the
  paper's relative threshold).
* :func:`identify`: plain arrays in, an :class:`IdentifiedModel` out: the identified
  :class:`~pvdse_helpers.features.FeatureModel` (a plain-numpy evaluator for many
  states at once), its labelled table, the support, the condition number of the library
  matrix and the fitted ``pysindy.SINDy`` object for reference.

Derivatives come from pysindy's ``SmoothedFiniteDifference`` with scipy's
Savitzky-Golay filter (the paper's smoothing), or are passed in exactly
(``derivative="exact"``, a diagnostic).

Conditioning. The states ride on large offsets (Vdc near 1500 V, Vod near 325 V), so
monomials of raw variables are nearly collinear and the paper's full library is
numerically singular. ``conditioned=True`` builds the polynomial part of the library
from centred and scaled variables ``(z - mean) / std`` and maps the fitted coefficients
back to raw monomials exactly (binomial expansion), so that the threshold of
Algorithm 1 acts, as in the paper, on coefficients in physical units. The rational and
trigonometric features are kept in raw variables (their centred forms have no finite
expansion into the raw ones).

Examples
--------
>>> threshold_relative([[-133.58, 377.0, 2.31, -38.17]], gamma=8).tolist()
[[-133.58, 377.0, 0.0, 0.0]]
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from itertools import product
from math import comb

import numpy as np
import pysindy as ps
from scipy.signal import savgol_filter

from .features import TRIG_COS, TRIG_NONE, TRIG_SIN, FeatureModel, FeatureSet
from .validation import ParameterError, check, check_bool

__all__ = [
    "LIBRARIES", "LibrarySpec", "Library", "Algorithm1", "IdentifiedModel",
    "build_library", "identify", "threshold_relative", "constant_columns",
    "compare_models", "compare_summary", "gamma_sweep", "paper_label", "condition_number",
    "label_feature",
    "paper_entries", "compare_with_paper", "paper_summary", "paper_noise_sweep", "paper_layout",
    "conditioning_table", "ledger_layout",
    "IdentificationSettings", "ESTIMATION_DEFAULTS", "ESTIMATION_EXCITATION", "estimation_settings",
    "settings_table", "identify_system",
]


# --------------------------------------------------------------------------- libraries
@dataclass(frozen=True)
class LibrarySpec:
    """What a candidate library contains.

    Attributes
    ----------
    degree : int
        Highest total degree of the polynomial part over the states and the varying
        inputs (1: linear terms only). Inputs that never vary (w0) enter linearly only.
    rational : bool
        Include the DC-link power terms ``Iod*Vod/Vdc`` and ``Ioq*Voq/Vdc``.
    trig : bool
        Include ``sin`` and ``cos`` of every state (the paper's "sinusoidal functions";
        frequency 1 only, which is what the integer feature encoding can evaluate).
    products_with : tuple of str
        Inputs whose products with the states are added (e.g. ``("d",)`` for the
        two-stage plant, whose boost equations contain ``d*Ipv`` and ``d*Vdc``).
    product_states : tuple of str
        The states those products use (default: every state).
    bilinear_only : tuple of str
        Inputs left out of the linear terms: they enter only through their products
        (the duty cycle, which barely moves: as a linear term it is nearly collinear
        with the constant and takes huge coefficients that dominate the threshold).
    """

    degree: int = 1
    rational: bool = True
    trig: bool = False
    products_with: tuple = ()
    product_states: tuple = ()
    bilinear_only: tuple = ()


LIBRARIES = {
    "linear": LibrarySpec(degree=1, rational=False),
    "linear+rational": LibrarySpec(degree=1, rational=True),
    "linear+rational+d": LibrarySpec(degree=1, rational=True, products_with=("d",)),
    # the two-stage plant with physical insight: d only times the DC-side states
    "linear+rational+d*dc": LibrarySpec(degree=1, rational=True, products_with=("d",),
                                        product_states=("Vdc", "Ipv"), bilinear_only=("d",)),
    "poly2+rational": LibrarySpec(degree=2, rational=True),
    # The paper's Section III-3: linear terms, polynomials to degree 3, sinusoids, and
    # the rational DC-link feature of its Table 1.
    "paper": LibrarySpec(degree=3, rational=True, trig=True),
}

RATIONAL_TERMS = (("Iod", "Vod", "Vdc"), ("Ioq", "Voq", "Vdc"))


@dataclass(frozen=True)
class Library:
    """A pysindy library and the FeatureSet of its output columns, in the same order.

    Attributes
    ----------
    pysindy : pysindy.GeneralizedLibrary
        Unfitted library over ``z_aug = [x, u, centred copies]``.
    features : FeatureSet
        The library's columns as raw-variable features (physical units).
    coef_map : ndarray or None, shape (L, L)
        ``theta_fit = theta_raw @ coef_map``; ``xi_raw = coef_map @ xi_fit``. None when
        the library is built from raw variables (the map is the identity).
    centre, scale : ndarray or None
        Centring and scaling of the varying variables (conditioned libraries only).
    varying : tuple of int
        Indices into ``z = [x, u]`` of the variables that vary in the data.
    spec : LibrarySpec
    """

    pysindy: object
    features: FeatureSet
    coef_map: np.ndarray | None
    centre: np.ndarray | None
    scale: np.ndarray | None
    varying: tuple
    spec: LibrarySpec

    def augment(self, x, u):
        """The control input pysindy sees: ``[u, (z_varying - centre) / scale]``."""
        u = np.asarray(u, dtype=float)
        if self.centre is None:
            return u
        z = np.concatenate([np.asarray(x, dtype=float), u], axis=-1)
        return np.concatenate([u, (z[..., list(self.varying)] - self.centre) / self.scale], axis=-1)


def constant_columns(u, input_names, rtol=1e-12):
    """Names of the input columns that never vary (peak-to-peak <= rtol * max|u_j|)."""
    u = np.asarray(u, dtype=float)
    out = []
    for j, name in enumerate(input_names):
        col = u[:, j]
        if np.ptp(col) <= rtol * max(np.max(np.abs(col)), np.finfo(float).tiny):
            out.append(name)
    return tuple(out)


def _poly_powers(nvar, degree, include_bias):
    """Exponent rows of pysindy's PolynomialLibrary (it is the source of the order)."""
    lib = ps.PolynomialLibrary(degree=degree, include_bias=include_bias)
    lib.fit(np.ones((2, nvar)))
    return np.asarray(lib.powers_, dtype=np.int64)


def build_library(spec, state_names, input_names, constant_inputs=(), conditioned=False,
                  data=None):
    """Build the pysindy library and the matching FeatureSet.

    Parameters
    ----------
    spec : str or LibrarySpec
        A name of :data:`LIBRARIES` or a spec.
    state_names, input_names : sequence of str
    constant_inputs : sequence of str
        Inputs that never vary: they enter as linear terms only (a constant times a
        monomial is collinear with the monomial), and not at all when ``conditioned``
        (the constant feature ``1`` of the centred polynomial replaces them).
    conditioned : bool
        Build the polynomial part from centred and scaled variables.
    data : tuple (x, u), optional
        Required when ``conditioned``: the data that fixes the centre and scale.

    Returns
    -------
    Library
    """
    if isinstance(spec, str):
        if spec not in LIBRARIES:
            raise ParameterError(f"parameter 'library' must be one of {list(LIBRARIES)}, got {spec!r}")
        spec = LIBRARIES[spec]
    states, inputs = tuple(state_names), tuple(input_names)
    variables = states + inputs
    nz = len(variables)
    const = [variables.index(c) for c in constant_inputs]
    varying = tuple(j for j in range(nz) if j not in const)
    for name in spec.bilinear_only:
        if name not in spec.products_with:
            raise ParameterError(f"library bilinear_only: {name!r} must also be in products_with")
    pstates = spec.product_states or states
    for name in pstates:
        if name not in states:
            raise ParameterError(f"library product_states: unknown state {name!r}; known: {list(states)}")
    no_lin = [variables.index(v) for v in spec.bilinear_only]
    for name in spec.products_with:
        if name not in inputs:
            raise ParameterError(f"library products_with: unknown input {name!r}; known: {list(inputs)}")
        if name in constant_inputs:
            raise ParameterError(f"library products_with: input {name!r} never varies in the data, "
                                 "so its products with the states are collinear with the states")
    if spec.products_with and spec.degree >= 2:
        raise ParameterError("library: products_with duplicates the polynomial terms when "
                             f"degree >= 2 (got degree {spec.degree})")
    centre = scale = None
    if conditioned:
        if data is None:
            raise ValueError("conditioned libraries need data=(x, u) for the centring")
        z = np.concatenate([np.asarray(data[0], float), np.asarray(data[1], float)], axis=1)
        centre = z[:, list(varying)].mean(axis=0)
        scale = z[:, list(varying)].std(axis=0)
        # offset of the centred copies inside z_aug = [x, u, centred]
        cbase = nz
        poly_inputs = [cbase + k for k, j in enumerate(varying) if j not in no_lin]
    else:
        poly_inputs = [j for j in varying if j not in no_lin]
    poly_vars = [j for j in varying if j not in no_lin]

    libs, inputs_per_library, rows = [], [], []   # rows: raw powers / trig per block
    # 1. polynomial part (with the constant feature when centred)
    P = _poly_powers(len(poly_inputs), spec.degree, include_bias=conditioned)
    libs.append(ps.PolynomialLibrary(degree=spec.degree, include_bias=conditioned))
    inputs_per_library.append(poly_inputs)
    poly_raw = np.zeros((len(P), nz), dtype=np.int64)
    poly_raw[:, poly_vars] = P
    # 2. constant inputs, linear only (raw variables)
    lin_const = np.zeros((0, nz), dtype=np.int64)
    if const and not conditioned:
        libs.append(ps.PolynomialLibrary(degree=1, include_bias=False))
        inputs_per_library.append(list(const))
        lin_const = np.zeros((len(const), nz), dtype=np.int64)
        for r, j in enumerate(const):
            lin_const[r, j] = 1
    # 3. sin and cos of the states (raw), pysindy's FourierLibrary
    trig_rows = []
    if spec.trig:
        libs.append(ps.FourierLibrary(n_frequencies=1))
        inputs_per_library.append(list(range(len(states))))
        for j in range(len(states)):
            trig_rows += [(TRIG_SIN, j), (TRIG_COS, j)]
    # 4. rational DC-link terms (raw): a CustomLibrary per term, f(a, b, c) = a*b/c
    rat_rows = []
    if spec.rational:
        for a, b, c in RATIONAL_TERMS:
            if not all(v in states for v in (a, b, c)):
                raise ParameterError(f"library {spec}: the rational term {a}*{b}/{c} needs "
                                     f"states {a}, {b}, {c}; states are {list(states)}")
            libs.append(ps.CustomLibrary(library_functions=[lambda p, q, r: p * q / r],
                                         function_names=[lambda p, q, r: f"{p}*{q}/{r}"]))
            inputs_per_library.append([states.index(a), states.index(b), states.index(c)])
            row = np.zeros(nz, dtype=np.int64)
            row[[states.index(a), states.index(b)]] = 1
            row[states.index(c)] = -1
            rat_rows.append(row)
    # 5. products of chosen inputs with every state: a tensor product of two linear
    #    libraries (pysindy's GeneralizedLibrary tensor_array)
    tensor_array, exclude, prod_rows = None, [], []
    if spec.products_with:
        ia = len(libs)
        libs.append(ps.PolynomialLibrary(degree=1, include_bias=False))
        libs.append(ps.PolynomialLibrary(degree=1, include_bias=False))
        sidx = [states.index(v) for v in pstates]
        # centred products expand into linear terms of their factors; with
        # bilinear_only those are absent, so such products stay in raw variables
        centred_products = conditioned and not spec.bilinear_only
        if centred_products:
            pos = {j: cbase + k for k, j in enumerate(varying)}
            inputs_per_library.append([pos[j] for j in sidx])
            inputs_per_library.append([pos[variables.index(v)] for v in spec.products_with])
        else:
            inputs_per_library.append(sidx)
            inputs_per_library.append([variables.index(v) for v in spec.products_with])
        exclude = [ia, ia + 1]
        tensor_array = [[0] * ia + [1, 1]]
        for v in spec.products_with:
            for j in sidx:
                row = np.zeros(nz, dtype=np.int64)
                row[j] += 1
                row[variables.index(v)] += 1
                prod_rows.append(row)

    pieces = [poly_raw, lin_const] + ([np.array(rat_rows)] if rat_rows else [])
    powers = [r for blk in pieces for r in blk]
    trig = [TRIG_NONE] * len(powers)
    trig_var = [-1] * len(powers)
    # trig rows have no monomial factor
    for code, j in trig_rows:
        powers.append(np.zeros(nz, dtype=np.int64))
        trig.append(code)
        trig_var.append(j)
    for row in prod_rows:
        powers.append(row)
        trig.append(TRIG_NONE)
        trig_var.append(-1)
    candidate = FeatureSet(states, inputs, np.array(powers, dtype=np.int64).reshape(-1, nz),
                           np.array(trig), np.array(trig_var))
    centred = np.zeros(len(candidate), dtype=bool)
    if conditioned:
        centred[:len(poly_raw)] = True
        if spec.products_with and centred_products:
            centred[len(candidate) - len(prod_rows):] = True
    glib = ps.GeneralizedLibrary(libs, tensor_array=tensor_array,
                                 inputs_per_library=inputs_per_library,
                                 exclude_libraries=exclude)
    # The candidate rows are the library's columns as a set; their order is read off by
    # evaluating both on probe data (robust to pysindy's ordering conventions).
    lib = Library(glib, candidate, None, centre, scale, varying, spec)
    order, coef_map = _match_columns(lib, nz, conditioned, centred)
    features = FeatureSet(states, inputs, candidate.powers[order], candidate.trig[order],
                          candidate.trig_var[order])
    if coef_map is not None:
        coef_map = coef_map[np.ix_(order, order)]
    return Library(glib, features, coef_map, centre, scale, varying, spec)


def _probe(nz, varying, seed=12345, n=64):
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.5, 2.0, size=(n, nz))
    return z


def _expansion_map(fs: FeatureSet, centre, scale, varying, centred):
    """``M`` with ``theta_centred = theta_raw @ M`` for the monomial rows of ``fs``.

    A centred monomial ``prod_j ((z_j - c_j) / s_j) ** p_j`` expands by the binomial
    theorem into raw monomials of lower or equal degree, all of which are rows of the
    same (degree-closed) library; rows with a trig factor or negative powers are raw
    already and map to themselves.
    """
    L = len(fs)
    index = {tuple(fs.powers[i]): i for i in range(L) if fs.trig[i] == TRIG_NONE}
    M = np.eye(L)
    pos = {j: k for k, j in enumerate(varying)}
    for i in range(L):
        p = fs.powers[i]
        if not centred[i]:
            continue
        M[:, i] = 0.0
        vars_ = [j for j in np.flatnonzero(p)]
        for ks in product(*[range(p[j] + 1) for j in vars_]):
            coef = 1.0
            raw = np.zeros_like(p)
            for j, k in zip(vars_, ks):
                c, s = centre[pos[j]], scale[pos[j]]
                coef *= comb(int(p[j]), k) * (-c) ** (int(p[j]) - k) / s ** int(p[j])
                raw[j] = k
            r = index.get(tuple(raw))
            if r is None:
                raise ValueError(f"centred feature {fs.names[i]!r} expands into a raw monomial "
                                 "that the library lacks")
            M[r, i] += coef
    return M


def _match_columns(lib: Library, nz, conditioned, centred):
    """Order of the candidate FeatureSet rows that reproduces the pysindy columns."""
    fs = lib.features
    z = _probe(nz, lib.varying)
    nx = len(fs.state_names)
    x, u = z[:, :nx], z[:, nx:]
    raw = fs.evaluate(x, u)
    coef_map = None
    if conditioned:
        # probe centring: exercise the map on the probe data itself
        probe_lib = Library(lib.pysindy, fs, None, z[:, list(lib.varying)].mean(0),
                            z[:, list(lib.varying)].std(0), lib.varying, lib.spec)
        Mp = _expansion_map(fs, probe_lib.centre, probe_lib.scale, lib.varying, centred)
        target = raw @ Mp
        uaug = probe_lib.augment(x, u)
    else:
        target = raw
        uaug = u
    glib = lib.pysindy        # fitted here on probe data; ps.SINDy.fit refits it
    glib.fit(np.concatenate([x, uaug], axis=1))
    T = np.asarray(glib.transform(np.concatenate([x, uaug], axis=1)))
    if T.shape[1] != len(fs):
        raise RuntimeError(f"pysindy library has {T.shape[1]} columns, FeatureSet {len(fs)}")
    order = []
    used = set()
    for c in range(T.shape[1]):
        err = np.max(np.abs(target - T[:, [c]]), axis=0) / (np.max(np.abs(T[:, c])) + 1e-300)
        err[list(used)] = np.inf
        i = int(np.argmin(err))
        if err[i] > 1e-9:
            raise RuntimeError(f"pysindy column {c} matches no FeatureSet row (best {err[i]:.2e})")
        order.append(i)
        used.add(i)
    order = np.array(order)
    if conditioned:
        coef_map = _expansion_map(fs, lib.centre, lib.scale, lib.varying, centred)
    return order, coef_map


# --------------------------------------------------------------------------- optimizer
def threshold_relative(coef, gamma):
    """Algorithm 1's threshold on a coefficient matrix whose rows are equations.

    In every row ``j``, zero each entry with ``|coef[j, i]| < max_i |coef[j, i]| / gamma``
    (strict, as printed; the dominant element is the largest absolute value). An
    all-zero row stays all zero.

    Parameters
    ----------
    coef : ndarray, shape (n_equations, n_features)
    gamma : float
        Sparsity tuning factor, > 0.

    Returns
    -------
    ndarray
        A thresholded copy.
    """
    coef = np.array(coef, dtype=float, copy=True)
    mu = np.max(np.abs(coef), axis=1, keepdims=True) if coef.size else np.zeros((len(coef), 1))
    coef[np.abs(coef) < mu / gamma] = 0.0
    return coef


class Algorithm1(ps.optimizers.BaseOptimizer):
    """The paper's Algorithm 1 (feature selection sparse regression) for ``ps.SINDy``.

    Least squares ``Xi = Theta \\ Xdot``, then in every equation zero each coefficient
    smaller in magnitude than the equation's largest magnitude divided by ``gamma``.

    Parameters
    ----------
    gamma : float
        Sparsity tuning factor, > 0 (the paper uses 8 and 15).
    mode : {"single", "stls"}
        ``"single"``: one threshold pass on the least-squares coefficients, no re-fit
        (Algorithm 1 as printed). ``"stls"``: re-fit by least squares on the support and
        threshold again, until the support stops changing or ``max_iter`` passes.
    coef_map : ndarray, shape (L, L), optional
        ``xi_physical = coef_map @ xi_fit`` when the library columns are not the
        physical features (centred library); the threshold then acts on physical
        coefficients and ``coef_`` is mapped back to the fit basis so that pysindy's
        ``predict`` stays consistent.
    max_iter : int
        Bound on the STLS passes.

    Attributes
    ----------
    coef_ : ndarray, shape (n_equations, L)
        Coefficients in the fit basis (rows are equations, as in pysindy).
    coef_physical_ : ndarray, shape (n_equations, L)
        The same in the physical basis.
    coef_lstsq_physical_ : ndarray, shape (n_equations, L)
        The least-squares coefficients before any threshold (physical basis): the
        values Table 1 prints in grey for removed terms.
    n_passes_ : int
        Threshold passes done.
    """

    def __init__(self, gamma=8.0, mode="single", coef_map=None, max_iter=20, copy_X=True):
        super().__init__(max_iter=max_iter, normalize_columns=False, copy_X=copy_X, unbias=False)
        self.gamma = gamma
        self.mode = mode
        self.coef_map = coef_map

    def _reduce(self, x, y):
        check("gamma", self.gamma, low=0, low_open=True)
        check("mode", self.mode, choices=("single", "stls"))
        M = self.coef_map
        fit = np.asarray(self.coef_, dtype=float)                # (n_eq, L) least squares
        phys = fit if M is None else fit @ M.T
        self.coef_lstsq_physical_ = phys.copy()
        support = threshold_relative(phys, self.gamma) != 0
        phys = np.where(support, phys, 0.0)
        self.n_passes_ = 1
        if self.mode == "stls":
            raw = x if M is None else x @ np.linalg.inv(M)     # physical columns
            for _ in range(self.max_iter - 1):
                new = np.zeros_like(phys)
                for j in range(len(phys)):
                    s = np.flatnonzero(support[j])
                    if len(s):
                        A = raw[:, s]
                        # unit-norm columns: a diagonal scaling, exact to undo, that
                        # keeps the small support problems well conditioned
                        nrm = np.linalg.norm(A, axis=0)
                        nrm[nrm == 0] = 1.0
                        new[j, s] = np.linalg.lstsq(A / nrm, y[:, j], rcond=None)[0] / nrm
                new_support = threshold_relative(new, self.gamma) != 0
                phys = np.where(new_support, new, 0.0)
                self.n_passes_ += 1
                self.history_.append(phys if M is None else phys @ np.linalg.inv(M).T)
                if np.array_equal(new_support, support):
                    break
                support = new_support
        self.coef_physical_ = phys
        self.coef_ = phys if M is None else phys @ np.linalg.inv(M).T


# --------------------------------------------------------------------------- identify
def condition_number(theta, scaled=False):
    """2-norm condition number of a library matrix (optionally with unit-norm columns)."""
    A = np.asarray(theta, dtype=float)
    if scaled:
        nrm = np.linalg.norm(A, axis=0)
        nrm[nrm == 0] = 1.0
        A = A / nrm
    s = np.linalg.svd(A, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


@dataclass(frozen=True)
class IdentifiedModel:
    """Result of :func:`identify`.

    Attributes
    ----------
    model : FeatureModel
        The identified right-hand side in physical units: ``model.rhs(x, u)`` is a plain
        numpy evaluator over any leading shape (sigma points), ``model.xi`` is Xi.
    xi_lstsq : ndarray, shape (L, n)
        Least-squares coefficients before the threshold (physical units).
    cond : float
        Condition number of the library matrix the least squares solved (the centred
        one when ``conditioned``).
    cond_raw : float
        Condition number of the library matrix in raw variables (the paper's).
    settings : dict
        The arguments of the fit (library, gamma, method, derivative, window, ...).
    sindy : pysindy.SINDy
        The fitted pysindy model (reference only: far too slow for a filter).
    library : Library
    x, u, xdot : ndarray
        The (smoothed, trimmed) samples the regression used.
    warnings : tuple of str
    """

    model: FeatureModel
    xi_lstsq: np.ndarray
    cond: float
    cond_raw: float
    settings: dict
    sindy: object
    library: Library
    x: np.ndarray
    u: np.ndarray
    xdot: np.ndarray
    warnings: tuple = field(default=())

    @property
    def support(self) -> np.ndarray:
        """Boolean (L, n): which features each equation keeps."""
        return self.model.support

    @property
    def features(self) -> FeatureSet:
        return self.model.features

    def rhs(self, x, u):
        """The identified ``f(x, u)`` (plain numpy, vectorised)."""
        return self.model.rhs(x, u)

    def table(self, nonzero_only=True):
        """Xi as a DataFrame: FeatureSet names as rows, ``d<state>/dt`` as columns."""
        return self.model.table(nonzero_only=nonzero_only)

    def predict_pysindy(self, x, u):
        """pysindy's own ``predict`` of the same model (slow; for checks)."""
        return self.sindy.predict(np.asarray(x, float), u=self.library.augment(x, u))

    def residual_rms(self):
        """RMS of ``xdot - f(x, u)`` over the data, per state."""
        r = self.xdot - self.model.rhs(self.x, self.u)
        return dict(zip(self.model.state_names, np.sqrt(np.mean(r ** 2, axis=0))))


def _check_array(name, a, ncols, names_label):
    a = np.asarray(a, dtype=float)
    if a.ndim != 2:
        raise ParameterError(f"parameter {name!r} must be a 2-D array (samples, {names_label}), "
                             f"got shape {a.shape}")
    if a.shape[1] != ncols:
        raise ParameterError(f"parameter {name!r} has {a.shape[1]} columns, but {ncols} "
                             f"{names_label} are named")
    bad = ~np.isfinite(a)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ParameterError(f"parameter {name!r} has {int(bad.sum())} NaN or infinite "
                             f"value(s), the first at sample {r}, column {c}; all must be finite")
    return a


def check_degenerate_data(x, u, state_names, input_names, rtol=1e-12, rank_tol=1e-10):
    """ParameterError for data that no least squares can identify from, naming the variables.

    * a state column that never varies (constant, or all zero): its derivative is zero
      and every feature built from it is collinear with another;
    * variables that are linearly dependent in the data (a state or a varying input that
      is an exact linear combination of others, e.g. a duplicated column): the linear
      part of every library is then rank-deficient. Tested on the centred, unit-variance
      columns of ``[x, u]``: smallest singular value below ``rank_tol`` times the largest.

    Inputs that never vary are not an error: :func:`identify` handles them
    (:func:`constant_columns`). A dependence that only appears among nonlinear features
    is not caught here.
    """
    x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
    const = [n for j, n in enumerate(state_names)
             if np.ptp(x[:, j]) <= rtol * max(np.max(np.abs(x[:, j])), np.finfo(float).tiny)]
    if const:
        raise ParameterError(f"parameter 'x': state(s) {const} never vary in the data (constant or "
                             "all zero); every state must vary to be identified")
    names = list(state_names) + [n for n in input_names if n not in constant_columns(u, input_names, rtol)]
    z = np.column_stack([x] + [u[:, [j]] for j, n in enumerate(input_names) if n in names])
    z = (z - z.mean(axis=0)) / z.std(axis=0)
    _, sv, vt = np.linalg.svd(z, full_matrices=False)
    if sv[-1] < rank_tol * sv[0]:
        v = np.abs(vt[-1])
        dep = [names[j] for j in np.flatnonzero(v > 0.1 * v.max())]
        rank = int(np.sum(sv >= rank_tol * sv[0]))
        raise ParameterError(f"parameters 'x', 'u': the variables {dep} are linearly dependent in the "
                             f"data (rank {rank} of {len(names)} varying columns), so the library is "
                             "rank-deficient; remove or excite one of them")


def identify(x, u, dt, state_names, input_names, library="linear+rational", gamma=8.0,
             method="single", derivative="savgol", xdot=None, savgol_window=21,
             savgol_order=3, conditioned=False, smooth_inputs=True, input_alignment="none",
             trim=None, compute_cond=True):
    """Identify ``xdot = theta(x, u) @ Xi`` from sampled data with Algorithm 1.

    Parameters
    ----------
    x : array_like, shape (N, n)
        State samples (SI units: A, V), one row per sample, evenly spaced by ``dt``.
    u : array_like, shape (N, d)
        Input samples (V, rad/s, A, duty cycle).
    dt : float
        Sampling interval [s], > 0 (the paper: 1e-4).
    state_names, input_names : sequence of str
        Names of the columns of ``x`` and ``u``.
    library : str or LibrarySpec
        A name of :data:`LIBRARIES` ("linear", "linear+rational", "linear+rational+d",
        "poly2+rational", "paper") or a spec.
    gamma : float
        Sparsity tuning factor of Algorithm 1, > 0 (paper: 8 and 15).
    method : {"single", "stls"}
        Algorithm 1 as printed, or with re-fits until the support is stable.
    derivative : {"savgol", "exact"}
        Savitzky-Golay smoothing then central differences (pysindy's
        ``SmoothedFiniteDifference``), or the given ``xdot`` (diagnostic).
    xdot : array_like, shape (N, n), optional
        Exact derivatives [unit/s]; required when ``derivative="exact"``.
    savgol_window : int
        Savitzky-Golay window length in samples: odd, in [3, N].
    savgol_order : int
        Savitzky-Golay polynomial order, in [1, savgol_window - 1].
    conditioned : bool
        Centre and scale the variables of the polynomial features (coefficients are
        mapped back to physical units exactly).
    smooth_inputs : bool
        Apply the same Savitzky-Golay filter to the inputs (for a linear plant the
        filtered signals then obey the same equations exactly).
    input_alignment : {"none", "zoh"}
        "zoh": inputs held over each step (a discrete controller) are replaced by the
        mean of adjacent samples, which is what the central difference at a sample sees.
    trim : int, optional
        Samples dropped at each end (edge effects of the filter); default half a window
        for "savgol", 0 for "exact".
    compute_cond : bool
        Compute the condition numbers (two SVDs of the library matrix).

    Returns
    -------
    IdentifiedModel

    Raises
    ------
    ParameterError
        For a bad parameter or bad data, before any fitting.
    """
    # ---- validation, before anything long
    state_names, input_names = tuple(state_names), tuple(input_names)
    gamma = check("gamma", gamma, low=0, low_open=True)
    method = check("method", method, choices=("single", "stls"))
    derivative = check("derivative", derivative, choices=("savgol", "exact"))
    input_alignment = check("input_alignment", input_alignment, choices=("none", "zoh"))
    conditioned = check_bool("conditioned", conditioned)
    smooth_inputs = check_bool("smooth_inputs", smooth_inputs)
    dt = check("dt", dt, low=0, low_open=True, high=np.inf, high_open=True)
    if isinstance(library, str):
        check("library", library, choices=tuple(LIBRARIES))
    x = _check_array("x", x, len(state_names), "states")
    u = _check_array("u", u, len(input_names), "inputs")
    N = len(x)
    if len(u) != N:
        raise ParameterError(f"parameters 'x' and 'u' must have the same number of samples, "
                             f"got {N} and {len(u)}")
    check_degenerate_data(x, u, state_names, input_names)
    if derivative == "exact":
        if xdot is None:
            raise ParameterError("parameter 'xdot' is required when derivative='exact'")
        xdot = _check_array("xdot", xdot, len(state_names), "states")
        if len(xdot) != N:
            raise ParameterError(f"parameter 'xdot' must have as many samples as 'x' ({N}), got {len(xdot)}")
    else:
        savgol_window = check("savgol_window", savgol_window, low=3, high=N, odd=True)
        savgol_order = check("savgol_order", savgol_order, low=1, high=savgol_window - 1, integer=True)
    if trim is None:
        trim = savgol_window // 2 if derivative == "savgol" else 0
    trim = check("trim", trim, low=0, high=max(0, (N - 3) // 2), integer=True)
    msgs = []
    const = constant_columns(u, input_names)
    for name in const:
        msg = (f"input {name!r} never varies in the data: it is collinear with a constant and "
               f"enters the library as a linear term only"
               + (" (replaced by the constant feature '1' in the conditioned library)" if conditioned else ""))
        warnings.warn(msg, UserWarning, stacklevel=2)
        msgs.append(msg)

    # ---- derivatives and smoothing (pysindy's differentiation, scipy's filter)
    if input_alignment == "zoh":
        # u[k] is held on [t_k, t_k+1); the central difference at t_k spans u[k-1], u[k]
        u = np.concatenate([u[:1], 0.5 * (u[1:] + u[:-1])])
    t = np.arange(N) * dt
    if derivative == "savgol":
        diff = ps.SmoothedFiniteDifference(
            smoother_kws={"window_length": savgol_window, "polyorder": savgol_order})
        xd = np.asarray(diff(x, t))
        xs = np.asarray(diff.smoothed_x_)
        us = savgol_filter(u, savgol_window, savgol_order, axis=0) if smooth_inputs else u
        # a constant column must stay exactly constant (the filter leaves rounding noise)
        for name in const:
            j = input_names.index(name)
            us[:, j] = u[:, j]
    else:
        diff = None
        xd, xs, us = xdot, x, u
    sl = slice(trim, N - trim)
    xs, us, xd, t = xs[sl], us[sl], xd[sl], t[sl]

    # ---- library, optimizer, fit
    lib = build_library(library, state_names, input_names, constant_inputs=const,
                        conditioned=conditioned, data=(xs, us))
    if len(xs) < len(lib.features):
        msg = (f"{len(xs)} samples for {len(lib.features)} features: the least squares is "
               "underdetermined")
        warnings.warn(msg, UserWarning, stacklevel=2)
        msgs.append(msg)
    opt = Algorithm1(gamma=gamma, mode=method, coef_map=lib.coef_map)
    model = ps.SINDy(optimizer=opt, feature_library=lib.pysindy, differentiation_method=diff)
    uaug = lib.augment(xs, us)
    variables = state_names + input_names
    aug_names = list(input_names)
    if lib.centre is not None:
        aug_names += [f"{variables[j]}~" for j in lib.varying]   # centred copies
    model.fit(xs, t=dt, x_dot=xd, u=uaug, feature_names=list(state_names) + aug_names)
    xi = opt.coef_physical_.T
    fm = FeatureModel(lib.features, xi)
    cond = cond_raw = float("nan")
    if compute_cond:
        theta_fit = np.asarray(lib.pysindy.transform(np.concatenate([xs, uaug], axis=1)))
        cond = condition_number(theta_fit)
        cond_raw = cond if lib.coef_map is None else condition_number(lib.features.evaluate(xs, us))
    settings = dict(library=library if isinstance(library, str) else str(library), gamma=gamma,
                    method=method, derivative=derivative, conditioned=conditioned,
                    savgol_window=savgol_window if derivative == "savgol" else None,
                    savgol_order=savgol_order if derivative == "savgol" else None,
                    smooth_inputs=smooth_inputs, input_alignment=input_alignment, trim=trim,
                    dt=dt, n_samples=len(xs), n_features=len(lib.features),
                    constant_inputs=const, passes=opt.n_passes_)
    return IdentifiedModel(fm, opt.coef_lstsq_physical_.T.copy(), cond, cond_raw, settings,
                           model, lib, xs, us, xd, tuple(msgs))


# --------------------------------------------------------------------------- settings
#: The excitation of the estimation chapters' identification records: the values that
#: differ from :class:`pvdse_helpers.simulate.Excitation`'s defaults (which chapter 02's
#: tables use). Both systems share it (``pv_voltage`` and ``duty`` act on the two-stage
#: plant only), so that a microgrid of both kinds can use one.
ESTIMATION_EXCITATION = (("vc_dither", 30.0), ("grid", 0.03), ("pv_voltage", 0.03))

_EXCITATION_REASON = (
    "chosen here: Vcd, Vcq dithered by 30 V RMS (default 10 V), both grid-voltage axes by 3 % "
    "(default 1 %) and Vpv by 3 % (default 1 %), the rest as simulate.Excitation. With the "
    "default excitation, sensor noise of std 0.1 leaves spurious DC-link power terms and "
    "coefficients off by up to tens of percent in the ac rows on most seeds, and spurious "
    "terms in the Ipv row: the excitation must move the states well above the noise. The "
    "duty cycle cannot be moved by its own dither (the boost current loop cancels it); it "
    "follows Vpv, since d is close to 1 - Vpv/Vdc (chapter 02 measures all three)")


@dataclass(frozen=True)
class IdentificationSettings:
    """One named, validated set-up of the identification phase (SI units).

    Attributes
    ----------
    library : str
        A name of :data:`LIBRARIES`.
    gamma : float
        Sparsity factor of Algorithm 1 [1], in (0, 1e6].
    method : {"single", "stls"}
        Algorithm 1 as printed, or re-fitted until its support is stable.
    savgol_window : int
        Savitzky-Golay window [samples], odd, in [3, 2001].
    savgol_order : int
        Savitzky-Golay polynomial order [1], in [1, savgol_window - 1].
    noise_std : float
        Standard deviation of the white sensor noise added to every state of the
        identification record [A or V], in [0, 10].
    excitation : tuple of (str, float)
        Fields of :class:`pvdse_helpers.simulate.Excitation` that differ from its
        defaults (its seed excluded: :meth:`excitation_for` sets it).
    window : float
        Length of the identification window [s], in (0, 100].
    settle : float
        Excited time dropped before the window [s], in [0, 100].
    reasons : tuple of (str, str)
        The source of each value, ``(field, reason)``; shown by :meth:`as_rows`.

    Examples
    --------
    >>> s = ESTIMATION_DEFAULTS["two_stage"]
    >>> (s.library, s.gamma, s.method, s.noise_std)
    ('linear+rational+d*dc', 15.0, 'stls', 0.1)
    >>> s.with_(gamma=30.0).gamma
    30.0
    """

    library: str
    gamma: float
    method: str = "stls"
    savgol_window: int = 51
    savgol_order: int = 3
    noise_std: float = 0.1
    excitation: tuple = ()
    window: float = 0.5
    settle: float = 0.2
    reasons: tuple = field(default=(), compare=False)

    FIELDS = ("library", "gamma", "method", "savgol_window", "savgol_order", "noise_std",
              "excitation", "window", "settle")

    def __post_init__(self):
        check("library", self.library, choices=tuple(LIBRARIES))
        check("gamma", self.gamma, low=0, low_open=True, high=1e6)
        check("method", self.method, choices=("single", "stls"))
        check("savgol_window", self.savgol_window, low=3, high=2001, odd=True)
        check("savgol_order", self.savgol_order, low=1, high=self.savgol_window - 1, integer=True)
        check("noise_std", self.noise_std, low=0, high=10)
        check("window", self.window, low=0, low_open=True, high=100)
        check("settle", self.settle, low=0, high=100)
        exc = dict(self.excitation)
        if "seed" in exc:
            raise ParameterError("parameter 'excitation' must not set 'seed' "
                                 "(excitation_for(seed) sets it)")
        self.excitation_for(0)        # simulate.Excitation validates every value by name
        for name, _ in self.reasons:
            if name not in self.FIELDS:
                raise ParameterError(f"parameter 'reasons' names an unknown setting {name!r}; "
                                     f"known: {list(self.FIELDS)}")

    def with_(self, **changes) -> "IdentificationSettings":
        """A copy with some values changed (validated again); their reasons become
        "changed here"."""
        moved = [k for k in changes if k != "reasons" and getattr(self, k) != changes[k]]
        keep = tuple((k, v) for k, v in self.reasons if k not in moved)
        changed = tuple((k, "changed here from the default") for k in moved)
        return replace(self, **changes, reasons=changes.get("reasons", keep + changed))

    def excitation_for(self, seed):
        """The :class:`pvdse_helpers.simulate.Excitation` of an identification record."""
        from .simulate import Excitation

        return Excitation(**dict(self.excitation), seed=int(seed))

    def add_noise(self, x, seed):
        """``x`` plus white noise of std ``noise_std`` [A or V], drawn from ``seed``.

        The draw is ``default_rng([seed, 7919])``, the one the case studies use.
        """
        x = np.asarray(x, dtype=float)
        if self.noise_std == 0:
            return x.copy()
        return x + self.noise_std * np.random.default_rng([int(seed), 7919]).standard_normal(x.shape)

    def identify(self, x, u, dt, state_names, input_names, **overrides):
        """:func:`identify` with these settings (``overrides`` win). The warning that
        ``w0`` never varies is expected here and silenced; others pass through."""
        kw = dict(library=self.library, gamma=self.gamma, method=self.method,
                  savgol_window=self.savgol_window, savgol_order=self.savgol_order)
        kw.update(overrides)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=r"input .* never varies", category=UserWarning)
            return identify(x, u, dt, state_names, input_names, **kw)

    def reason(self, name):
        """The source of one setting's value."""
        return dict(self.reasons).get(name, "")

    def value_text(self, name):
        """A setting's value as text (the excitation as ``name value`` pairs)."""
        v = getattr(self, name)
        if name == "excitation":
            return ", ".join(f"{k} {val:g}" for k, val in v) or "simulate.Excitation defaults"
        return f"{v:g}" if isinstance(v, float) else str(v)

    def as_rows(self):
        """(setting, value, reason) rows for a chapter's settings table."""
        return [(k, self.value_text(k), self.reason(k)) for k in self.FIELDS]


_COMMON_REASONS = (
    ("method", "chosen here: on data with sensor noise the single pass keeps the "
               "least-squares values of a support chosen before the re-fit, and the DC-link power "
               "terms where they do not belong (nearly collinear with Iod, Ioq, since Vod/Vdc "
               "barely moves); re-fitting on the support removes them (chapter 02)"),
    ("savgol_window", "chosen here: 5.1 ms at dt = 1e-4 s, which differentiates the excitation "
                      "band (2-50 Hz) to 0.08 % (simulate.Excitation)"),
    ("savgol_order", "chosen here: cubic, the usual Savitzky-Golay order for derivatives"),
    ("noise_std", "chosen here: the paper gives no identification noise level; 0.1 is the std "
                  "of its estimation-phase measurement noise (covariance 1e-2, Section V-A), "
                  "applied here to every state sensor of the identification phase"),
    ("excitation", _EXCITATION_REASON),
    ("window", "the paper, Section III-4: 0.5 s at 1e-4 s"),
    ("settle", "chosen here: the excitation switches on at t = 0 and its transient has died by 0.2 s"),
)

_GAMMA_REASON = (
    "Table 2's value, chosen here for the estimation chapters: the exact Xi needs "
    "gamma > 4000/377 = 10.6 to keep every physical term, and on noisy identification data "
    "a larger gamma keeps spurious terms more often (chapter 02 compares 15 and 30 over seeds)")

#: The identification set-up of the estimation chapters (03, 04, 05, 07, 08), per system.
#: Chapter 02 reproduces the paper's Tables 1 and 2 with the paper's own settings instead
#: (Algorithm 1 as printed, gamma 8 and 15, the default excitation) and shows this table.
ESTIMATION_DEFAULTS = {
    "single_stage": IdentificationSettings(
        library="linear+rational", gamma=15.0, excitation=ESTIMATION_EXCITATION,
        reasons=(("library", "chosen here: linear terms and the DC-link power terms "
                             "Iod*Vod/Vdc, Ioq*Voq/Vdc hold every term of the plant; the paper's "
                             "full library (degree 3 and sinusoids) is numerically singular on "
                             "these data (chapter 02)"),
                 ("gamma", _GAMMA_REASON)) + _COMMON_REASONS),
    "two_stage": IdentificationSettings(
        library="linear+rational+d*dc", gamma=15.0, excitation=ESTIMATION_EXCITATION,
        reasons=(("library", "chosen here: the single-stage library plus d*Vdc and d*Ipv, the "
                             "products of the boost equations, without a linear d: d barely moves, "
                             "so as a linear feature it is collinear with the constant input w0 "
                             "and with d*Vdc, takes huge cancelling coefficients and dominates "
                             "the relative threshold (chapter 02)"),
                 ("gamma", _GAMMA_REASON)) + _COMMON_REASONS),
}


def estimation_settings(system, **changes) -> IdentificationSettings:
    """``ESTIMATION_DEFAULTS[system]`` with some values changed (``None`` values ignored).

    A notebook parameter left at ``None`` thus means "the estimation default".
    """
    check("system", system, choices=tuple(ESTIMATION_DEFAULTS))
    changes = {k: v for k, v in changes.items() if v is not None}
    base = ESTIMATION_DEFAULTS[system]
    return base.with_(**changes) if changes else base


def settings_table(defaults=None):
    """The estimation settings of every system side by side, with the reason of each.

    Returns
    -------
    pandas.DataFrame
        Index: setting; one column per system (values as text) and ``reason`` (the
        reasons joined per system where they differ).
    """
    import pandas as pd

    defaults = ESTIMATION_DEFAULTS if defaults is None else defaults
    rows = []
    for k in IdentificationSettings.FIELDS:
        row = {name: s.value_text(k) for name, s in defaults.items()}
        reasons = {name: s.reason(k) for name, s in defaults.items()}
        if len(set(reasons.values())) == 1:
            row["reason"] = next(iter(reasons.values()))
        else:
            row["reason"] = " | ".join(f"{n}: {r}" for n, r in reasons.items())
        rows.append(dict(setting=k, **row))
    return pd.DataFrame(rows).set_index("setting")


def identify_system(system, settings=None, seed=0, params=None, dt=1e-4, progress=False):
    """Simulate an excited identification record, add the sensor noise, identify.

    Parameters
    ----------
    system : {"single_stage", "two_stage"}
    settings : IdentificationSettings, optional
        Default ``ESTIMATION_DEFAULTS[system]``.
    seed : int
        Seed of the excitation (:meth:`IdentificationSettings.excitation_for`) and of
        the sensor noise (:meth:`IdentificationSettings.add_noise`).
    params : PVParams, optional
        The plant (default: the paper's).
    dt : float
        Sample time [s], in (0, 1e-3].
    progress : bool
        tqdm bar of the simulation.

    Returns
    -------
    fit : IdentifiedModel
    run : pvdse_helpers.simulate.SimResult
        The true (noise-free) record.
    """
    from . import simulate as sim
    from .systems import get_system

    check("system", system, choices=tuple(ESTIMATION_DEFAULTS))
    s = ESTIMATION_DEFAULTS[system] if settings is None else settings
    if not isinstance(s, IdentificationSettings):
        raise ParameterError(f"parameter 'settings' must be an IdentificationSettings, got {type(s).__name__}")
    seed = check("seed", seed, low=0, integer=True)
    dt = check("dt", dt, low=0, low_open=True, high=1e-3)
    run = sim.identification_run(system, params=params, window=s.window, settle=s.settle,
                                 seed=seed, dt=dt, excitation=s.excitation_for(seed),
                                 progress=progress)
    S = get_system(system)
    fit = s.identify(s.add_noise(run.x, seed), run.u, run.dt, S.states, S.inputs)
    return fit, run


# --------------------------------------------------------------------------- comparison
def paper_label(feature, state_names, input_names):
    """The paper's row label of a feature: ``x1..x7``, ``u1..u6``, ``x3x5/x7``, or None.

    Only the features Table 1 prints have a label (linear terms and the rational term).
    """
    states, inputs = list(state_names), list(input_names)
    if feature in states:
        return f"x{states.index(feature) + 1}"
    if feature in inputs:
        return f"u{inputs.index(feature) + 1}"
    num, _, den = feature.partition("/")
    parts = num.split("*")
    if den and len(parts) == 2 and all(p in states for p in parts) and den in states:
        idx = sorted(states.index(p) + 1 for p in parts)
        return f"x{idx[0]}x{idx[1]}/x{states.index(den) + 1}"
    return None


def compare_models(identified: FeatureModel, reference: FeatureModel, rtol=0.02):
    """Entry-by-entry comparison of an identified Xi with a reference Xi.

    Parameters
    ----------
    identified, reference : FeatureModel
        Matched by feature name and state name.
    rtol : float
        Relative tolerance for a "match".

    Returns
    -------
    pandas.DataFrame
        One row per nonzero entry of either model: feature, state, identified,
        reference, rel_error, status ("match", "off" (kept but outside rtol),
        "missing" (in the reference only), "spurious" (in the identified model only)).
    """
    import pandas as pd

    rows = []
    names = list(dict.fromkeys(list(reference.features.names) + list(identified.features.names)))
    for f in names:
        for s in reference.state_names:
            ref = reference.coefficient(f, s)
            idv = identified.coefficient(f, s) if s in identified.state_names else 0.0
            if ref == 0 and idv == 0:
                continue
            if ref == 0:
                status, rel = "spurious", np.inf
            elif idv == 0:
                status, rel = "missing", 1.0
            else:
                rel = abs(idv - ref) / abs(ref)
                status = "match" if rel <= rtol else "off"
            rows.append(dict(feature=f, state=s, identified=idv, reference=ref,
                             rel_error=rel, status=status))
    return pd.DataFrame(rows, columns=["feature", "state", "identified", "reference",
                                       "rel_error", "status"])


def compare_summary(identified: FeatureModel, reference: FeatureModel, rtol=0.02):
    """Counts of :func:`compare_models`: how close an identified Xi is to a reference.

    Returns
    -------
    dict
        ``match``, ``off``, ``missing``, ``spurious`` (entry counts by status) and
        ``max_rel_error`` (largest relative error of an entry kept in both; NaN if none).
    """
    c = compare_models(identified, reference, rtol=rtol)
    kept = c[c.status.isin(["match", "off"])]
    out = {k: int((c.status == k).sum()) for k in ("match", "off", "missing", "spurious")}
    out["max_rel_error"] = float(kept.rel_error.max()) if len(kept) else np.nan
    return out


def gamma_sweep(x, u, dt, state_names, input_names, gammas, reference=None, progress=True,
                **kwargs):
    """Support size and coefficient error of :func:`identify` over several gammas.

    Parameters
    ----------
    x, u, dt, state_names, input_names, **kwargs
        As for :func:`identify`.
    gammas : sequence of float
        Values of gamma, each > 0.
    reference : FeatureModel, optional
        The true model; adds the counts of matching, missing and spurious entries and
        the largest relative error of the kept true entries.
    progress : bool
        Show a tqdm bar.

    Returns
    -------
    pandas.DataFrame, dict
        One row per gamma; and the IdentifiedModel of each gamma.
    """
    import pandas as pd
    from tqdm import tqdm

    gammas = [check(f"gammas[{i}]", g, low=0, low_open=True) for i, g in enumerate(gammas)]
    rows, fits = [], {}
    for g in tqdm(gammas, desc="gamma sweep", disable=not progress):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            fit = identify(x, u, dt, state_names, input_names, gamma=g, **kwargs)
        fits[g] = fit
        row = dict(gamma=g, support=int(fit.support.sum()))
        if reference is not None:
            c = compare_summary(fit.model, reference)
            c["max_rel_error_kept"] = c.pop("max_rel_error")
            row.update(c)
        rows.append(row)
    return pd.DataFrame(rows), fits


# --------------------------------------------------------------------------- paper view
def label_feature(label, state_names, input_names):
    """Inverse of :func:`paper_label`: ``"x3x5/x7"`` -> ``"Iod*Vod/Vdc"``, ``"u6"`` -> ``"Ipv"``."""
    states, inputs = list(state_names), list(input_names)
    num, _, den = label.partition("/")
    if den:
        i, j = (int(v) for v in num.lstrip("x").split("x"))
        return f"{states[i - 1]}*{states[j - 1]}/{states[int(den.lstrip('x')) - 1]}"
    kind, k = label[0], int(label[1:])
    return states[k - 1] if kind == "x" else inputs[k - 1]


def paper_entries(ledger, table):
    """The ledger's entries of ``table`` ("table1" or "table2") as (id, row, col, claim)."""
    out = []
    for c in ledger:
        parts = c["id"].split(".")
        if parts[0] == table and len(parts) == 3:
            out.append((c["id"], parts[1], parts[2], c))
    return out


def compare_with_paper(fit, ledger, table):
    """Every printed entry of the paper's Table 1 or 2 against an identification.

    Parameters
    ----------
    fit : IdentifiedModel
        The identification at the table's gamma.
    ledger : list of dict
        The claims ledger (:func:`pvdse_helpers.claims.load_ledger`).
    table : {"table1", "table2"}

    Returns
    -------
    pandas.DataFrame
        One row per ledger entry: id, feature, state, paper value, paper kept,
        this book's least-squares value (before the threshold), this book's final
        value, this book kept, and ``agree``: a kept entry within its tolerance, or a
        removed entry removed here too.
    """
    import pandas as pd

    states, inputs = fit.model.state_names, fit.model.input_names
    names = list(fit.features.names)
    rows = []
    for cid, row, col, c in paper_entries(ledger, table):
        feat = label_feature(row, states, inputs)
        state = states[int(col.lstrip("dx")) - 1]
        h = states.index(state)
        pre = float(fit.xi_lstsq[names.index(feat), h]) if feat in names else 0.0
        final = fit.model.coefficient(feat, state)
        kept = final != 0
        if c.get("kept", True):
            tol = c["compare"].get("tol", 0.02)
            agree = kept and abs(final - c["paper_value"]) <= tol * abs(c["paper_value"])
        else:
            agree = not kept
        rows.append(dict(id=cid, feature=feat, state=state, paper=c["paper_value"],
                         paper_kept=bool(c.get("kept", True)), lstsq=pre, value=final,
                         kept=kept, agree=bool(agree)))
    return pd.DataFrame(rows)


def paper_summary(fit, ledger, table, reference=None):
    """Counts of agreement between an identification and the paper's Table 1 or 2.

    Parameters
    ----------
    fit : IdentifiedModel
        The identification at the table's gamma.
    ledger : list of dict
    table : {"table1", "table2"}
    reference : FeatureModel, optional
        The exact plant; terms kept here that neither the paper prints nor the plant
        has are counted as ``spurious``. Without it, every kept term the paper does not
        print counts as spurious.

    Returns
    -------
    dict
        ``kept_match`` (printed kept entries within their tolerance), ``kept_off``
        (kept here too but outside the tolerance), ``missing`` (kept by the paper,
        removed here), ``grey_removed`` (grey entries removed here too), ``grey_kept``
        (grey entries kept here), ``spurious`` (terms kept here where the paper prints
        0 and the plant has none), ``agree`` and ``entries`` (printed entries in
        agreement, and in all).
    """
    c = compare_with_paper(fit, ledger, table)
    kept, grey = c[c.paper_kept], c[~c.paper_kept]
    printed = {(r.feature, r.state) for r in c.itertuples()}
    states = fit.model.state_names
    names = fit.features.names
    spurious = 0
    for i, j in zip(*np.nonzero(fit.model.xi)):
        key = (names[i], states[j])
        if key in printed:
            continue
        if reference is None or reference.coefficient(*key) == 0:
            spurious += 1
    return dict(kept_match=int(kept.agree.sum()), kept_off=int((kept.kept & ~kept.agree).sum()),
                missing=int((~kept.kept).sum()), grey_removed=int(grey.agree.sum()),
                grey_kept=int((~grey.agree).sum()), spurious=spurious,
                agree=int(c.agree.sum()), entries=len(c))


def paper_noise_sweep(x, u, dt, state_names, input_names, unit_noise, noise_levels, ledger,
                      tables=(("table1", 8.0), ("table2", 15.0)), reference=None,
                      progress=True, **kwargs):
    """How the agreement with Tables 1 and 2 depends on the identification noise level.

    The same noise draw is scaled to each level, so the levels differ only in size.

    Parameters
    ----------
    x : ndarray, shape (m, n)
        Noise-free states [A, V].
    u : ndarray, shape (m, d)
        Inputs.
    dt : float
        Sample time [s].
    state_names, input_names : sequence of str
    unit_noise : ndarray, shape (m, n)
        Standard normal draw; level ``s`` adds ``s * unit_noise`` [A or V].
    noise_levels : sequence of float
        Standard deviations [A or V], each >= 0.
    ledger : list of dict
    tables : sequence of (table, gamma)
        Which tables, each at its gamma.
    reference : FeatureModel, optional
        Passed to :func:`paper_summary`.
    progress : bool
        Show a tqdm bar.
    **kwargs
        Passed to :func:`identify` (library, method, smoothing, ...).

    Returns
    -------
    summary : pandas.DataFrame
        One row per (noise level, table) with the counts of :func:`paper_summary`.
    agree : pandas.DataFrame of bool
        Rows: claim ids of every printed entry; columns: noise levels; True where the
        entry agrees with the paper at that level.
    """
    import pandas as pd
    from tqdm import tqdm

    x = np.asarray(x, dtype=float)
    unit_noise = np.asarray(unit_noise, dtype=float)
    if unit_noise.shape != x.shape:
        raise ParameterError(f"parameter 'unit_noise' must have the shape of x {x.shape}, "
                             f"got {unit_noise.shape}")
    levels = [check(f"noise_levels[{i}]", v, low=0) for i, v in enumerate(noise_levels)]
    rows, agree = [], {}
    for sd in tqdm(levels, desc="noise sweep", disable=not progress):
        col = {}
        for table, gamma in tables:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                fit = identify(x + sd * unit_noise, u, dt, state_names, input_names,
                               gamma=gamma, **kwargs)
            rows.append(dict(noise_std=sd, table=table, gamma=gamma,
                             **paper_summary(fit, ledger, table, reference)))
            c = compare_with_paper(fit, ledger, table)
            col.update(zip(c.id, c.agree))
        agree[sd] = pd.Series(col)
    return pd.DataFrame(rows), pd.DataFrame(agree)


def paper_layout(fit, ledger=None, table=None, digits=5, with_paper=False):
    """Xi in the paper's layout: rows x1..x7, u1..u6, x3x5/x7 (and x4x6/x7), cols dx1..dx7.

    A kept entry shows its value; an entry removed by the threshold shows its
    least-squares value and an arrow, ``(2.31) -> 0``, like the paper's grey cells (only
    where the paper prints an entry or the physical model has one, when ``ledger`` is
    given; elsewhere where ``|lstsq| >= max/(10 gamma)``). Features outside the
    paper's rows that the identification keeps are listed in extra rows.

    Parameters
    ----------
    fit : IdentifiedModel
    ledger : list of dict, optional
        The claims ledger; with ``table``, marks the paper's printed entries.
    table : {"table1", "table2"}, optional
    digits : int
        Significant digits of the values.
    with_paper : bool
        Put the paper's entry beside each value, ``value [paper]`` (``[0]`` where the
        paper prints 0, ``[–]`` in the row of ``Ioq*Voq/Vdc``, a plant term the paper's
        table has no row for), and end every cell that disagrees with the paper with
        ``✗`` (a kept entry outside its tolerance or removed here, a grey entry kept
        here, a term kept where the paper prints 0). Needs ``ledger`` and ``table``.

    Returns
    -------
    pandas.DataFrame of str
    """
    import pandas as pd

    states, inputs = fit.model.state_names, fit.model.input_names
    names = list(fit.features.names)
    gamma = fit.settings["gamma"]
    printed = set()
    paper = {}
    if ledger is not None and table is not None:
        for _, r, c, claim in paper_entries(ledger, table):
            key = (label_feature(r, states, inputs), states[int(c.lstrip('dx')) - 1])
            printed.add(key)
            paper[key] = claim
    elif with_paper:
        raise ParameterError("paper_layout: with_paper=True needs the ledger and the table")
    rat = [f"{a}*{b}/{c}" for a, b, c in RATIONAL_TERMS if all(v in states for v in (a, b, c))]
    rows = list(states) + list(inputs) + rat
    extra = [f for f in names if f not in rows and fit.model.support[names.index(f)].any()]
    paper_rows = {f for f, _ in printed}
    mu = np.max(np.abs(fit.xi_lstsq), axis=0)
    cells = []
    for f in rows + extra:
        line = []
        for h, s in enumerate(states):
            if f not in names:
                line.append("")
                continue
            i = names.index(f)
            v, pre = fit.model.xi[i, h], fit.xi_lstsq[i, h]
            if v != 0:
                cell = f"{v:.{digits}g}"
            elif (f, s) in printed or (not printed and abs(pre) >= mu[h] / (10 * gamma)):
                cell = f"({pre:.{digits - 1}g}) → 0"
            else:
                cell = "0"
            if with_paper:
                claim = paper.get((f, s))
                if claim is None and f in rat and f not in paper_rows:
                    cell += " [–]"          # a plant term the paper's table has no row for
                elif claim is None:
                    cell += " [0]" + (" ✗" if v != 0 else "")
                else:
                    pv = claim["paper_value"]
                    if claim.get("kept", True):
                        tol = claim["compare"].get("tol", 0.02)
                        ok = v != 0 and abs(v - pv) <= tol * abs(pv)
                        cell += f" [{pv:g}]"
                    else:
                        ok = v == 0
                        cell += f" [({pv:g}) → 0]"
                    cell += "" if ok else " ✗"
            line.append(cell)
        cells.append(line)
    index = [(paper_label(f, states, inputs) or "") + f"  {f}" for f in rows + extra]
    return pd.DataFrame(cells, index=index, columns=[f"dx{h + 1}" for h in range(len(states))])


def conditioning_table(x, u, dt, state_names, input_names, libraries, progress=True, **kwargs):
    """cond(Theta) of each library, raw and conditioned, on the same data.

    Returns
    -------
    pandas.DataFrame
        library, features, cond of the raw library matrix, cond with unit-norm columns,
        cond of the centred and scaled library matrix.
    """
    import pandas as pd
    from tqdm import tqdm

    rows = []
    for lib in tqdm(list(libraries), desc="conditioning", disable=not progress):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            raw = identify(x, u, dt, state_names, input_names, library=lib, **kwargs)
            cen = identify(x, u, dt, state_names, input_names, library=lib,
                           conditioned=True, **kwargs)
        theta = raw.features.evaluate(raw.x, raw.u)
        rows.append(dict(library=lib, features=len(raw.features), cond_raw=raw.cond,
                         cond_unit_columns=condition_number(theta, scaled=True),
                         cond_centred=cen.cond))
    return pd.DataFrame(rows)


def ledger_layout(ledger, table, state_names, input_names):
    """The paper's own Table 1 or 2 in the layout of :func:`paper_layout` (from the ledger).

    Kept entries show the printed value, removed (grey) entries ``(value) → 0``, all
    others ``0``.
    """
    import pandas as pd

    states, inputs = tuple(state_names), tuple(input_names)
    rat = [f"{a}*{b}/{c}" for a, b, c in RATIONAL_TERMS if all(v in states for v in (a, b, c))]
    rows = list(states) + list(inputs) + rat
    cells = {f: ["0"] * len(states) for f in rows}
    for _, r, c, claim in paper_entries(ledger, table):
        f = label_feature(r, states, inputs)
        h = int(c.lstrip("dx")) - 1
        v = claim["paper_value"]
        cells[f][h] = f"{v:g}" if claim.get("kept", True) else f"({v:g}) → 0"
    index = [(paper_label(f, states, inputs) or "") + f"  {f}" for f in rows]
    return pd.DataFrame([cells[f] for f in rows], index=index,
                        columns=[f"dx{h + 1}" for h in range(len(states))])
