"""The closed loop from Python: its derivative and inputs at a point, its Jacobians (the
compiled code differentiated by the complex step), its steady state, eigenvalues and
stability margins."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import root

from ..knobs.catalogue import SYSTEM_NAMES
from . import get_system, single_stage, two_stage
from .closed_loop import closed_loop_inputs, closed_loop_rhs
from .controllers import (CONTROLLER_STATES, Controller, OperatingPoint, _grid_current, _system_id,
                          no_excitation, pack_params)
from .parameters import PVParams


def _dims(sid):
    n = 7 if sid == 0 else 8
    return n, n + (4 if sid == 0 else 5), 6 if sid == 0 else 7


def _packed(system, params, operating_point, controller):
    sid = _system_id(system)
    name = "single_stage" if sid == 0 else "two_stage"
    params = PVParams() if params is None else params
    op = OperatingPoint.default(name) if operating_point is None else operating_point
    ctrl = Controller.default(name) if controller is None else controller
    return sid, name, params, op, ctrl, pack_params(params), op.packed(), ctrl.packed()


def closed_loop_f(system, z, t=0.0, params=None, operating_point=None, controller=None,
                  excitation_arrays=None):
    """``dz/dt`` of the closed loop at one point (complex ``z`` allowed, for the complex step).

    Parameters
    ----------
    system : str
        ``"single_stage"`` or ``"two_stage"``.
    z : array_like, shape (n + n_c,)
        Plant states [SI] followed by the controller integrator states.
    t : float
        Time [s] (only the excitation depends on it).
    """
    sid, _, _, _, _, p, r, g = _packed(system, params, operating_point, controller)
    tones, steps, shape = no_excitation() if excitation_arrays is None else excitation_arrays
    z = np.asarray(z)
    dtype = np.result_type(z.dtype, float)
    out = np.zeros(z.shape[-1], dtype=dtype)
    u = np.zeros(_dims(sid)[2], dtype=dtype)
    # numba compiles a complex version on first use (for the complex-step Jacobian)
    closed_loop_rhs(sid, np.ascontiguousarray(z, dtype=dtype), float(t), p, r, g,
                    tones, steps, shape, u, out)
    return out


def closed_loop_u(system, z, t=0.0, params=None, operating_point=None, controller=None,
                  excitation_arrays=None):
    """The plant inputs the controllers apply at ``(z, t)`` (real ``z``)."""
    sid, _, _, _, _, p, r, g = _packed(system, params, operating_point, controller)
    tones, steps, shape = no_excitation() if excitation_arrays is None else excitation_arrays
    u = np.zeros(_dims(sid)[2])
    closed_loop_inputs(sid, np.ascontiguousarray(z, dtype=float), float(t), p, r, g,
                       tones, steps, shape, u)
    return u


def closed_loop_jacobian(system, z, params=None, operating_point=None, controller=None):
    """Jacobian ``d(dz/dt)/dz`` of the closed loop (no excitation), by the complex step.

    The complex step ``Im f(z + i h e_j) / h`` has no subtractive cancellation, so it
    is exact to rounding for any small ``h``; it applies because the closed loop is
    analytic (no ``abs``, no saturation). Checked against central differences in the tests.
    """
    z = np.asarray(z, dtype=float)
    m = z.size
    J = np.empty((m, m))
    h = 1e-30
    for j in range(m):
        zc = z.astype(complex)
        zc[j] += 1j * h
        J[:, j] = closed_loop_f(system, zc, 0.0, params, operating_point, controller).imag / h
    return J


def plant_jacobian(system, x, u, params=None):
    """Analytic ``(df/dx, df/du)`` of the plant at ``(x, u)`` (see the system modules)."""
    sid = _system_id(system)
    params = PVParams() if params is None else params
    mod = single_stage if sid == 0 else two_stage
    return mod.jacobian(x, u, params)


@dataclass(frozen=True)
class SteadyState:
    """The closed-loop equilibrium.

    Attributes
    ----------
    system : str
    z : ndarray
        Plant states followed by controller integrator states.
    x : ndarray
        Plant states [A, V].
    u : ndarray
        Plant inputs applied there [V, rad/s, A, 1].
    state_names, input_names, controller_states : tuple of str
    residual : float
        max |dz/dt| at ``z`` (should be ~1e-9 or less).
    """

    system: str
    z: np.ndarray
    x: np.ndarray
    u: np.ndarray
    state_names: tuple
    input_names: tuple
    controller_states: tuple
    residual: float

    def as_dict(self):
        return {**dict(zip(self.state_names, self.x)), **dict(zip(self.input_names, self.u))}


def _initial_guess(sid, p: PVParams, op: OperatingPoint, ctrl: Controller):
    """Equilibrium with ``Ioq = Ioq_ref = 0`` from the power balance (exact for
    ``Vgq = 0``, ``Ioq_ref = 0``; otherwise a starting point for the solver)."""
    P = op.power("single_stage" if sid == 0 else "two_stage")
    Iod = _grid_current(p, op, P)
    Ioq = op.Ioq_ref
    Vod = op.Vgd + p.Rg * Iod - p.w0 * p.Lg * Ioq
    Voq = op.Vgq + p.Rg * Ioq + p.w0 * p.Lg * Iod
    I1d = Iod - p.Cf * p.w0 * Voq
    I1q = Ioq + p.Cf * p.w0 * Vod
    Vcd = Vod + p.Rc * I1d - p.w0 * p.Lc * I1q
    Vcq = Voq + p.Rc * I1q + p.w0 * p.Lc * I1d
    # the integrators hold what the PI outputs must add to the decoupling terms
    wL = ctrl.current.w0_hat * ctrl.current.L_hat
    x = [I1d, I1q, Iod, Ioq, Vod, Voq, op.Vdc_ref]
    c = [I1d, Vcd + wL * I1q, Vcq - wL * I1d]
    if sid == 1:
        x.append(op.Ipv)
        c.append(1 - op.Vpv / op.Vdc_ref)
    c.append(I1q)
    return np.array(x + c, dtype=float)


def steady_state(system, params=None, operating_point=None, controller=None,
                 tol=1e-9) -> SteadyState:
    """The closed-loop equilibrium, by ``scipy.optimize.root`` with the exact Jacobian.

    Raises
    ------
    RuntimeError
        If the solver does not converge to ``max |dz/dt| < 1e-6``.
    """
    sid, name, params, op, ctrl, *_ = _packed(system, params, operating_point, controller)
    z0 = _initial_guess(sid, params, op, ctrl)
    n = _dims(sid)[0]
    sol = root(lambda z: closed_loop_f(name, z, 0.0, params, op, ctrl), z0,
               jac=lambda z: closed_loop_jacobian(name, z, params, op, ctrl),
               method="hybr", tol=tol)
    z = sol.x
    res = float(np.max(np.abs(closed_loop_f(name, z, 0.0, params, op, ctrl))))
    if not np.isfinite(res) or res > 1e-6:
        raise RuntimeError(f"steady state of {name} not found (max |dz/dt| = {res:.3g}); "
                           f"solver: {sol.message}")
    sys_ = get_system(name)
    return SteadyState(name, z, z[:n].copy(), closed_loop_u(name, z, 0.0, params, op, ctrl),
                       sys_.states, sys_.inputs, CONTROLLER_STATES[name], res)


def open_loop_eigenvalues(system, params=None, operating_point=None, controller=None,
                          ss: SteadyState | None = None) -> np.ndarray:
    """Eigenvalues [1/s] of the plant at the operating point with its inputs held fixed."""
    ss = steady_state(system, params, operating_point, controller) if ss is None else ss
    A, _ = plant_jacobian(system, ss.x, ss.u, params)
    return np.linalg.eigvals(A)


def closed_loop_eigenvalues(system, params=None, operating_point=None, controller=None,
                            ss: SteadyState | None = None) -> np.ndarray:
    """Eigenvalues [1/s] of plant plus controllers at the operating point."""
    ss = steady_state(system, params, operating_point, controller) if ss is None else ss
    return np.linalg.eigvals(closed_loop_jacobian(system, ss.z, params, operating_point,
                                                  controller))


def stability_margins(controller=None, systems=SYSTEM_NAMES,
                      grid_factors=(1.0, 0.8), params=None):
    """Worst closed-loop stability figures of a controller over systems and grid voltages.

    Parameters
    ----------
    controller : Controller, optional
    systems : sequence of str
    grid_factors : sequence of float
        Grid voltages as fractions of the default operating point's ``Vgd`` (0.8: the
        paper's sag).
    params : PVParams, optional

    Returns
    -------
    dict
        ``max_real`` (largest real part [1/s]; negative means stable), ``min_damping``
        (smallest ``-Re/|lambda|``), and ``slowest`` (the eigenvalue with the largest
        real part).
    """
    worst_re, worst_z, slowest = -np.inf, np.inf, None
    for name in systems:
        for f in grid_factors:
            op = OperatingPoint.default(name)
            op = op.with_(Vgd=f * op.Vgd, Vgq=f * op.Vgq)
            try:
                ev = closed_loop_eigenvalues(name, params, op, controller)
            except RuntimeError:
                return {"max_real": np.inf, "min_damping": -np.inf, "slowest": None}
            if ev.real.max() > worst_re:
                worst_re, slowest = ev.real.max(), ev[np.argmax(ev.real)]
            worst_z = min(worst_z, float(np.min(-ev.real / np.abs(ev))))
    return {"max_real": float(worst_re), "min_damping": worst_z, "slowest": slowest}


def dc_link_eigenvalue(params=None, operating_point=None) -> float:
    """The analytic open-loop DC-link eigenvalue ``+Ipv/(Cdc Vdc)`` [1/s] (single-stage).

    With the ac inputs held, ``dVdc/dt = -P/(Cdc Vdc) + Ipv/Cdc`` with ``P`` fixed by the
    ac side, so ``d(dVdc/dt)/dVdc = P/(Cdc Vdc^2) = Ipv/(Cdc Vdc)`` at equilibrium.
    """
    params = PVParams() if params is None else params
    op = OperatingPoint() if operating_point is None else operating_point
    return op.Ipv / (params.Cdc * op.Vdc_ref)
