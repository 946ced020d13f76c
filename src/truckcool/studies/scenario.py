"""One scenario of a study: what is simulated, its identity and the fingerprint of its inputs.

A :class:`Scenario` is the *specification* of a run (cycle, ambient, controller, NMPC overrides,
optional truncation). Its :attr:`~Scenario.scenario_id` depends on the specification only, so a
changed parameter file or a new package version maps to the same slot on disk and is recomputed
there. The :func:`fingerprint` additionally covers everything else the result depends on: the
parameter file's content, the cycle file's content, the package version and the package's
*code and shipped data* (:func:`code_fingerprint`): under an editable install the version stays
the same across edits, so without the code hash a physics change would silently reuse results
computed by the old physics.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from truckcool.errors import InputError
from truckcool.estimation.ekf import ESTIMATOR_KINDS
from truckcool.params import check_ambient_c
from truckcool.simulation.config import (
    CONTROLLER_KINDS,
    SECTIONS,
    OverrideValue,
    coerce_override,
    run_config_from_dict,
)

ControllerName = str
CONTROLLERS: tuple[ControllerName, ...] = CONTROLLER_KINDS


NMPC_OVERRIDE_KEYS = ("ts_s", "prediction_horizon", "control_horizon", "k1", "k2", "t_ref_c",
                      "offset_free", "prediction_substeps")
"""NMPC settings a study may vary (the ``nmpc`` overrides of ``simulation.run_case``)."""

PARAM_SECTIONS: tuple[str, ...] = tuple(k for k in SECTIONS if k != "nmpc")
"""Run-configuration tables a scenario may override key by key (``"circuit.m_oil_kg"``,
``"vehicle.m_payload_kg"``, ``"estimator.sensors.noise_std_k"``): every table of the one schema
(:data:`truckcool.simulation.config.SECTIONS`) but ``[nmpc]``, which has its own field. A
``circuit`` override changes the plant and with it the controller's model, unless
``controller_circuit`` pins that key (model-mismatch studies)."""


def _canonical_json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _sha256(data: bytes | str) -> str:
    if isinstance(data, str):
        data = data.encode()
    return hashlib.sha256(data).hexdigest()


def package_version() -> str:
    """The installed truckcool version (part of every fingerprint).

    Returns
    -------
    str
        The version string (``unknown`` when it cannot be determined).
    """
    try:
        return version("truckcool")
    except PackageNotFoundError:  # running from a source tree without metadata
        return "unknown"


PACKAGE_DIR = Path(__file__).resolve().parents[1]
"""The ``truckcool`` package directory whose code and data :func:`code_fingerprint` hashes."""


@cache
def code_fingerprint(package_dir: Path = PACKAGE_DIR) -> str:
    """SHA-256 over the package's source and shipped data, once per process.

    Every ``*.py`` file under ``package_dir`` and every file under ``package_dir/data``, sorted
    by relative path; each contributes its relative path and content, so a renamed or moved
    module changes the hash too. Byte-compiled caches are not read.
    """
    files = set(package_dir.rglob("*.py"))
    data_dir = package_dir / "data"
    if data_dir.is_dir():
        files |= {p for p in data_dir.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    h = hashlib.sha256()
    for rel, path in sorted((p.relative_to(package_dir).as_posix(), p) for p in files):
        content = path.read_bytes()
        h.update(f"{rel}\0{len(content)}\0".encode())
        h.update(content)
    return h.hexdigest()


@dataclass(frozen=True)
class Scenario:
    """Specification of one closed-loop run.

    Attributes
    ----------
    cycle : str
        Cycle name as ``simulation.run_case`` knows it (``selv-like``, ``vecto-long-haul``, ...).
    ambient_c : float
        Constant ambient temperature, degC.
    controller : str
        One of :data:`truckcool.simulation.config.CONTROLLER_KINDS`.
        Controller under test.
    nmpc : tuple of (str, float)
        NMPC overrides (keys from :data:`NMPC_OVERRIDE_KEYS`), sorted by key; empty means the
        paper's Table 8 configuration. Must be empty for ``rb`` and ``pi``.
    duration_s : float or None
        Truncate the cycle to this many seconds (smoke runs, tests); ``None`` runs it whole.
    params : tuple of (str, float)
        Parameter overrides ``("section.key", value)`` sorted by key, applied on top of the
        study's run configuration (sections in :data:`PARAM_SECTIONS`): the per-scenario hook
        of parameter-uncertainty and model-mismatch studies. Empty by default.
    estimator : {"none", "ekf"}
        State estimator between plant and controller (``run_case(estimator=...)``).
    label : str
        Display name in tables (``T3``, ``K1=50 K2=0.02``); not part of the identity.
    """

    cycle: str
    ambient_c: float
    controller: ControllerName
    nmpc: tuple[tuple[str, float], ...] = ()
    duration_s: float | None = None
    params: tuple[tuple[str, OverrideValue], ...] = ()
    estimator: str = "none"
    label: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise InputError(f"unknown controller '{self.controller}'; valid: "
                             f"{', '.join(CONTROLLERS)}")
        check_ambient_c(self.ambient_c)
        if self.duration_s is not None and not (math.isfinite(self.duration_s)
                                                and self.duration_s > 0):
            raise InputError(f"duration {self.duration_s} s must be a positive number of seconds")
        keys = [k for k, _ in self.nmpc]
        if keys != sorted(set(keys)):
            raise InputError(f"NMPC overrides must be unique and sorted by key, got {keys}")
        unknown = [k for k in keys if k not in NMPC_OVERRIDE_KEYS]
        if unknown:
            raise InputError(f"unknown NMPC setting '{unknown[0]}'; valid: "
                             f"{', '.join(NMPC_OVERRIDE_KEYS)}")
        if self.nmpc and self.controller not in ("nmpc", "optimum"):  # the optimum solves [nmpc]
            raise InputError(f"NMPC overrides given for controller '{self.controller}'")
        if self.estimator not in ESTIMATOR_KINDS:
            raise InputError(f"unknown estimator '{self.estimator}'; valid: "
                             f"{', '.join(ESTIMATOR_KINDS)}")
        self._check_params()

    def _check_params(self) -> None:
        keys = [k for k, _ in self.params]
        if keys != sorted(set(keys)):
            raise InputError(f"parameter overrides must be unique and sorted, got {keys}")
        for key, _ in self.params:
            if key.partition(".")[0] not in PARAM_SECTIONS:
                raise InputError(f"parameter override '{key}': write section.key with section "
                                 f"one of {', '.join(PARAM_SECTIONS)}")
        # the one schema: names (with a did-you-mean), types, bounds and cross-field checks
        run_config_from_dict({}, source=f"scenario {self.cycle} {self.controller}",
                             overrides=self.params)

    @classmethod
    def make(cls, cycle: str, ambient_c: float, controller: str, *,
             nmpc: dict[str, float] | None = None, duration_s: float | None = None,
             params: dict[str, Any] | None = None, estimator: str = "none",
             label: str = "") -> Scenario:
        """Build a scenario from plain values (``nmpc`` and ``params`` as dicts).

        ``params`` values take the type of their field in the run-configuration schema (an
        integer field such as ``actuators.fan_sets`` keeps an integer).
        """
        overrides = tuple(sorted((str(k), float(v)) for k, v in (nmpc or {}).items()))
        pars = tuple(sorted((str(k), coerce_override(str(k), v))
                            for k, v in (params or {}).items()))
        return cls(cycle=cycle, ambient_c=float(ambient_c), controller=controller,  # type: ignore[arg-type]
                   nmpc=overrides, duration_s=None if duration_s is None else float(duration_s),
                   params=pars, estimator=estimator, label=label)

    def spec(self) -> dict[str, Any]:
        """JSON-safe specification (identity fields only)."""
        spec = {"cycle": self.cycle, "ambient_c": self.ambient_c,
                "controller": self.controller, "nmpc": dict(self.nmpc),
                "duration_s": self.duration_s, "params": dict(self.params)}
        if self.estimator != "none":  # absent by default: earlier studies keep their ids
            spec["estimator"] = self.estimator
        return spec

    @classmethod
    def from_spec(cls, spec: dict[str, Any], label: str = "") -> Scenario:
        """Inverse of :meth:`spec`."""
        return cls.make(spec["cycle"], spec["ambient_c"], spec["controller"],
                        nmpc=spec.get("nmpc") or None, duration_s=spec.get("duration_s"),
                        params=spec.get("params") or None,
                        estimator=spec.get("estimator", "none"), label=label)

    def nmpc_overrides(self) -> dict[str, float | int] | None:
        """Overrides in the types ``run_case`` expects (horizons as int), or ``None``."""
        if not self.nmpc:
            return None
        ints = {"prediction_horizon", "control_horizon", "prediction_substeps"}
        flags = {"offset_free"}
        return {k: int(v) if k in ints else bool(v) if k in flags else v for k, v in self.nmpc}

    @property
    def scenario_id(self) -> str:
        """Readable, filesystem-safe and unique: ``selv-like_40C_nmpc_<10 hex of the spec>``."""
        digest = _sha256(_canonical_json(self.spec()))[:10]
        name = re.sub(r"[^A-Za-z0-9.-]+", "-", Path(self.cycle).stem)  # a path: its stem
        return f"{name}_{self.ambient_c:g}C_{self.controller}_{digest}"

    def estimated_cost(self) -> float:
        """Relative run time, for longest-first submission (a heuristic, not a prediction).

        NMPC dominates (one NLP per sample, cost ~ horizon / sample time); the feedback
        controllers cost about the plant integration only.
        """
        if self.controller != "nmpc":
            base = 1.0
        else:
            o = dict(self.nmpc)
            ts_s = o.get("ts_s", 10.0)
            horizon = o.get("prediction_horizon", 12.0)
            base = 10.0 * (10.0 / ts_s) * (horizon / 12.0)
        return base * (self.duration_s if self.duration_s is not None else 1e5)


@dataclass(frozen=True)
class ScenarioInputs:
    """What a scenario's result depends on besides its spec, resolved once per study.

    Attributes
    ----------
    params_text : str or None
        Content of the parameter TOML file (``None``: the package defaults).
    params_name : str
        File name the content came from (the worker recreates it under that name).
    cycle_file : tuple of (str, bytes) or None
        ``(file name, content)`` of the cycle file, ``None`` for generated cycles.
    version : str
        Package version.
    """

    params_text: str | None
    params_name: str
    cycle_file: tuple[str, bytes] | None
    version: str


def fingerprint(scenario: Scenario, inputs: ScenarioInputs) -> str:
    """SHA-256 of everything a scenario's result depends on.

    The scenario spec (with its parameter overrides), the run configuration's content, the
    package version, the package's code and shipped data (:func:`code_fingerprint` of the
    code running this process, the same code the local workers import) and the cycle file's
    content.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    inputs : ScenarioInputs
        Its file contents (run configuration, cycle file).

    Returns
    -------
    str
        64 hex digits.
    """
    parts = {
        "spec": scenario.spec(),
        "params_sha256": None if inputs.params_text is None else _sha256(inputs.params_text),
        "version": inputs.version,
        "code_sha256": code_fingerprint(),
        "cycle_sha256": (f"generated:{scenario.cycle}" if inputs.cycle_file is None
                         else _sha256(inputs.cycle_file[1])),
    }
    return _sha256(_canonical_json(parts))
