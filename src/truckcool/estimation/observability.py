"""Local observability of the circuit from a sensor set: rank of the linearised model's
observability matrix.

At an operating point (x, u) the 1 s step is linearised, ``dx_next = F dx``, and the
observability matrix ``O = [H; H F; ...; H F^4]`` of the sensors ``H`` is formed. Its
numerical rank (singular values relative to the largest, above ``rel_tol``) says how many
state directions the sensors see; a state whose unit vector has a component in the null space
of ``O`` cannot be told apart from some combination of the others. The singular values are
the measure of how weakly: a direction that is observable only through a 1e-9-small coupling
(the oil path at mdot_oil = 0) is, for a filter with noisy sensors, unobservable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from truckcool.estimation.ekf import step_jacobian_stepper
from truckcool.estimation.sensors import SensorSettings
from truckcool.params import CircuitParams, Params
from truckcool.thermal import N_X, STATE_NAMES

DEFAULT_REL_TOL = 1e-6
"""Singular values below this fraction of the largest count as zero: with 0.3 K sensor noise a
direction seen 1e-6 times as strongly would need megakelvin errors to show."""


@dataclass(frozen=True)
class ObservabilityReport:
    """Rank and per-state verdict of :func:`observability`.

    Attributes
    ----------
    rank : int
        Numerical rank of the observability matrix (5 = every state observable).
    singular_values : numpy.ndarray
        Singular values of O divided by the largest, descending.
    unobservable_share : dict
        Per state, the norm of its unit vector's projection on the (numerical) null space of O:
        0 fully observable, 1 not at all.
    """

    rank: int
    singular_values: np.ndarray
    unobservable_share: dict[str, float]

    @property
    def observable_states(self) -> tuple[str, ...]:
        """States with (numerically) no component in the unobservable subspace."""
        return tuple(n for n, v in self.unobservable_share.items() if v < 1e-3)


def observability(x_c, u, sensors: SensorSettings | None = None,
                  params: Params | CircuitParams | None = None, *,
                  rel_tol: float = DEFAULT_REL_TOL) -> ObservabilityReport:
    """Observability of the linearised 1 s step at (x_c, u) from ``sensors``.

    Parameters
    ----------
    x_c : array_like, shape (5,)
        Operating point [T_M, T_oil, T_aux, T_cl1, T_cl2], degC.
    u : array_like, shape (7,)
        Inputs in the order of Eq. 31.
    sensors : SensorSettings, optional
        Default: T_cl1 and T_cl2.
    params : Params or CircuitParams, optional
        Circuit parameters of the linearisation (default: paper Appendix A).
    rel_tol : float
        Relative singular value threshold of the numerical rank.

    Returns
    -------
    ObservabilityReport
        Rank, normalised singular values and each state's unobservable share.
    """
    sensors = sensors or SensorSettings()
    if isinstance(params, Params):
        params = params.circuit
    step = step_jacobian_stepper((params or CircuitParams()).to_vector())
    _, f = step(np.asarray(x_c, float), np.asarray(u, float))
    h = np.zeros((len(sensors.indices), N_X))
    h[np.arange(len(sensors.indices)), sensors.indices] = 1.0
    blocks, hf = [], h
    for _ in range(N_X):
        blocks.append(hf)
        hf = hf @ f
    o = np.vstack(blocks)
    _, sv, vt = np.linalg.svd(o)
    sv_rel = sv / sv[0]
    rank = int(np.sum(sv_rel > rel_tol))
    null = vt[rank:]  # rows span the numerical null space
    share = {n: float(np.linalg.norm(null[:, i])) if null.size else 0.0
             for i, n in enumerate(STATE_NAMES)}
    return ObservabilityReport(rank, sv_rel, share)
