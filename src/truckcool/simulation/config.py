"""The run configuration: one schema for every table a run file, a study or a scenario may set.

A run configuration is a TOML file of tables. Each table is one typed, documented object, listed
once in :data:`SECTIONS`; the same schema validates a file (``truckcool simulate --config``),
the study's file and each scenario's ``section.key`` overrides (:mod:`truckcool.studies`), so
what a scenario may vary and how it is checked is defined here and nowhere else.

Order of the checks: every section must be a table (``nmpc = 5`` is refused before anything is
merged); overrides are applied (``section.key`` or ``section.sub.key``, typed by the schema:
an integer field stays an integer); then every table is validated with its cross-field checks
(min < max for ranges, strictly increasing RB breakpoints, distinct EMS thresholds). Every
error is a one-line :class:`~truckcool.errors.InputError` naming the file and the key.

``[controller_circuit]`` holds only the keys in which the controller's model (NMPC prediction,
EKF) differs from the plant's ``[circuit]``; all others follow the plant, including a
scenario's ``circuit.*`` overrides (model-mismatch studies pin the controller's value there).
"""

from __future__ import annotations

import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import Field, field_validator

from truckcool.control.nmpc.config import NMPCConfig
from truckcool.control.optimum_config import OptimumSettings
from truckcool.control.pi import PISettings
from truckcool.control.rule_based import RuleBasedSettings
from truckcool.control.tuned_pi import TunedPISettings
from truckcool.errors import InputError
from truckcool.estimation.ekf import EKFSettings, ekf_settings
from truckcool.forecast import ForecastSettings
from truckcool.params import (
    ActuatorParams,
    CircuitParams,
    Params,
    ParamsBase,
    read_toml,
    validate_section,
)
from truckcool.thermal.circuit import N_X
from truckcool.vehicle.params import VehicleParams


class SimulationSettings(ParamsBase):
    """``[simulation]`` table of a run configuration."""

    initial_state_c: tuple[float, ...] | None = Field(
        None, description="Initial [T_M, T_oil, T_aux, T_cl1, T_cl2], degC; default: all at "
                          "the ambient temperature (soaked vehicle).")

    @field_validator("initial_state_c", mode="before")
    @classmethod
    def _as_tuple(cls, v: Any) -> Any:
        return tuple(v) if isinstance(v, list) else v

    @field_validator("initial_state_c")
    @classmethod
    def _five_states(cls, v):
        if v is not None and len(v) != N_X:
            raise ValueError(f"needs {N_X} temperatures [T_M, T_oil, T_aux, T_cl1, T_cl2], "
                             f"got {len(v)}")
        return v


@dataclass(frozen=True)
class Section:
    """One table of the run configuration: its schema and what it configures."""

    model: type[ParamsBase]
    doc: str


SECTIONS: dict[str, Section] = {
    "circuit": Section(CircuitParams, "the plant's circuit (and the controller's model, unless "
                                      "[controller_circuit] differs)"),
    "actuators": Section(ActuatorParams, "fan and pump power fits, rated speeds and ranges: the "
                                         "limits of every controller and of the simulator"),
    "controller_circuit": Section(CircuitParams, "the controller's own model (NMPC prediction, "
                                                 "EKF), keys that differ from [circuit]"),
    "nmpc": Section(NMPCConfig, "the NMPC's problem and solver settings (paper Tables 8-9)"),
    "optimum": Section(OptimumSettings, "how the whole-cycle optimum is solved (the problem "
                                        "is [nmpc]'s)"),
    "pi": Section(PISettings, "the PI controller's gains, setpoint and limits (paper Table 11)"),
    "pi_tuned": Section(TunedPISettings, "the model-tuned PI (pi-tuned): operating point and "
                                         "SIMC closed-loop time constant"),
    "rule_based": Section(RuleBasedSettings, "the rule-based controller's breakpoints "
                                             "(paper Table 10)"),
    "simulation": Section(SimulationSettings, "the closed-loop run: initial state"),
    "forecast": Section(ForecastSettings, "what a predictive controller is told about the "
                                          "disturbances ahead (perfect, hold, noisy, file)"),
    "estimator": Section(EKFSettings, "the EKF for --estimator ekf, with [estimator.sensors]"),
    "vehicle": Section(VehicleParams, "the vehicle behind the heat loads (paper Table 2), EMS"),
}
"""Every table of a run configuration, in the order ``truckcool params --toml`` writes them."""

CONTROLLER_KINDS: tuple[str, ...] = ("rb", "pi", "pi-tuned", "nmpc", "optimum")
"""Every controller a run can name: rule-based (Table 10), the paper's PI (Table 11), the PI
tuned from the model (:mod:`truckcool.control.tuned_pi`), the NMPC (Eqs. 35-36) and the
whole-cycle optimum (:mod:`truckcool.control.optimum`, open loop, the cycle known)."""

OverrideValue = bool | int | float | str | tuple[float, ...]


@dataclass(frozen=True)
class RunConfig:
    """A validated run configuration (see :data:`SECTIONS` for what each table sets).

    Attributes
    ----------
    circuit, actuators, controller_circuit, nmpc, optimum, pi, pi_tuned, rule_based, simulation, forecast,
    estimator, vehicle
        The validated tables; ``controller_circuit`` is complete (plant values where the file
        sets none).
    source : str
        Where it came from (a file name, or ``<defaults>``), for messages and provenance.
    """

    circuit: CircuitParams = field(default_factory=CircuitParams)
    actuators: ActuatorParams = field(default_factory=ActuatorParams)
    controller_circuit: CircuitParams = field(default_factory=CircuitParams)
    nmpc: NMPCConfig = field(default_factory=NMPCConfig)
    optimum: OptimumSettings = field(default_factory=OptimumSettings)
    pi: PISettings = field(default_factory=PISettings)
    pi_tuned: TunedPISettings = field(default_factory=TunedPISettings)
    rule_based: RuleBasedSettings = field(default_factory=RuleBasedSettings)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    forecast: ForecastSettings = field(default_factory=ForecastSettings)
    estimator: EKFSettings = field(default_factory=EKFSettings)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    source: str = "<defaults>"

    @property
    def params(self) -> Params:
        """The plant's parameters (circuit and actuators)."""
        return Params(circuit=self.circuit, actuators=self.actuators)

    @property
    def controller_params(self) -> Params:
        """The controller's model: its circuit, the same actuators as the plant."""
        return Params(circuit=self.controller_circuit, actuators=self.actuators)


def _field_type(model: type[ParamsBase], name: str) -> Any:
    info = model.model_fields.get(name)
    return None if info is None else info.annotation


def coerce_override(key: str, value: Any) -> OverrideValue:
    """A ``section.key`` override value in the schema's type (an int field keeps an int).

    Raises
    ------
    InputError
        Unknown section, or a value that cannot be the field's type.

    Parameters
    ----------
    key : str
        ``section.key`` (or ``section.sub.key``).
    value : object
        The override.

    Returns
    -------
    bool, int, float, str or tuple of float
        ``value`` in the field's type.
    """
    section, _, name = key.partition(".")
    if section not in SECTIONS or not name:
        raise InputError(f"override '{key}': write section.key with section one of "
                         f"{', '.join(SECTIONS)}")
    model = SECTIONS[section].model
    head, _, rest = name.partition(".")
    if rest:  # a nested table (estimator.sensors.key)
        sub = _field_type(model, head)
        if not (isinstance(sub, type) and issubclass(sub, ParamsBase)):
            raise InputError(f"override '{key}': [{section}] has no table '{head}'")
        model, name = sub, rest
    kind = _field_type(model, name)
    if isinstance(value, list | tuple):
        return tuple(float(v) for v in value)
    if isinstance(value, bool) or kind is None or kind is str:
        return value
    if kind is int:
        if isinstance(value, float) and value.is_integer():
            return int(value)
        return value  # validation names a non-integral value
    if kind is float and isinstance(value, int):
        return float(value)
    return value


def _apply_overrides(data: dict[str, Any], overrides, source: str) -> dict[str, Any]:
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    for key, value in overrides:
        section, _, name = str(key).partition(".")
        coerced = coerce_override(str(key), value)
        table = data.setdefault(section, {})
        if not isinstance(table, dict):
            raise InputError(f"[{section}] must be a table of key = value pairs, got "
                             f"{table!r}", path=source)
        *parents, leaf = name.split(".")
        for parent in parents:
            table[parent] = dict(table.get(parent) or {})
            table = table[parent]
        table[leaf] = coerced
    return data


def run_config_from_dict(data: dict[str, Any], *, source: str = "<defaults>",
                         overrides: typing.Iterable[tuple[str, Any]] = (),
                         nmpc_overrides: dict[str, Any] | None = None) -> RunConfig:
    """Validate a parsed run configuration, with optional ``section.key`` overrides.

    Parameters
    ----------
    data : dict
        Tables of a TOML run file (``{"circuit": {...}, "nmpc": {...}, ...}``).
    source : str
        File name for error messages.
    overrides : iterable of (str, value)
        ``("section.key", value)`` pairs applied before validation (a scenario's overrides).
    nmpc_overrides : dict, optional
        NMPC settings applied over ``[nmpc]`` (``run_case(nmpc=...)``, the CLI).

    Returns
    -------
    RunConfig

    Raises
    ------
    InputError
        Unknown table or key, a table that is not a table, a wrong type, a non-physical value
        or a failed cross-field check; the message names ``source`` and the key.
    """
    if not isinstance(data, dict):
        raise InputError("a run configuration is a set of [tables]", path=source)
    unknown = [k for k in data if k not in SECTIONS]
    if unknown:
        raise InputError(f"unknown section [{unknown[0]}]; valid sections: "
                         f"{', '.join(SECTIONS)}", path=source)
    for name, table in data.items():
        if not isinstance(table, dict):
            raise InputError(f"[{name}] must be a table of key = value pairs, got "
                             f"{name} = {table!r}", path=source)
    data = _apply_overrides(data, overrides, source)
    if nmpc_overrides:
        data["nmpc"] = {**data.get("nmpc", {}), **nmpc_overrides}

    def table(name: str):
        return validate_section(SECTIONS[name].model, data.get(name, {}), source=source,
                                section=name)

    circuit = table("circuit")
    ctrl_circuit = validate_section(CircuitParams, {**circuit.model_dump(),
                                                    **data.get("controller_circuit", {})},
                                    source=source, section="controller_circuit")
    return RunConfig(circuit=circuit, actuators=table("actuators"),
                     controller_circuit=ctrl_circuit, nmpc=table("nmpc"), optimum=table("optimum"),
                     pi=table("pi"),
                     pi_tuned=table("pi_tuned"),
                     rule_based=table("rule_based"), simulation=table("simulation"),
                     forecast=table("forecast"),
                     estimator=ekf_settings(data.get("estimator", {}), source=source),
                     vehicle=table("vehicle"), source=source)


def load_run_config(path: str | Path | None = None, *, nmpc_overrides: dict | None = None,
                    overrides: typing.Iterable[tuple[str, Any]] = ()) -> RunConfig:
    """Read and validate a run configuration file (the defaults when ``path`` is None).

    Parameters
    ----------
    path : path, optional
        A run configuration TOML; None gives the defaults of every table.
    nmpc_overrides : dict, optional
        ``[nmpc]`` fields over the file's (see :func:`run_config_from_dict`).
    overrides : iterable of (str, value)
        ``("section.key", value)`` pairs over the file's, typed by the schema.

    Returns
    -------
    RunConfig
        The validated configuration.

    Raises
    ------
    InputError
        Unreadable TOML, an unknown table or key, a wrong type or a non-physical value,
        naming the file and the key.
    """
    data: dict[str, Any] = read_toml(path) if path is not None else {}
    source = str(path) if path is not None else "<defaults>"
    return run_config_from_dict(data, source=source, overrides=overrides,
                                nmpc_overrides=nmpc_overrides)


def run_config_from_text(text: str | None, *, source: str = "<run config>",
                         overrides: typing.Iterable[tuple[str, Any]] = (),
                         nmpc_overrides: dict | None = None) -> RunConfig:
    """Validate run-configuration TOML text (a study ships the file's content to workers).

    Parameters
    ----------
    text : str or None
        TOML text; None or empty gives the defaults.
    source : str
        Name of the text's origin in error messages (the file name).
    overrides : iterable of (str, value)
        ``("section.key", value)`` pairs over the text's.
    nmpc_overrides : dict, optional
        ``[nmpc]`` fields over the text's.

    Returns
    -------
    RunConfig
        The validated configuration.
    """
    try:
        data = tomllib.loads(text) if text else {}
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"not valid TOML: {err}", path=source) from None
    return run_config_from_dict(data, source=source, overrides=overrides,
                                nmpc_overrides=nmpc_overrides)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {v!r}")


def _describe_field(info) -> str:
    extra = info.json_schema_extra or {}
    bits = [b for b in (extra.get("unit"), extra.get("source")) if b and b != "-"]
    doc = " ".join((info.description or "").split())
    if len(doc) > 110:
        doc = doc[:107].rsplit(" ", 1)[0] + " ..."
    return "; ".join([*bits, doc]) if doc else "; ".join(bits)


def _toml_table(name: str, obj: ParamsBase, lines: list[str], *, doc: str = "") -> None:
    lines.append("")
    lines.append(f"[{name}]" + (f"  # {doc}" if doc else ""))
    nested = []
    for field_name, info in type(obj).model_fields.items():
        value = getattr(obj, field_name)
        if isinstance(value, ParamsBase):
            nested.append((field_name, value, info))
            continue
        lines.append(f"# {_describe_field(info)}")
        if value is None:
            lines.append(f"# {field_name} =   (unset: see above)")
        else:
            lines.append(f"{field_name} = {_toml_value(value)}")
    for field_name, value, info in nested:
        _toml_table(f"{name}.{field_name}", value, lines, doc=info.description or "")


def run_config_toml(config: RunConfig | None = None, *, header: str = "") -> str:
    """A complete run-configuration TOML of ``config``: every table of :data:`SECTIONS`, every
    key with its value, and its unit, source and meaning as a comment above it.

    Loadable with :func:`load_run_config` (``truckcool params --toml > run.toml``).
    ``[controller_circuit]`` is written empty: it holds only the keys in which the controller's
    model differs from the plant's.

    Parameters
    ----------
    config : RunConfig, optional
        The configuration to write (default: the defaults).
    header : str
        Comment text put at the top.

    Returns
    -------
    str
        The TOML text.
    """
    config = config or RunConfig()
    lines = [f"# {h}" for h in header.splitlines()] if header else []
    for name, sec in SECTIONS.items():
        if name == "controller_circuit":
            lines += ["", f"[{name}]  # {sec.doc}",
                      "# e.g. r_aux_cl_k_per_w = 9.0e-4   (the plant keeps [circuit]'s value)"]
            differs = {k: v for k, v in config.controller_circuit.model_dump().items()
                       if v != getattr(config.circuit, k)}
            lines += [f"{k} = {_toml_value(v)}" for k, v in differs.items()]
            continue
        _toml_table(name, getattr(config, name), lines, doc=sec.doc)
    return "\n".join(lines).lstrip("\n") + "\n"
