"""Algorithm 1 of the paper as a pysindy optimizer.

:class:`Algorithm1` (a ``pysindy.optimizers.BaseOptimizer`` subclass overriding
``_reduce``): least squares, then in every equation zero each coefficient with
``|xi| < max|xi| / gamma`` (:func:`threshold_relative`). ``method="single"`` is the
algorithm as printed (one pass, no re-fit); ``method="stls"`` re-fits on the support and
repeats until the support stops changing (sequentially thresholded least squares with
the paper's relative threshold).

Examples
--------
>>> threshold_relative([[-133.58, 377.0, 2.31, -38.17]], gamma=8).tolist()
[[-133.58, 377.0, 0.0, 0.0]]
>>> threshold_relative([[-133.58, -377.0, 38.17]], gamma=8, absolute=False).tolist()
[[-133.58, -377.0, 38.17]]
"""
from __future__ import annotations

import hashlib
import warnings
from collections import OrderedDict

import numpy as np
import pysindy as ps
from sklearn.exceptions import ConvergenceWarning

from ..knobs import catalogue as C
from ..validation import check


def threshold_relative(coef, gamma, absolute=True):
    """Algorithm 1's threshold on a coefficient matrix whose rows are equations.

    In every row ``j``, zero each entry with ``|coef[j, i]| < max_i |coef[j, i]| / gamma``
    (strict, as printed; the dominant element is the largest absolute value). An
    all-zero row stays all zero.

    Parameters
    ----------
    coef : ndarray, shape (n_equations, n_features)
    gamma : float
        Sparsity tuning factor, > 0.
    absolute : bool
        ``True`` (the default, the rule that gives Tables 1 and 2): the dominant element
        is the largest absolute value. ``False``: the largest signed value,
        ``max(Xi(:, j))`` as Algorithm 1 prints it (chapter 02 shows that the printed
        form contradicts the paper's tables).

    Returns
    -------
    ndarray
        A thresholded float copy.
    """
    coef = np.array(coef, dtype=float, copy=True)
    mu = (np.max(np.abs(coef) if absolute else coef, axis=1, keepdims=True) if coef.size
          else np.zeros((len(coef), 1)))
    coef[np.abs(coef) < mu / gamma] = 0.0
    return coef


def refit_on_support(raw, y, support):
    """Least squares of every equation on its kept columns: ``(n_equations, L)``.

    ``raw`` (N, L) are the library's columns, ``y`` (N, n_equations) the derivatives,
    ``support`` (n_equations, L) boolean; entries off the support are 0.
    """
    out = np.zeros(support.shape)
    for j in range(len(support)):
        s = np.flatnonzero(support[j])
        if len(s):
            A = raw[:, s]
            # unit-norm columns: a diagonal scaling, exact to undo, that keeps the small
            # support problems well conditioned
            nrm = np.linalg.norm(A, axis=0)
            nrm[nrm == 0] = 1.0
            out[j, s] = np.linalg.lstsq(A / nrm, y[:, j], rcond=None)[0] / nrm
    return out


#: least-squares solutions of the latest fits, by a digest of their data (library matrix
#: and derivatives): a study that thresholds one record's least squares at several gammas
#: and by both methods (chapter 02 fits the paper's 470-feature library 24 times, four times
#: per record and library) solves each least squares once, about 0.2 s of a 0.5 s fit.
#: The same data give the same solution bit for bit, so nothing else changes.
_LSTSQ: "OrderedDict[bytes, np.ndarray]" = OrderedDict()
_LSTSQ_SIZE = 8


def _data_digest(*arrays) -> bytes:
    h = hashlib.blake2b(digest_size=20)
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a, dtype=float))
        h.update(repr(a.shape).encode())
        h.update(memoryview(a).cast("B"))
    return h.digest()


class Algorithm1(ps.optimizers.BaseOptimizer):
    """The paper's Algorithm 1 (feature selection sparse regression) for ``ps.SINDy``.

    Least squares ``Xi = Theta \\ Xdot``, then in every equation zero each coefficient
    smaller in magnitude than the equation's largest magnitude divided by ``gamma``.

    Parameters
    ----------
    gamma : float
        Sparsity tuning factor, in the range of the knob ``gamma``
        (:data:`pvdse_helpers.knobs.catalogue.GAMMA`; the paper uses 8 and 15).
    method : {"single", "stls"}
        The knob ``method`` (:data:`pvdse_helpers.knobs.catalogue.METHOD`). ``"single"``:
        one threshold pass on the least-squares coefficients, no re-fit (Algorithm 1 as
        printed). ``"stls"``: re-fit by least squares on the support and threshold again,
        until the support stops changing or ``max_iter`` passes.
    coef_map : ndarray, shape (L, L), optional
        ``xi_physical = coef_map @ xi_fit`` when the library columns are not the
        physical features (centred library); the threshold then acts on physical
        coefficients and ``coef_`` is mapped back to the fit basis so that pysindy's
        ``predict`` stays consistent.
    max_iter : int
        Bound on the threshold passes of ``"stls"`` (the first pass included); a support
        still changing at the last pass is a :class:`sklearn.exceptions.ConvergenceWarning`.
    normalize_columns : bool
        pysindy's meaning: fit on unit-norm library columns and scale the coefficients
        back; the threshold then compares the coefficients of the unit-norm columns
        (not the paper's rule, which compares physical coefficients; default False).
    copy_X : bool
        Copy the library matrix before fitting (pysindy's meaning).
    initial_guess : ndarray, shape (n_equations, L), optional
        Coefficients to threshold instead of the least-squares fit (pysindy's meaning:
        the optimizer starts from them).
    verbose : bool
        Print the support size of every pass.
    unbias : bool
        pysindy's final least-squares re-fit on the support (default False: the single
        pass keeps the least-squares values, as printed; ``"stls"`` ends on a re-fit).

    Attributes
    ----------
    coef_ : ndarray, shape (n_equations, L)
        Coefficients in the fit basis (rows are equations, as in pysindy).
    coef_physical_ : ndarray, shape (n_equations, L)
        The same in the physical basis.
    coef_lstsq_physical_ : ndarray, shape (n_equations, L)
        The least-squares coefficients before any threshold (physical basis): the
        values Table 1 prints in grey for removed terms.
    coef_lstsq_ : ndarray, shape (n_equations, L)
        The same in the fit basis.
    n_passes_ : int
        Threshold passes done.
    """

    def __init__(self, gamma=8.0, method="single", coef_map=None, max_iter=20, normalize_columns=False,
                 copy_X=True, initial_guess=None, verbose=False, unbias=False):
        super().__init__(max_iter=max_iter, normalize_columns=normalize_columns,
                         initial_guess=initial_guess, copy_X=copy_X, unbias=unbias)
        self.gamma = gamma
        self.method = method
        self.coef_map = coef_map
        self.verbose = verbose

    def fit(self, x_, y, sample_weight=None, **reduce_kws):
        """pysindy's fit, with the least squares of data fitted before taken from
        :data:`_LSTSQ` (as pysindy's ``initial_guess``) instead of solved again."""
        if self.initial_guess is not None or sample_weight is not None or self.normalize_columns:
            return super().fit(x_, y, sample_weight=sample_weight, **reduce_kws)
        key = _data_digest(x_, y)
        self.initial_guess = _LSTSQ.get(key)
        try:
            super().fit(x_, y, **reduce_kws)
        finally:
            self.initial_guess = None
        _LSTSQ[key] = self.coef_lstsq_
        _LSTSQ.move_to_end(key)
        while len(_LSTSQ) > _LSTSQ_SIZE:
            _LSTSQ.popitem(last=False)
        return self

    def _reduce(self, x, y):
        C.GAMMA.require(self.gamma)
        C.METHOD.require(self.method)
        check("max_iter", self.max_iter, low=1, integer=True)
        M = self.coef_map
        fit = np.asarray(self.coef_, dtype=float)                # (n_eq, L) least squares
        self.coef_lstsq_ = fit.copy()                            # the fit basis, for _LSTSQ
        phys = fit if M is None else fit @ M.T
        self.coef_lstsq_physical_ = phys.copy()
        support = threshold_relative(phys, self.gamma) != 0
        phys = np.where(support, phys, 0.0)
        self.n_passes_ = 1
        if self.verbose:
            print(f"Algorithm1 pass 1: {int(support.sum())} terms kept")
        if self.method == "stls":
            raw = x if M is None else x @ np.linalg.inv(M)     # physical columns
            converged = False
            for _ in range(self.max_iter - 1):
                new = refit_on_support(raw, y, support)
                new_support = threshold_relative(new, self.gamma) != 0
                phys = np.where(new_support, new, 0.0)
                self.n_passes_ += 1
                self.history_.append(phys if M is None else phys @ np.linalg.inv(M).T)
                if self.verbose:
                    print(f"Algorithm1 pass {self.n_passes_}: {int(new_support.sum())} terms kept")
                if np.array_equal(new_support, support):
                    converged = True
                    break
                support = new_support
            if not converged:
                warnings.warn(f"Algorithm1 (stls) stopped at max_iter = {self.max_iter} passes with "
                              "its support still changing (at max_iter = 1 no re-fit is done); "
                              "raise max_iter", ConvergenceWarning, stacklevel=2)
        self.coef_physical_ = phys
        self.coef_ = phys if M is None else phys @ np.linalg.inv(M).T
