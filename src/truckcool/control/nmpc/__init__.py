"""Nonlinear MPC of the radiator fan and the coolant pump (paper 3.11-3.15, SPEC 6).

* :class:`NMPCConfig` -- the validated settings (Tables 8-9, solver choice);
* :class:`NMPCProblem` -- the optimal control problem built from the model's own expressions;
* :class:`FastSQP`, :class:`ReferenceIPOPT` -- the solvers that run it;
* :class:`NMPCController` -- the controller behind :class:`truckcool.control.base.Controller`.
"""

from truckcool.control.nmpc.config import NMPCConfig
from truckcool.control.nmpc.controller import NMPCController
from truckcool.control.nmpc.problem import NMPCProblem
from truckcool.control.nmpc.reference import ReferenceIPOPT
from truckcool.control.nmpc.solvers import FastSQP, SolveError, SolveResult

__all__ = ["NMPCConfig", "NMPCController", "NMPCProblem", "FastSQP", "ReferenceIPOPT",
           "SolveError", "SolveResult"]
