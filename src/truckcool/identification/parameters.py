"""The parameters the identification estimates: the paper's Table 4 (SPEC 8).

Every other field of :class:`~truckcool.params.CircuitParams` (masses, wall conductances,
geometry, fluid properties, air-flow fit) is held at its given value, as in the paper (3.8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from truckcool.params import CircuitParams

TABLE4 = "paper Table 4 (initial value and search bounds; reading of SPEC 8)"


@dataclass(frozen=True)
class EstimatedParameter:
    """One estimated CircuitParams field: Table 4 start and bounds.

    ``lower``/``upper`` are the bounds the optimiser uses. Table 4's lower bound is 0 for all
    twelve; the fields the model divides by or raises to a power (``m_oil_kg``, the two
    resistances, the four ``a`` coefficients) get ``POSITIVE_FLOOR`` x ``initial`` instead,
    because the model is undefined at 0 (CircuitParams requires them > 0).
    """

    name: str
    initial: float
    table_lower: float
    table_upper: float
    strictly_positive: bool
    source: str = TABLE4

    @property
    def lower(self) -> float:
        """Lower bound of the fit, in the parameter's unit (a small positive floor for a strictly positive one)."""
        return POSITIVE_FLOOR * self.initial if self.strictly_positive else self.table_lower

    @property
    def upper(self) -> float:
        """Upper bound of the fit, in the parameter's unit (Table 4)."""
        return self.table_upper

    @property
    def unit(self) -> str:
        """The parameter's unit, as :class:`~truckcool.params.CircuitParams` declares it."""
        extra = CircuitParams.model_fields[self.name].json_schema_extra or {}
        return str(extra.get("unit", ""))


POSITIVE_FLOOR = 1e-3
"""Lower bound of the strictly positive parameters as a fraction of their initial value."""

TABLE4_PARAMETERS: tuple[EstimatedParameter, ...] = (
    EstimatedParameter("alpha_m_air_w_per_m2_k", 58.49, 0.0, 200.0, False),
    EstimatedParameter("m_oil_kg", 4.92, 0.0, 150.0, True),
    EstimatedParameter("r_m_oil_k_per_w", 4.77e-4, 0.0, 1.0, True),
    EstimatedParameter("r_aux_cl_k_per_w", 2.14e-3, 0.0, 1.0, True),
    EstimatedParameter("a1_phx", 9_127_950.0, 0.0, math.inf, True),
    EstimatedParameter("b1_phx", 4.962, 0.0, 10.0, False),
    EstimatedParameter("a2_phx", 1189.9, 0.0, math.inf, True),
    EstimatedParameter("b2_phx", 1.172, 0.0, 10.0, False),
    EstimatedParameter("a1_rad", 0.02306, 0.0, 5.0, True),
    EstimatedParameter("b1_rad", 0.6896, 0.0, 10.0, False),
    EstimatedParameter("a2_rad", 0.7061, 0.0, 10.0, True),
    EstimatedParameter("b2_rad", 0.9944, 0.0, 10.0, False),
)
ESTIMATED_NAMES: tuple[str, ...] = tuple(p.name for p in TABLE4_PARAMETERS)
