"""Settings of the NMPC (paper Tables 8-9 and the solver choice), validated once.

Every number of the optimal control problem (sample time, horizons, weights, reference, rate
limits) and of the solvers (mode, substeps, tolerances) lives in :class:`NMPCConfig`; the
actuator ranges that bound the moves are the actuators' own
(:class:`truckcool.params.ActuatorParams`, ``[actuators]``). A TOML
``[nmpc]`` table is turned into one by :func:`truckcool.params.validate_section`, so a typo or a
non-physical value is a one-line :class:`~truckcool.errors.InputError`.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, ValidationInfo, field_validator, model_validator

from truckcool.params import ParamsBase, quantity

TABLE_8 = "paper Table 8"
TABLE_9 = "paper Table 9"
SOLVER = "truckcool solver setting (not in the paper)"
MOVED_TO_ACTUATORS = ("n_fan_min_rpm", "n_fan_max_rpm", "n_pump_min_rpm", "n_pump_max_rpm")
"""Former [nmpc] keys: the actuator ranges have one owner, :class:`truckcool.params.ActuatorParams`."""


def _setting(default: int, doc: str, **bounds: int):
    return Field(default, description=doc, json_schema_extra={"unit": "-", "source": SOLVER},
                 **bounds)


class NMPCConfig(ParamsBase):
    """NMPC problem and solver settings (paper Eqs. 35-36, Tables 8-9).

    Fields are validated in the order written, so the cross check (control horizon not longer
    than the prediction horizon) names the later field. The actuator ranges are not here but
    in :class:`truckcool.params.ActuatorParams`; setting one here is an error that says so.
    """

    ts_s: float = quantity(10.0, "s", TABLE_8, "Sample time T_s; a whole number of seconds "
                           "(the disturbance preview is 1 Hz).", gt=0, le=600)
    prediction_horizon: int = Field(12, ge=1, le=200, description="Prediction horizon p, steps.",
                                    json_schema_extra={"unit": "-", "source": TABLE_8})
    control_horizon: int = Field(6, ge=1, le=200, description="Control horizon c, steps; the "
                                 "move of step c - 1 is held to the end of the horizon.",
                                 json_schema_extra={"unit": "-", "source": TABLE_8},
                                 validate_default=True)
    k1: float = quantity(50.0, "1/K^2", TABLE_8, "Weight K1 of the squared violation "
                         "eps_T = max(T_cl1 - t_ref_c, 0).", ge=0)
    k2: float = quantity(0.02, "1/(W s)", TABLE_8, "Weight K2 of the actuator energy "
                         "T_s (P_pump + P_fan) per step.", ge=0)
    t_ref_c: float = quantity(48.0, "degC", "paper Eq. 36", "Coolant temperature T_cl1 above "
                              "which the violation penalty acts.", gt=-50, lt=150)
    d_fan_max_rpm: float = quantity(514.0, "rpm/step", TABLE_9, "Largest fan speed change "
                                    "per step, either direction.", gt=0)
    d_pump_max_rpm: float = quantity(1400.0, "rpm/step", TABLE_9, "Largest pump speed "
                                     "change per step, either direction.", gt=0)
    mode: Literal["fast", "reference"] = Field(
        "fast", description="'fast': SQP on compiled code with the exact gradient and the "
        "Hessian less the intervals' state-state curvature (0.15-0.3 % of the exact Hessian's "
        "norm; tests/test_nmpc_problem.py bounds it at 0.5 %), warm-started; 'reference': "
        "IPOPT with the exact Hessian to tol ipopt_tol every step.",
        json_schema_extra={"unit": "-", "source": SOLVER})
    prediction_substeps: int = _setting(2, "Rosenbrock substeps per sample in the prediction "
                                        "(2 at T_s = 10 s: within 0.02 K of the 1 s plant over "
                                        "the horizon, tests/test_nmpc_problem.py).", ge=1, le=100)
    sqp_max_iter: int = _setting(10, "Largest number of SQP iterations per step (fast mode).",
                                 ge=1, le=200)
    sqp_tol: float = quantity(1e-4, "-", SOLVER, "SQP stops when no move changes by more than "
                              "this fraction of its actuator range (1e-4: 0.26 rpm fan).", gt=0,
                              lt=1)
    ipopt_tol: float = quantity(1e-8, "-", SOLVER, "IPOPT tolerance of the reference mode.",
                                gt=0, lt=1)
    ipopt_max_iter: int = _setting(1000, "IPOPT iteration limit of the reference mode.", ge=1)
    offset_free: bool = Field(
        False, description="Offset-free NMPC (not in the paper): estimate an additive heat "
        "into the coolant node (CircuitParams.q_bias_cl1_w) from each sample's one-step "
        "T_cl1 prediction error and predict with it, so that the controller model's own "
        "error does not bias the plan (see truckcool.control.nmpc.controller).",
        json_schema_extra={"unit": "-", "source": SOLVER})
    bias_gain: float = quantity(0.2, "-", SOLVER, "Offset-free: share of the heat implied by "
                                "one sample's T_cl1 prediction error added to the estimate per "
                                "sample (0.2: a 5-sample, 50 s time constant).", gt=0, le=1)
    bias_limit_w: float = quantity(20000.0, "W", SOLVER, "Offset-free: largest magnitude of "
                                   "the heat estimate.", gt=0)

    @model_validator(mode="before")
    @classmethod
    def _ranges_moved(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for key in MOVED_TO_ACTUATORS:
                if key in data:
                    raise ValueError(f"'{key}' is no longer an [nmpc] key: the actuator ranges "
                                     f"moved to [actuators] (set {key} there)")
        return data

    @field_validator("ts_s")
    @classmethod
    def _whole_seconds(cls, v: float) -> float:
        if abs(v - round(v)) > 1e-9:
            raise ValueError("must be a whole number of seconds (the preview is 1 Hz)")
        return v

    @field_validator("control_horizon")
    @classmethod
    def _c_le_p(cls, v: int, info: ValidationInfo) -> int:
        p = info.data.get("prediction_horizon")
        if p is not None and v > p:
            raise ValueError(f"must not exceed prediction_horizon ({p})")
        return v

    @property
    def preview_s(self) -> int:
        """Seconds of 1 Hz disturbance preview the horizon needs, p T_s."""
        return int(round(self.prediction_horizon * self.ts_s))
