"""The feature libraries of the identification, built from pysindy's own libraries.

:func:`build_library` returns a pysindy ``GeneralizedLibrary`` made of pysindy's
``PolynomialLibrary``, ``FourierLibrary`` and a ``CustomLibrary`` for the rational
DC-link terms ``Iod*Vod/Vdc`` and ``Ioq*Voq/Vdc``, together with the
:class:`~pvdse_helpers.features.FeatureSet` that describes the same columns in the
integer encoding the filters evaluate. The correspondence is checked numerically every
time a library is built.

Conditioning. The states ride on large offsets (Vdc near 1500 V, Vod near 325 V), so
monomials of raw variables are nearly collinear and the paper's full library is
numerically singular. ``conditioned=True`` builds the polynomial part of the library
from centred and scaled variables ``(z - mean) / std`` and maps the fitted coefficients
back to raw monomials exactly (binomial expansion), so that the threshold of
Algorithm 1 acts, as in the paper, on coefficients in physical units. The rational and
trigonometric features are kept in raw variables (their centred forms have no finite
expansion into the raw ones).
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import product
from math import comb

import numpy as np
import pysindy as ps

from ..features import TRIG_COS, TRIG_NONE, TRIG_SIN, FeatureSet
from ..validation import ParameterError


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
    rational_terms : tuple of (str, str, str), optional
        The rational terms ``a*b/c`` when ``rational`` (default
        :data:`RATIONAL_TERMS`, both axes' DC-link power terms); e.g.
        ``(("Iod", "Vod", "Vdc"),)`` for Table 1's d-axis term alone.
    """

    degree: int = 1
    rational: bool = True
    trig: bool = False
    products_with: tuple = ()
    product_states: tuple = ()
    bilinear_only: tuple = ()
    rational_terms: tuple | None = None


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

    def fit_matrix(self, x, u, uaug=None):
        """The library matrix the optimizer fits, ``(N, L)``: the fitted pysindy library
        on ``[x, augment(x, u)]`` (the centred columns when conditioned; ``uaug`` when the
        augmented input is at hand)."""
        uaug = self.augment(x, u) if uaug is None else uaug
        return np.asarray(self.pysindy.transform(np.concatenate([np.asarray(x, float), uaug], axis=1)),
                          dtype=float)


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
        for a, b, c in (RATIONAL_TERMS if spec.rational_terms is None else spec.rational_terms):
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
    # The order depends on the library's construction only (the probe data are fixed),
    # not on the data: it is read off once per process for each construction, and the
    # centring map (which depends on the data) is made for every call. A study fits the
    # same library many times (chapter 02's 24 full-library fits, chapter 05's sweep).
    key = (spec, states, inputs, tuple(const), bool(conditioned))
    if key not in _ORDERS:
        _ORDERS[key] = _match_columns(lib, nz, conditioned, centred)[0]
    order = _ORDERS[key]
    coef_map = _expansion_map(candidate, centre, scale, varying, centred) if conditioned else None
    features = FeatureSet(states, inputs, candidate.powers[order], candidate.trig[order],
                          candidate.trig_var[order])
    if coef_map is not None:
        coef_map = coef_map[np.ix_(order, order)]
    return Library(glib, features, coef_map, centre, scale, varying, spec)


_ORDERS = {}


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
