"""Typed, documented parameters of the MT cooling circuit and its actuators.

Owns every number of the circuit model and its actuators: the identified values of the paper's Appendix A, the
fluid-property correlations, the air- and coolant-flow fits and the actuator power polynomials.
Each field carries its unit (in its name and metadata), its source (paper table or equation, or
"surrogate") and a docstring. Objects are immutable; overrides come from a TOML file
(:func:`load_params`) and are validated: unknown keys, wrong types and non-physical values are
refused with a one-line :class:`~truckcool.errors.InputError`.

Readings of the garbled paper text (its signs and exponents were lost in print) that these
defaults rely on:

* every "x 10 N" of a small quantity is x 10^-N (``r_m_oil_k_per_w``, ``r_aux_cl_k_per_w``,
  ``mu_air_pa_s``, ``mu_cl_pa_s``, the air-flow coefficients); ``a1_phx`` = 1.0291e10 is positive;
* the air-flow coefficient ``air_a1`` is negative, ``air_a2``, ``air_b1``, ``air_b2`` positive;
* coolant density falls with temperature (``rho_cl_slope`` = -0.6154 kg/(m3 K));
* coolant heat capacity slope 0.0043 kJ/(kg K^2) (``c_cl_slope`` = 4.3 J/(kg K^2)), not the printed
  0.043, which would give 5.4 kJ/(kg K) at 50 degC;
* fan power 4e-4 n^3 - 1.04e-2 n^2 + 0.791 n (n in % of 2570 rpm), per fan set.
"""

from __future__ import annotations

import difflib
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from truckcool.errors import InputError

APPENDIX_A = "paper Appendix A (final identified value)"
READING = "reading of the garbled print (see truckcool.params)"

AMBIENT_RANGE_C = (-40.0, 60.0)
"""Ambient temperatures truckcool simulates, degC (the one definition; every check imports it).

Why: the fluid-property fits below (linear coolant and oil heat capacity and density in T,
paper Table A3) and the constant air and coolant properties of the radiator correlations are
fitted for a glycol coolant between about -40 degC (its pour point) and the 60 degC limit of
T_cl1 itself (SPEC 4); an ambient above 60 degC could never be cooled below the T_cl1 limit by
a radiator, one below -40 degC leaves the fits' range (and the coolant freezes)."""


def check_ambient_c(ambient_c: float, *, what: str = "ambient", path: str | Path | None = None,
                    line: int | None = None) -> float:
    """``ambient_c`` as a float if it lies in :data:`AMBIENT_RANGE_C`, else a one-line InputError.

    Parameters
    ----------
    ambient_c : float
        Ambient temperature, degC.
    what : str
        How the value is named in the message (``--ambient``, ``column 't_amb_c'``).
    path, line : optional
        Where the value came from (a file and its line).

    Returns
    -------
    float
        ``ambient_c``, degC.

    Raises
    ------
    InputError
        Not a number, or outside the range.
    """
    lo, hi = AMBIENT_RANGE_C
    value = float(ambient_c)
    if not lo <= value <= hi:  # also refuses NaN
        raise InputError(f"{what} {value:g} degC is outside {lo:g}..{hi:g} degC, the range of "
                         f"the coolant and air property fits; check the unit (degC expected)",
                         path=path, line=line)
    return value


def check_ambient_series(t_amb_c, *, what: str = "ambient", path: str | Path | None = None,
                         line_of=None) -> np.ndarray:
    """:func:`check_ambient_c` per sample: the first sample outside the range is the error.

    ``line_of(row)`` gives the file line of a row (None: the message names no line).

    Parameters
    ----------
    t_amb_c : array_like
        Ambient temperatures, degC.
    what : str
        What the values are, named in the error.
    path : str or pathlib.Path, optional
        The file they come from, named in the error.
    line_of : callable, optional
        ``line_of(row) -> int``: the file line of sample ``row``.

    Returns
    -------
    numpy.ndarray
        The values as floats, all within :data:`AMBIENT_RANGE_C`.

    Raises
    ------
    InputError
        The first sample outside :data:`AMBIENT_RANGE_C` (-40..60 degC) or NaN (see
        :func:`check_ambient_c`).
    """
    values = np.asarray(t_amb_c, float)
    lo, hi = AMBIENT_RANGE_C
    bad = np.flatnonzero(~((values >= lo) & (values <= hi)))
    if bad.size:
        row = int(bad[0])
        check_ambient_c(values[row], what=what, path=path,
                        line=None if line_of is None else line_of(row))
    return values


def quantity(default: float, unit: str, source: str, doc: str, **bounds: float) -> Any:
    """A documented physical quantity: default, unit, source and validation bounds.

    Parameters
    ----------
    default : float
        Default value, in ``unit``.
    unit : str
        Unit of the value (``"kg"``, ``"W/K"``, ...).
    source : str
        Where the value comes from (paper table or equation, or "surrogate").
    doc : str
        What the quantity is.
    **bounds : float
        pydantic's numeric constraints (``gt``, ``ge``, ``lt``, ``le``); physical masses,
        resistances, areas and flows get ``gt=0``.

    Returns
    -------
    pydantic.fields.FieldInfo
        The field, to assign to a ``ParamsBase`` attribute.
    """
    return Field(
        default,
        description=doc,
        json_schema_extra={"unit": unit, "source": source},
        allow_inf_nan=False,
        **bounds,
    )


class ParamsBase(BaseModel):
    """Immutable, strictly typed, unknown keys refused."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The parameter names, in the order of :meth:`to_vector`.

        Returns
        -------
        tuple of str
            The field names of the parameter set.
        """
        return tuple(cls.model_fields)

    def to_vector(self) -> np.ndarray:
        """Values in field order, the layout of the symbolic parameter vector ``p``."""
        return np.array([float(getattr(self, n)) for n in self.names()])

    @classmethod
    def from_vector(cls, values, base: ParamsBase | None = None, names=None):
        """Rebuild from a vector (all fields, or ``names`` only, the rest from ``base``)."""
        names = cls.names() if names is None else tuple(names)
        data = (base or cls()).model_dump()
        data.update({n: float(v) for n, v in zip(names, np.asarray(values, float), strict=True)})
        return cls(**data)

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """One row per field: name, default, unit, source, doc (for docs and reports)."""
        rows = []
        for name, f in cls.model_fields.items():
            extra = f.json_schema_extra or {}
            rows.append({"name": name, "default": f.default, "unit": extra.get("unit", ""),
                         "source": extra.get("source", ""), "doc": f.description or ""})
        return rows


class CircuitParams(ParamsBase):
    """Parameters of the 5-state MT cooling-circuit model (paper Eqs. 16-34, Appendix A)."""

    # Thermal masses
    m_m_kg: float = quantity(938.14, "kg", APPENDIX_A,
                             "Combined thermal mass of both motors (m_M, Eq. 16).", gt=0)
    c_p_m_j_per_kg_k: float = quantity(900.0, "J/(kg K)", APPENDIX_A,
                                       "Specific heat of the motor mass (c_p,M).", gt=0)
    m_oil_kg: float = quantity(2.5448, "kg", APPENDIX_A,
                               "Oil mass of the oil node (m_oil, Eq. 17); identified, Table 4.", gt=0)
    m_aux_kg: float = quantity(321.52, "kg", APPENDIX_A,
                               "Lumped mass of inverters and fuel-cell auxiliaries (m_aux).", gt=0)
    c_aux_j_per_kg_k: float = quantity(700.0, "J/(kg K)", APPENDIX_A,
                                       "Specific heat of the auxiliary mass (c_aux).", gt=0)
    m_cl1_kg: float = quantity(21.305, "kg", APPENDIX_A,
                               "Coolant mass outside the radiator (node cl1, Eq. 19).", gt=0)
    m_cl2_kg: float = quantity(4.7542, "kg", APPENDIX_A,
                               "Coolant mass inside the radiator (node cl2, Eq. 20).", gt=0)
    # Lumped resistances and motor-housing convection
    r_m_oil_k_per_w: float = quantity(4.5395e-4, "K/W", APPENDIX_A + "; x 10^-4, " + READING,
                                      "Motor-to-oil thermal resistance, per motor (R_th,M,oil).", gt=0)
    r_aux_cl_k_per_w: float = quantity(7.5e-4, "K/W", APPENDIX_A + "; x 10^-4, " + READING,
                                       "Auxiliaries-to-coolant resistance (R_th,aux,cl).", gt=0)
    alpha_m_air_w_per_m2_k: float = quantity(57.35, "W/(m2 K)", APPENDIX_A,
                                             "Motor housing-to-air heat-transfer coefficient.", ge=0)
    a_m_m2: float = quantity(1.287, "m2", APPENDIX_A,
                             "Effective housing surface per motor (A_M).", gt=0)
    # Plate heat exchangers (one of four): 1/UA = 1/(a1 mdot_oil^b1) + 1/G_wall + 1/(a2 mdot_cl^b2)
    g_wall_phx_w_per_k: float = quantity(212494.08, "W/K", APPENDIX_A,
                                         "Wall conductance of one PHX.", gt=0)
    a1_phx: float = quantity(1.0291e10, "W/K/(kg/s)^b1", APPENDIX_A + " (positive, " + READING + ")",
                             "PHX oil-side conductance coefficient.", gt=0)
    b1_phx: float = quantity(5.725, "-", APPENDIX_A, "PHX oil-side flow exponent.", ge=0)
    a2_phx: float = quantity(658.75, "W/K/(kg/s)^b2", APPENDIX_A,
                             "PHX coolant-side conductance coefficient.", gt=0)
    b2_phx: float = quantity(0.61269, "-", APPENDIX_A, "PHX coolant-side flow exponent.", ge=0)
    # Radiator (crossflow, both unmixed): Nusselt correlations on both sides
    a1_rad: float = quantity(0.022253, "-", APPENDIX_A, "Air-side Nusselt coefficient.", gt=0)
    b1_rad: float = quantity(0.66179, "-", APPENDIX_A, "Air-side Reynolds exponent.", ge=0)
    a2_rad: float = quantity(0.62803, "-", APPENDIX_A, "Coolant-side Nusselt coefficient.", gt=0)
    b2_rad: float = quantity(1.0613, "-", APPENDIX_A, "Coolant-side Reynolds exponent.", ge=0)
    g_wall_rad_w_per_k: float = quantity(1217100.48, "W/K", APPENDIX_A,
                                         "Wall conductance of the radiator.", gt=0)
    radiator_count: float = quantity(
        2.0, "-", "interpretation of paper 3.4 (two radiators, each with two fans)",
        "Number of identical radiators in parallel on the coolant side. 2 (default) reads the "
        "air flow of Eq. 33 as that of one fan set (the two fans of one radiator modelled as one "
        "equivalent fan, paper 3.4): each radiator gets that air flow and half the coolant flow, "
        "and Q_rad of Eq. 20 is the sum of both. 1 reads Eqs. 24-33 as one radiator for the "
        "whole package. Why 2: with 1, full fan and pump at 80 km/h reject only about "
        "1.2 kW/K x (T_cl2 - T_amb), so the heat loads the paper's temperatures imply (about "
        "26 kW) would hold T_cl1 above 61 degC at 40 degC ambient even at full cooling, "
        "while the paper's validated model keeps it at 52 degC mean; with 2 the full-cooling "
        "steady state is 53 degC, in line with the paper's Tables 12-17.", ge=1)
    d_h_air_m: float = quantity(0.001, "m", APPENDIX_A, "Air-side hydraulic diameter.", gt=0)
    d_h_cl_m: float = quantity(0.15, "m", APPENDIX_A, "Coolant-side hydraulic diameter.", gt=0)
    lambda_air_w_per_m_k: float = quantity(0.026, "W/(m K)", APPENDIX_A,
                                           "Thermal conductivity of air.", gt=0)
    lambda_cl_w_per_m_k: float = quantity(0.4165, "W/(m K)", APPENDIX_A,
                                          "Thermal conductivity of the coolant.", gt=0)
    mu_air_pa_s: float = quantity(1.9e-5, "kg/(m s)", APPENDIX_A + "; x 10^-5, " + READING,
                                  "Dynamic viscosity of air.", gt=0)
    mu_cl_pa_s: float = quantity(3.2834e-3, "kg/(m s)", APPENDIX_A + "; x 10^-3, " + READING,
                                 "Dynamic viscosity of the coolant.", gt=0)
    s_air_m2: float = quantity(0.334595, "m2", APPENDIX_A, "Air-side free-flow cross-section.", gt=0)
    s_cl_m2: float = quantity(0.007, "m2", APPENDIX_A, "Coolant-side free-flow cross-section.", gt=0)
    a_air_m2: float = quantity(83.4748, "m2", APPENDIX_A, "Air-side heat-transfer area.", gt=0)
    a_cl_m2: float = quantity(0.154, "m2", APPENDIX_A, "Coolant-side heat-transfer area.", gt=0)
    c_p_air_j_per_kg_k: float = quantity(1005.0, "J/(kg K)", "paper Table A3",
                                         "Specific heat of air.", gt=0)
    # Air flow through the radiator package, Eq. 33 (v in km/h)
    air_a0_kg_s: float = quantity(1.51977, "kg/s", "paper Table A7",
                                  "Fan share of air flow at full fan speed and standstill.", gt=0)
    air_a1_kg_s_per_kmh: float = quantity(-1.15309e-2, "kg/(s km/h)",
                                          "paper Table A7; negative, " + READING,
                                          "Linear speed term of the fan share (negative: the fan's "
                                          "share falls as ram air rises).")
    air_a2_kg_s_per_kmh2: float = quantity(9.07218e-5, "kg/(s (km/h)^2)", "paper Table A7",
                                           "Quadratic speed term of the fan share.")
    air_b1_kg_s_per_kmh: float = quantity(9.12982e-3, "kg/(s km/h)", "paper Table A7",
                                          "Linear ram-air term.", ge=0)
    air_b2_kg_s_per_kmh2: float = quantity(2.02924e-5, "kg/(s (km/h)^2)", "paper Table A7",
                                           "Quadratic ram-air term.", ge=0)
    n_fan_ref_rpm: float = quantity(2570.0, "rpm", "paper Eq. 33",
                                    "Fan speed at which the fan share equals a0 + a1 v + a2 v^2.", gt=0)
    # Coolant and oil flow
    k_pump_l_per_rev: float = quantity(0.0327, "L/rev", "paper Table A7",
                                       "Coolant pump displacement (Eq. 34).", gt=0)
    oil_flow_ref_l_per_min: float = quantity(60.0, "L/min", "paper Eq. 23",
                                             "Oil volume flow of one motor's pump at n_oil_ref_rpm.", gt=0)
    n_oil_ref_rpm: float = quantity(3500.0, "rpm", "paper Eq. 23",
                                    "Motor speed at which the oil flow is oil_flow_ref_l_per_min.", gt=0)
    # Fluid properties (T in degC)
    c_oil_slope: float = quantity(4.2857, "J/(kg K^2)", "paper Table A3",
                                  "Oil heat capacity slope: c_oil = slope T + intercept.")
    c_oil_intercept_j_per_kg_k: float = quantity(1864.0, "J/(kg K)", "paper Table A3",
                                                 "Oil heat capacity at 0 degC.", gt=0)
    rho_oil_kg_m3: float = quantity(848.0, "kg/m3", "paper Table A3", "Oil density (constant).", gt=0)
    c_cl_slope: float = quantity(4.3, "J/(kg K^2)", "paper Table A3; 0.0043 kJ/(kg K^2), " + READING,
                                 "Coolant heat capacity slope: c_cl = slope T + intercept.")
    c_cl_intercept_j_per_kg_k: float = quantity(3225.4, "J/(kg K)", "paper Table A3",
                                                "Coolant heat capacity at 0 degC.", gt=0)
    rho_cl_slope: float = quantity(-0.6154, "kg/(m3 K)", "paper Table A3; falling, " + READING,
                                   "Coolant density slope: rho_cl = slope T + intercept.")
    rho_cl_intercept_kg_m3: float = quantity(1072.6, "kg/m3", "paper Table A3",
                                             "Coolant density at 0 degC.", gt=0)
    # Disturbance model of the offset-free NMPC (not physics: 0 for every plant)
    q_bias_cl1_w: float = quantity(
        0.0, "W", "truckcool offset-free NMPC (not in the paper)",
        "Additive heat into the coolant node cl1. 0 for the plant and by default: a disturbance "
        "model that the offset-free NMPC (NMPCConfig.offset_free) estimates online from its "
        "one-step prediction error, so that an error of its own model (a resistance, a "
        "radiator correlation) does not bias its plan.", ge=-1e5, le=1e5)


class ActuatorParams(ParamsBase):
    """Electrical power models and physical speed ranges of fans and pump (paper 3.5, 3.14)."""

    fan_c3_w: float = quantity(4e-4, "W/%^3", "paper Eq. 37; sign, " + READING,
                               "Cubic coefficient of one fan set's power, n in % of rated speed.")
    fan_c2_w: float = quantity(-1.04e-2, "W/%^2", "paper Eq. 37; sign, " + READING,
                               "Quadratic coefficient of one fan set's power.")
    fan_c1_w: float = quantity(0.791, "W/%", "paper Eq. 37; 7.91e-1, " + READING,
                               "Linear coefficient of one fan set's power.")
    fan_sets: int = Field(2, ge=1, description="Number of fan sets (two radiators); P_fan = sets P_fan,s.",
                          json_schema_extra={"unit": "-", "source": "paper Eq. 38"})
    n_fan_rated_rpm: float = quantity(2570.0, "rpm", "paper Table 9",
                                      "Rated fan speed (100 %).", gt=0)
    n_fan_min_rpm: float = quantity(0.0, "rpm", "paper Table 9", "Lowest fan command.", ge=0)
    n_fan_max_rpm: float = quantity(2570.0, "rpm", "paper Table 9", "Highest fan command.", gt=0)
    pump_c1_w_per_rpm: float = quantity(0.18405, "W/rpm", "surrogate: a cubic through the paper's 270 W at 1400 rpm and 1820 W at 5600 rpm",
                                        "Linear term of the pump power cubic through 270 W at "
                                        "1400 rpm and 1820 W at 5600 rpm, P(0) = 0.")
    pump_c3_w_per_rpm3: float = quantity(4.4946e-9, "W/rpm^3", "surrogate: a cubic through the paper's 270 W at 1400 rpm and 1820 W at 5600 rpm",
                                         "Cubic term of the pump power surrogate.")
    n_pump_rated_rpm: float = quantity(7000.0, "rpm", "paper 3.14", "Rated pump speed (100 %).", gt=0)
    n_pump_min_rpm: float = quantity(1400.0, "rpm", "paper Table 9",
                                     "Lowest pump speed (20 %: no hot spots).", ge=0)
    n_pump_max_rpm: float = quantity(5600.0, "rpm", "paper Table 9",
                                     "Highest pump speed (80 %: circuit pressure limit).", gt=0)

    @model_validator(mode="after")
    def _ranges(self) -> ActuatorParams:
        for act in ("fan", "pump"):
            lo, hi = getattr(self, f"n_{act}_min_rpm"), getattr(self, f"n_{act}_max_rpm")
            rated = getattr(self, f"n_{act}_rated_rpm")
            if not lo < hi:
                raise ValueError(f"n_{act}_min_rpm ({lo:g}) must be below n_{act}_max_rpm "
                                 f"({hi:g})")
            if hi > rated:
                raise ValueError(f"n_{act}_max_rpm ({hi:g}) must not exceed n_{act}_rated_rpm "
                                 f"({rated:g}), the speed the power fit is scaled to")
        return self

    @property
    def lb_rpm(self) -> np.ndarray:
        """Lowest command [fan, pump], rpm: the one owner of the actuator ranges that the
        simulator, the rule-based, PI and NMPC controllers all take their limits from."""
        return np.array([self.n_fan_min_rpm, self.n_pump_min_rpm])

    @property
    def ub_rpm(self) -> np.ndarray:
        """Highest command [fan, pump], rpm (see :attr:`lb_rpm`)."""
        return np.array([self.n_fan_max_rpm, self.n_pump_max_rpm])

    def clip_rpm(self, n_fan_rpm: float, n_pump_rpm: float) -> tuple[float, float]:
        """A command clipped to the actuators' ranges, rpm (fan, pump)."""
        return (min(max(float(n_fan_rpm), self.n_fan_min_rpm), self.n_fan_max_rpm),
                min(max(float(n_pump_rpm), self.n_pump_min_rpm), self.n_pump_max_rpm))


class Params(ParamsBase):
    """All model parameters: the circuit (thermal plant) and the actuators."""

    circuit: CircuitParams = Field(default_factory=CircuitParams)
    actuators: ActuatorParams = Field(default_factory=ActuatorParams)

    def with_circuit(self, **changes: float) -> Params:
        """A copy with some circuit parameters changed (validated)."""
        return Params(circuit=CircuitParams(**{**self.circuit.model_dump(), **changes}),
                      actuators=self.actuators)


def _one_line(err: ValidationError, source: str, section: str, model: type[BaseModel]) -> InputError:
    e = err.errors()[0]
    loc = ".".join(str(p) for p in e["loc"])
    key = f"{section}.{loc}" if section else loc
    if e["type"] == "extra_forbidden":
        valid = list(model.model_fields)
        close = difflib.get_close_matches(str(e["loc"][-1]), valid, n=1)
        hint = f"did you mean '{close[0]}'?" if close else f"valid keys: {', '.join(valid)}"
        return InputError(f"unknown key '{key}' = {e.get('input')!r}; {hint}", path=source)
    msg = e["msg"].removeprefix("Value error, ")
    if not e["loc"]:  # a cross-field check of the whole table
        return InputError(f"[{section}]: {msg}" if section else msg, path=source)
    value = e.get("input")
    return InputError(f"{key} = {value!r}: {msg[:1].lower()}{msg[1:]}", path=source)


def validate_section(model: type[ParamsBase], data: dict[str, Any], *, source: str = "<params>",
                     section: str = "") -> ParamsBase:
    """Build ``model`` from ``data``, turning pydantic's report into a one-line InputError.

    Parameters
    ----------
    model : type
        A ``ParamsBase`` subclass (one table of the run configuration).
    data : dict
        The table's keys and values.
    source : str
        Name of the data's origin in error messages (the file).
    section : str
        Name of the table in error messages.

    Returns
    -------
    ParamsBase
        The validated table.
    """
    if not isinstance(data, dict):
        raise InputError(f"[{section}] must be a table of key = value pairs", path=source)
    try:
        return model(**data)
    except ValidationError as err:
        raise _one_line(err, source, section, model) from None


def params_from_dict(data: dict[str, Any], *, source: str = "<params>") -> Params:
    """Params from a nested dict ``{"circuit": {...}, "actuators": {...}}``; missing keys default.

    Parameters
    ----------
    data : dict
        The tables, as a parsed TOML file gives them.
    source : str
        Name of the data's origin in error messages.

    Returns
    -------
    Params
        The validated parameters.
    """
    unknown = set(data) - set(Params.model_fields)
    if unknown:
        raise InputError(f"unknown section [{sorted(unknown)[0]}]; valid sections: "
                         f"{', '.join(Params.model_fields)}", path=source)
    circuit = validate_section(CircuitParams, data.get("circuit", {}), source=source,
                               section="circuit")
    actuators = validate_section(ActuatorParams, data.get("actuators", {}), source=source,
                                 section="actuators")
    return Params(circuit=circuit, actuators=actuators)


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; a missing file or a syntax error is a one-line InputError.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.

    Returns
    -------
    dict
        The parsed tables.
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise InputError("file not found", path=path) from None
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"not valid TOML: {err}", path=path) from None
    except UnicodeDecodeError as err:  # TOML is UTF-8 by definition
        raise InputError(f"not a UTF-8 text file ({err.reason} at byte {err.start})",
                         path=path) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a TOML file", path=path) from None


def load_params(path: str | Path, *, sections: tuple[str, ...] | None = None) -> Params:
    """Load parameter overrides from a TOML file with ``[circuit]`` and ``[actuators]`` tables.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.
    sections : tuple of str, optional
        The other top-level tables the caller handles itself (e.g. a simulation config file
        that also holds ``[nmpc]``); those are skipped here instead of refused.

    Returns
    -------
    Params
        The parameters, defaults where the file is silent.
    """
    data = read_toml(path)
    if sections:
        data = {k: v for k, v in data.items() if k not in sections}
    return params_from_dict(data, source=str(path))


def params_to_toml(params: Params, *, header: str = "") -> str:
    """TOML text of every parameter, loadable by :func:`load_params`.

    Parameters
    ----------
    params : Params
        The parameters to write.
    header : str
        Comment text put at the top (one ``#`` line per line).

    Returns
    -------
    str
        The TOML text: the ``[circuit]`` and ``[actuators]`` tables, every key.
    """
    lines = [f"# {h}" for h in header.splitlines()] if header else []
    for section in ("circuit", "actuators"):
        lines.append(f"\n[{section}]")
        for name, value in getattr(params, section).model_dump().items():
            lines.append(f"{name} = {value!r}")
    return "\n".join(lines).lstrip("\n") + "\n"
