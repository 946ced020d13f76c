"""The simulated plant: the circuit model advanced over intervals of held inputs.

A :class:`Plant` holds a parameter set (which may differ from a controller's, for mismatch
studies) and compiled step functions. ``step`` advances one interval; ``simulate`` runs a whole
open-loop input sequence in a single CasADi call (``mapaccum``), which is what makes a 9.7 h day
of 1 s steps take a fraction of a second.
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np

from truckcool.buffered import BufferedFunction
from truckcool.codegen import compiled
from truckcool.params import CircuitParams, Params
from truckcool.thermal.circuit import N_U, N_X
from truckcool.thermal.integrator import step_function

DEFAULT_MAX_SUBSTEP_S = 1.0
"""Largest Rosenbrock substep; keeps the plant within 0.01 K of a tight BDF reference (tests)."""


@lru_cache(maxsize=16)
def _step_function(n_substeps: int) -> ca.Function:
    return step_function(n_substeps, name=f"circuit_step_{n_substeps}")


@lru_cache(maxsize=16)
def _compiled_step(n_substeps: int) -> ca.Function:
    return compiled(_step_function(n_substeps))


_CHUNK = 1024


@lru_cache(maxsize=64)
def _roll(n_substeps: int, n_steps: int) -> ca.Function:
    return _compiled_step(n_substeps).mapaccum("roll", n_steps, [0], [0])


class Plant:
    """The MT circuit as a simulated plant.

    Parameters
    ----------
    params : Params or CircuitParams, optional
        Plant parameters (default: the paper's Appendix A values).
    max_substep_s : float
        Largest internal integration step, s. An interval ``dt_s`` is split into
        ``ceil(dt_s / max_substep_s)`` equal Rosenbrock substeps.
    """

    def __init__(self, params: Params | CircuitParams | None = None,
                 max_substep_s: float = DEFAULT_MAX_SUBSTEP_S):
        if isinstance(params, Params):
            params = params.circuit
        self.circuit = params or CircuitParams()
        if not max_substep_s > 0:
            raise ValueError(f"max_substep_s must be > 0, got {max_substep_s}")
        self.max_substep_s = float(max_substep_s)
        self.p = ca.DM(self.circuit.to_vector())

    def substeps(self, dt_s: float) -> int:
        """Number of integrator substeps for one step of ``dt_s``.

        Parameters
        ----------
        dt_s : float
            Step length, s.

        Returns
        -------
        int
            ``ceil(dt_s / max_substep_s)``, at least 1.
        """
        return max(1, math.ceil(dt_s / self.max_substep_s - 1e-9))

    def step_function(self, dt_s: float) -> ca.Function:
        """The compiled ``F(x, u, p, dt)`` used for intervals of ``dt_s``."""
        return _compiled_step(self.substeps(dt_s))

    def stepper(self, dt_s: float):
        """A fast repeated stepper ``stepper(x, u) -> x_next`` for intervals of ``dt_s``.

        The parameters and ``dt_s`` are bound once (:class:`truckcool.buffered.BufferedFunction`,
        compiled code through ctypes), about 30x cheaper per call than :meth:`step`, which is
        what a 1 s closed loop over a 9.7 h day needs. The returned state is a buffer that the
        next call overwrites: copy it if you keep it.
        """
        fixed = {2: np.asarray(self.p).ravel(), 3: np.array([float(dt_s)])}
        return BufferedFunction(_step_function(self.substeps(dt_s)), fixed).single(0)

    def step(self, x, u, dt_s: float) -> np.ndarray:
        """State after ``dt_s`` seconds with the input ``u`` held constant."""
        out = self.step_function(dt_s)(x, u, self.p, dt_s)
        return np.asarray(out).ravel()

    def simulate(self, x0, inputs, dt_s: float) -> np.ndarray:
        """States at every sample of an open-loop run.

        Parameters
        ----------
        x0 : array_like, shape (5,)
            Initial state [T_M, T_oil, T_aux, T_cl1, T_cl2], degC.
        inputs : array_like, shape (N, 7)
            Input held over each interval, in the order of Eq. 31.
        dt_s : float
            Interval length, s.

        Returns
        -------
        numpy.ndarray, shape (N + 1, 5)
            The initial state and the state at the end of every interval.
        """
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        if inputs.shape[1] != N_U:
            raise ValueError(f"inputs must have {N_U} columns, got shape {inputs.shape}")
        n = inputs.shape[0]
        x0 = np.asarray(x0, dtype=float).reshape(N_X)
        if n == 0:
            return x0[None, :]
        n_sub = self.substeps(dt_s)
        out = [x0[None, :]]
        x = x0
        # mapaccum's set-up grows with its length: roll in cached chunks instead.
        for start in range(0, n, _CHUNK):
            block = inputs[start:start + _CHUNK]
            xs = np.asarray(_roll(n_sub, block.shape[0])(x, block.T, self.p, dt_s)).T
            out.append(xs)
            x = xs[-1]
        return np.vstack(out)
