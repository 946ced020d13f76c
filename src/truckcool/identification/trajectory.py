"""Simulated trajectories of the circuit and their exact parameter sensitivities.

The identification simulates with the model every other part of truckcool uses: the CasADi
right-hand side ``model().f`` and its Jacobian ``model().jac_x``, stepped with the 4th-order
Rosenbrock scheme of :func:`truckcool.thermal.integrator.substeps_expr`, the estimated
parameters entering as a *symbolic* vector. One sample interval is one step function

    (x_k, S_k, u_k, theta) -> (x_{k+1}, S_{k+1}),   S_{k+1} = dF/dx S_k + dF/dtheta,

the forward sensitivity recursion of the discrete map (so the Jacobian of the residuals is the
exact derivative of what is simulated, not a finite difference). It is C-compiled through
:func:`truckcool.codegen.compiled` and rolled over the record with ``mapaccum`` in cached
chunks, like :class:`truckcool.thermal.Plant`, evaluated straight into the caller's arrays
(:class:`truckcool.buffered.BufferedFunction`).

``theta`` is normalised: physical value = ``theta * scale`` (scale = the Table 4 initial
values), so all unknowns are of order one (a1_PHX is about 1e7..1e10 physically).
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np

from truckcool.buffered import BufferedFunction
from truckcool.codegen import compiled
from truckcool.params import CircuitParams
from truckcool.thermal.circuit import N_U, N_X
from truckcool.thermal.integrator import substeps_expr

MAX_SUBSTEP_S = 1.0
"""Largest Rosenbrock substep of the identification model (as the plant's default)."""
_CHUNK = 1024


@lru_cache(maxsize=8)
def _step_functions(names: tuple[str, ...], n_substeps: int, with_x0: bool = False
                    ) -> tuple[ca.Function, ca.Function]:
    """Compiled (plain, with sensitivities) step functions of one sample interval.

    With ``with_x0`` the sensitivity block has five more columns, d x / d x0 (unforced).
    """
    all_names = CircuitParams.names()
    n_th = len(names)
    n_cols = n_th + (N_X if with_x0 else 0)
    x = ca.SX.sym("x", N_X)
    s = ca.SX.sym("s", N_X, n_cols)
    u = ca.SX.sym("u", N_U)
    theta = ca.SX.sym("theta", n_th)
    scale = ca.SX.sym("scale", n_th)
    base = ca.SX.sym("p_base", len(all_names))
    entries = [base[i] for i in range(len(all_names))]
    for k, name in enumerate(names):
        entries[all_names.index(name)] = theta[k] * scale[k]
    p = ca.vertcat(*entries)
    dt = ca.SX.sym("dt")
    xk = substeps_expr(x, u, p, dt, n_substeps)
    forcing = ca.jacobian(xk, theta)
    if with_x0:
        forcing = ca.horzcat(forcing, ca.SX.zeros(N_X, N_X))
    s_next = ca.jacobian(xk, x) @ s + forcing
    tag = f"{n_th}_{n_substeps}{'_x0' if with_x0 else ''}"
    plain = ca.Function(f"ident_step_{tag}", [x, u, theta, scale, base, dt], [xk])
    sens = ca.Function(f"ident_sens_step_{tag}", [ca.vertcat(x, ca.vec(s)), u, theta, scale,
                                                  base, dt], [ca.vertcat(xk, ca.vec(s_next))])
    return compiled(plain), compiled(sens)


@lru_cache(maxsize=64)
def _roll(names: tuple[str, ...], n_substeps: int, kind: str, n_steps: int):
    plain, sens = _step_functions(names, n_substeps, kind == "sens_x0")
    return (plain if kind == "plain" else sens).mapaccum("roll", n_steps, [0], [0])


class TrajectoryModel:
    """Open-loop simulation of a record with a subset of CircuitParams as unknowns.

    Parameters
    ----------
    names : tuple of str
        The estimated CircuitParams fields, in the order of ``theta``.
    scale : array_like
        Physical value of ``theta = 1`` for each name.
    base : CircuitParams
        Values of all other fields.
    dt_s : float
        Sample interval of the record, s (split into substeps of at most 1 s).
    x0_sensitivities : bool
        Compile the variant with initial-state sensitivities up front too.
    """

    def __init__(self, names, scale, base: CircuitParams, dt_s: float, *,
                 x0_sensitivities: bool = False):
        self.names = tuple(names)
        self.scale = np.asarray(scale, float)
        self.base = base.to_vector()
        self.dt_s = float(dt_s)
        self.n_substeps = max(1, math.ceil(self.dt_s / MAX_SUBSTEP_S - 1e-9))
        # compile up front, not inside the fit
        _step_functions(self.names, self.n_substeps, x0_sensitivities)

    def physical(self, theta) -> np.ndarray:
        """The physical parameter values of the scaled vector ``theta``.

        Parameters
        ----------
        theta : array_like
            Parameters divided by ``scale`` (1 at the start values).

        Returns
        -------
        numpy.ndarray
            ``theta * scale``, in each parameter's unit.
        """
        return np.asarray(theta, float) * self.scale

    def simulate(self, theta, x0, inputs, *, sensitivities: bool = False,
                 x0_sensitivities: bool = False):
        """States at every sample (row 0 = ``x0``), and optionally d states / d theta.

        Returns
        -------
        states : numpy.ndarray, shape (N, 5)
            For ``inputs`` of shape (N, 7); the input of the last row is not used.
        sens : numpy.ndarray, shape (N, 5, n_theta)
            Only with ``sensitivities=True``; zero at row 0 (x0 does not depend on theta).
        sens_x0 : numpy.ndarray, shape (N, 5, 5)
            Only with ``x0_sensitivities=True`` as well: d states / d x0 (identity at row 0).
        """
        inputs = np.ascontiguousarray(inputs, dtype=float)
        n_th = len(self.names)
        x0_sensitivities = sensitivities and x0_sensitivities
        n_cols = n_th + (N_X if x0_sensitivities else 0)
        kind = "sens_x0" if x0_sensitivities else "sens" if sensitivities else "plain"
        width = N_X * (1 + n_cols) if sensitivities else N_X
        traj = np.zeros((inputs.shape[0], width))
        traj[0, :N_X] = np.asarray(x0, float).reshape(N_X)
        if x0_sensitivities:
            # column n_th + j of S (column-major vec) is d x / d x0_j: the identity at t0
            for j in range(N_X):
                traj[0, N_X + N_X * (n_th + j) + j] = 1.0
        fixed = (np.asarray(theta, float), self.scale, self.base, np.array([self.dt_s]))
        n_steps = inputs.shape[0] - 1
        for start in range(0, n_steps, _CHUNK):
            n = min(_CHUNK, n_steps - start)
            # Evaluate straight into numpy memory (a CasADi matrix n_rows x n is, column-major,
            # a C-ordered numpy array n x n_rows): avoids DM conversions of 1e5-entry blocks.
            call = BufferedFunction(_roll(self.names, self.n_substeps, kind, n), compile=False)
            args = [np.ascontiguousarray(traj[start]), inputs[start:start + n]]
            args += [np.ascontiguousarray(np.broadcast_to(a, (n, a.size))) for a in fixed]
            for i, a in enumerate(args):
                call.bind_input(i, a)
            call.bind_output(0, traj[start + 1:start + 1 + n])
            call.evaluate()
        if not sensitivities:
            return traj
        # vec() is column-major: entry i + N_X * j of the tail is d x_i / d theta_j.
        sens = traj[:, N_X:].reshape(-1, n_cols, N_X).transpose(0, 2, 1)
        if x0_sensitivities:
            return traj[:, :N_X], sens[:, :, :n_th], sens[:, :, n_th:]
        return traj[:, :N_X], sens
