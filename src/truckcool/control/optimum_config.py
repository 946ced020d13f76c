"""Settings of the whole-cycle optimum (``[optimum]``), validated once.

The problem itself (weights, reference, sample time, rate limits) is the NMPC's ``[nmpc]``
table and the actuators' ranges, so the optimum and the NMPC it is compared to always solve the
same problem; only how the optimum is solved is set here.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from truckcool.params import ParamsBase, quantity

SOLVER = "truckcool solver setting (not in the paper)"


class OptimumSettings(ParamsBase):
    """How the whole-cycle OCP is solved (:mod:`truckcool.control.optimum`)."""

    warm_start: Literal["pi", "rb", "nmpc", "middle"] = Field(
        "pi", description="Start point: the 10 s commands of a closed-loop run of this "
        "controller on the same cycle (states simulated from them), or 'middle' (both "
        "actuators at the middle of their ranges).",
        json_schema_extra={"unit": "-", "source": SOLVER})
    hessian: Literal["no-state-curvature", "exact"] = Field(
        "no-state-curvature", description="Lagrangian Hessian given to IPOPT: without the "
        "state-state block of the intervals' curvature (as the NMPC's SQP; 2-3x cheaper, the "
        "same optimum) or exact.", json_schema_extra={"unit": "-", "source": SOLVER})
    threads: int = Field(2, ge=1, le=256, description="Threads that evaluate the intervals' "
                         "Jacobians and curvatures (same result on any number; a study with "
                         "--jobs > 1 may want 1).", json_schema_extra={"unit": "-",
                                                                      "source": SOLVER})
    ipopt_tol: float = quantity(1e-8, "-", SOLVER, "IPOPT's convergence tolerance.", gt=0,
                                lt=1)
    ipopt_max_iter: int = Field(500, ge=1, le=10000, description="IPOPT's iteration limit; "
                                "a solve that reaches it is an error, never a result.",
                                json_schema_extra={"unit": "-", "source": SOLVER})
