"""Test-bench campaign files: the documented format, reading with checks, writing.

Format
------
A campaign is a table with one row per sample (CSV with a header line, or Parquet). Column
names are ``<quantity>_<unit>``; the unit is part of the name and values are converted on
reading. Leading CSV lines starting with ``#`` are comments (provenance); blank cells, ``nan``
and ``NA`` are missing values.

=================  ========  ================  ==========================================
quantity           required  dimension         meaning
=================  ========  ================  ==========================================
``t``              yes       time              time since the start (or ``time`` ISO)
``t_cl1``          yes       temperature       coolant temperature T_cl1 (measured)
``t_m``            yes       temperature       motor winding temperature T_M
``t_oil``          yes       temperature       motor oil temperature T_oil
``t_aux``          no        temperature       auxiliaries temperature (initial state)
``t_cl2``          no        temperature       radiator coolant temperature (initial)
``q_loss_m``       yes [1]   power             loss of ONE motor (both are equal)
``q_loss_aux``     yes [2]   power             total heat of the auxiliaries
``m_m``            no        torque            torque of one motor (operating point)
``q_loss_inv``     no        power             loss of both inverters
``q_loss_fc_aux``  no        power             auxiliary heat of both fuel cells
``p_fc``           no        power             net power of all fuel-cell systems
``v``              yes       speed             vehicle / roller speed
``n_m``            one of    rotational speed  motor speed (gives the oil flow, Eq. 23)
``mdot_oil``       the two   mass flow         oil flow of one motor's pump
``t_amb``          yes       temperature       ambient (test-cell) temperature
``n_fan``          yes       rotational speed  radiator fan speed
``n_pump``         yes       rotational speed  coolant pump speed
=================  ========  ================  ==========================================

The unit suffixes of each dimension and their conversions are those of every truckcool file,
listed once in :mod:`truckcool.tabular` (``t_cl1_k``, ``q_loss_m_kw``, ``v_m_s``, ``t_min``...);
so are the CSV dialects (``;`` separators, decimal commas, cp1252, detected or given with
``--sep``/``--decimal``/``--encoding``) and the column mapping.

[1] or computed from the operating point ``n_m_rpm`` + ``m_m_nm``; [2] or computed as
inverters + fuel-cell auxiliaries from the columns above (:mod:`.sources`).

So the canonical header is ``t_s, t_cl1_c, t_m_c, t_oil_c, [t_aux_c, t_cl2_c,] q_loss_m_w,
q_loss_aux_w, v_kmh, n_m_rpm | mdot_oil_kg_s, t_amb_c, n_fan_rpm, n_pump_rpm``; other columns
are ignored. Files with other names are read through a column mapping ``{"Coolant T":
"t_cl1_c"}`` (CLI ``--map "Coolant T=t_cl1_c"`` or a TOML file with a ``[columns]`` table).

Checks (each failure is a one-line :class:`~truckcool.errors.InputError` naming the file, the
column and the row; for CSV the row is the file's line number): a required column missing; a
column whose unit does not parse (``t_cl1_f``) or that appears twice (every missing column is
named in one message); a value that is not a
number; missing values in a run longer than ``MAX_GAP_SAMPLES`` (shorter interior runs are
filled linearly, runs at the start or the end are refused); time not strictly increasing or
not on a uniform step (a gap); a temperature outside -40..200 degC (the ambient:
outside :data:`truckcool.params.AMBIENT_RANGE_C`, -40..60 degC); a negative speed, flow or
loss; fewer than two rows.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
import pandas as pd

from truckcool import tabular
from truckcool.errors import InputError
from truckcool.fileio import atomic_path
from truckcool.identification.sources import derive_heat_loads
from truckcool.params import AMBIENT_RANGE_C

MAX_GAP_SAMPLES = 3
"""Longest run of missing samples in a column that is filled by linear interpolation."""
T_MIN_C, T_MAX_C = -40.0, 200.0
"""Plausible range of every temperature channel, degC."""
STEP_TOLERANCE = 0.01
"""Relative deviation of a time step from the first one above which the time base has a gap."""

_QUANTITIES = ("t", "t_cl1", "t_m", "t_oil", "t_aux", "t_cl2", "q_loss_m", "q_loss_aux", "m_m",
               "q_loss_inv", "q_loss_fc_aux", "p_fc", "v", "n_m", "mdot_oil", "t_amb", "n_fan",
               "n_pump")
"""The quantities of a campaign; their unit suffixes are those of :mod:`truckcool.tabular`."""
_REQUIRED = ("t", "t_cl1", "t_m", "t_oil", "v", "t_amb", "n_fan", "n_pump")
_NON_NEGATIVE = ("q_loss_m", "q_loss_aux", "q_loss_inv", "q_loss_fc_aux", "p_fc", "v",
                 "mdot_oil", "n_fan", "n_pump")
_TEMPERATURES = ("t_cl1", "t_m", "t_oil", "t_aux", "t_cl2", "t_amb")


@dataclass(frozen=True)
class Campaign:
    """A test-bench record on a uniform time base, canonical units (s, degC, W, km/h, kg/s, rpm).

    ``t_aux_c`` and ``t_cl2_c`` are ``None`` when the file has no such sensor; they only set
    the initial state of the unmeasured nodes.
    """

    t_s: np.ndarray
    t_cl1_c: np.ndarray
    t_m_c: np.ndarray
    t_oil_c: np.ndarray
    q_loss_m_w: np.ndarray
    q_loss_aux_w: np.ndarray
    v_kmh: np.ndarray
    mdot_oil_kg_s: np.ndarray
    t_amb_c: np.ndarray
    n_fan_rpm: np.ndarray
    n_pump_rpm: np.ndarray
    t_aux_c: np.ndarray | None = None
    t_cl2_c: np.ndarray | None = None
    source: str = "<memory>"

    @property
    def n_samples(self) -> int:
        """Number of samples (rows) of the campaign."""
        return int(self.t_s.size)

    @property
    def dt_s(self) -> float:
        """Sample interval, s."""
        return float(self.t_s[1] - self.t_s[0])

    def inputs(self) -> np.ndarray:
        """Model inputs, shape (N, 7), in the order of Eq. 31 (``truckcool.thermal.INPUT_NAMES``)."""
        return np.column_stack([self.q_loss_m_w, self.q_loss_aux_w, self.v_kmh,
                                self.mdot_oil_kg_s, self.t_amb_c, self.n_fan_rpm,
                                self.n_pump_rpm])

    def measured(self) -> np.ndarray:
        """Measured temperatures, shape (N, 3): [T_cl1, T_M, T_oil], degC."""
        return np.column_stack([self.t_cl1_c, self.t_m_c, self.t_oil_c])

    def slice(self, start: int, stop: int) -> Campaign:
        """Samples ``start:stop`` (time kept, not shifted)."""
        data = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "source"}
        return replace(self, **{k: (None if v is None else v[start:stop]) for k, v in data.items()})

    def to_frame(self) -> pd.DataFrame:
        """The campaign as a table with canonical column names (the file format)."""
        cols = {"t_s": self.t_s, "t_cl1_c": self.t_cl1_c, "t_m_c": self.t_m_c,
                "t_oil_c": self.t_oil_c}
        if self.t_aux_c is not None:
            cols["t_aux_c"] = self.t_aux_c
        if self.t_cl2_c is not None:
            cols["t_cl2_c"] = self.t_cl2_c
        cols.update(q_loss_m_w=self.q_loss_m_w, q_loss_aux_w=self.q_loss_aux_w, v_kmh=self.v_kmh,
                    mdot_oil_kg_s=self.mdot_oil_kg_s, t_amb_c=self.t_amb_c,
                    n_fan_rpm=self.n_fan_rpm, n_pump_rpm=self.n_pump_rpm)
        return pd.DataFrame(cols)


def parse_column_name(name: str) -> tuple[str, str] | None:
    """``(quantity, unit)`` of a campaign column name, ``None`` for an unrelated column.

    Raises ``ValueError`` when the name starts with a known quantity but its unit is unknown
    (:func:`truckcool.tabular.parse_column_name` on the campaign's quantities).
    """
    return tabular.parse_column_name(name, _QUANTITIES)


def check_mapping(mapping: dict[str, str], source: str) -> None:
    """Refuse a mapping target that is not a campaign column (``quantity_unit``)."""
    tabular.check_mapping_targets(mapping, source, _QUANTITIES, extra=tabular.TIME_COLUMNS,
                                  what="campaign column")


def parse_mapping(items: list[str] | tuple[str, ...], source: str = "--map") -> dict[str, str]:
    """``["Coolant T=t_cl1_c", ...]`` -> ``{"Coolant T": "t_cl1_c"}`` (targets checked)."""
    return tabular.parse_mapping(items, source, check_mapping)


def load_mapping(path: str | Path) -> dict[str, str]:
    """Column mapping from a TOML file with a ``[columns]`` table: ``"Coolant T" = "t_cl1_c"``."""
    return tabular.load_mapping(path, check_mapping)


def read_campaign(path: str | Path, mapping: dict[str, str] | None = None, *,
                  components=None, dialect: tabular.Dialect | None = None) -> Campaign:
    """Read and check a campaign file (CSV or Parquet), see the module docstring for the format.

    Parameters
    ----------
    path : str or Path
        The file; ``.parquet``/``.pq`` is read as Parquet, anything else as CSV.
    mapping : dict, optional
        Source column name -> canonical name with unit (``{"Coolant T": "t_cl1_c"}``).
    components : truckcool.vehicle.ComponentData, optional
        Maps for heat loads computed from their sources (:mod:`.sources`); default shipped.
    dialect : truckcool.tabular.Dialect, optional
        Separator, decimal mark, encoding of a CSV file (else detected).

    Returns
    -------
    Campaign
        Values converted to canonical units; the oil flow computed from ``n_m_rpm`` with
        Eq. 23 when the file gives the motor speed.

    Raises
    ------
    InputError
        One line naming the file, the column and the row of the first problem found.
    """
    path = Path(path)
    if path.is_dir() and path.suffix.lower() not in tabular.PARQUET_SUFFIXES:
        raise InputError("is a folder, not a file", path=path)  # a Parquet dataset folder is ok
    frame = tabular.read_frame(path, dialect, mapping)
    raw = frame.data
    header_line = frame.first_line - 1 if frame.first_line else None
    found: dict[str, tuple[str, str]] = {}
    for col in raw.columns:
        try:
            parsed = parse_column_name(col)
        except ValueError as err:
            raise InputError(str(err), path=path, line=header_line) from None
        if parsed is None:
            continue
        if parsed[0] in found:
            raise InputError(f"columns '{found[parsed[0]][0]}' and '{col}' both give "
                             f"{parsed[0]}; keep one", path=path)
        found[parsed[0]] = (col, parsed[1])
    missing = [f"'{tabular.canonical_name(q)}' (quantity {q}, units "
               f"{', '.join(tabular.units_of(q))})" for q in _REQUIRED if q not in found]
    if "n_m" not in found and "mdot_oil" not in found:
        missing.append("'n_m_rpm' (motor speed) or 'mdot_oil_kg_s' (oil flow of one motor)")
    if missing:
        word = "column" if len(missing) == 1 else "columns"
        raise InputError(f"required {word} {'; '.join(missing)} "
                         f"{'is' if len(missing) == 1 else 'are'} missing; use --map for other "
                         f"names{frame.hint}", path=path)
    if len(raw) < 2:
        raise InputError("the table needs at least two rows of data", path=path)

    row_word, first_row = ("line", frame.first_line) if frame.first_line else ("row", 1)
    values = {q: _numeric(frame, col) for q, (col, _) in found.items()}
    for q, (col, unit) in found.items():
        converted = tabular.to_canonical(values[q], q, unit)
        bad = np.flatnonzero(~np.isfinite(converted))
        if bad.size:  # e.g. 1e308 kW: finite as written, infinite in W
            i = int(bad[0])
            raise InputError(f"column '{col}': value {values[q][i]:.6g} is out of range "
                             f"({row_word} {first_row + i})", path=path)
        values[q] = converted
        _check_range(path, q, col, values[q], first_row, row_word)
    t = values["t"]
    _check_time(path, found["t"][0], t, first_row, row_word)

    if "mdot_oil" in values:
        mdot_oil = values["mdot_oil"]
    else:
        from truckcool.actuators import oil_mass_flow_kg_s  # Eq. 23, the model's own relation
        mdot_oil = np.asarray(oil_mass_flow_kg_s(values["n_m"]), float)
    q_loss_m, q_loss_aux = derive_heat_loads(values, path, components)
    return Campaign(
        t_s=t, t_cl1_c=values["t_cl1"], t_m_c=values["t_m"], t_oil_c=values["t_oil"],
        q_loss_m_w=q_loss_m, q_loss_aux_w=q_loss_aux, v_kmh=values["v"],
        mdot_oil_kg_s=np.asarray(mdot_oil, float), t_amb_c=values["t_amb"],
        n_fan_rpm=values["n_fan"], n_pump_rpm=values["n_pump"],
        t_aux_c=values.get("t_aux"), t_cl2_c=values.get("t_cl2"), source=str(path))


def _numeric(frame: tabular.Frame, name: str) -> np.ndarray:
    """Column ``name`` as floats, short interior runs of missing values filled linearly."""
    nums = tabular.numeric(frame, name, allow_missing=True)
    path = frame.path
    nan = np.isnan(nums)
    if not nan.any():
        return nums
    # Runs of missing values: fill short interior ones, refuse the rest.
    edges = np.diff(np.concatenate([[0], nan.astype(int), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    for a, b in zip(starts, stops, strict=True):
        if b - a > MAX_GAP_SAMPLES or a == 0 or b == nums.size:
            where = "at the start" if a == 0 else "at the end" if b == nums.size else "inside"
            raise InputError(f"column '{name}': {b - a} missing value(s) {where} of the record "
                             f"from {frame.where(int(a))} (at most {MAX_GAP_SAMPLES} "
                             f"interior samples in a row are filled)", path=path)
    idx = np.arange(nums.size)
    nums[nan] = np.interp(idx[nan], idx[~nan], nums[~nan])
    return nums


def _check_range(path, quantity: str, name: str, v: np.ndarray, first_row: int,
                 row_word: str) -> None:
    if quantity in _TEMPERATURES:
        # the ambient has the narrower range of the model's property fits (params.AMBIENT_RANGE_C)
        lo, hi = AMBIENT_RANGE_C if quantity == "t_amb" else (T_MIN_C, T_MAX_C)
        bad = np.flatnonzero((v < lo) | (v > hi))
        if bad.size:
            i = int(bad[0])
            raise InputError(f"column '{name}': {v[i]:.6g} degC is outside {lo:g}..{hi:g}"
                             f" degC ({row_word} {first_row + i}); check the unit", path=path)
    elif quantity in _NON_NEGATIVE:
        bad = np.flatnonzero(v < 0)
        if bad.size:
            i = int(bad[0])
            raise InputError(f"column '{name}': negative value {v[i]:.6g} ({row_word} "
                             f"{first_row + i})", path=path)


def _check_time(path, name: str, t: np.ndarray, first_row: int, row_word: str) -> None:
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise InputError(f"column '{name}': time is not increasing ({t[i]:.6g} s after "
                         f"{t[i - 1]:.6g} s, {row_word} {first_row + i})", path=path)
    step = dt[0]
    bad = np.flatnonzero(np.abs(dt - step) > STEP_TOLERANCE * step)
    if bad.size:
        i = int(bad[0]) + 1
        raise InputError(f"column '{name}': gap in the time base ({dt[i - 1]:.6g} s step where "
                         f"the record steps {step:.6g} s, {row_word} {first_row + i}); resample "
                         f"to a uniform step", path=path)


def write_campaign(campaign: Campaign, path: str | Path, *, comment: str = "") -> Path:
    """Write ``campaign`` in the documented format, atomically (temp file, then rename).

    ``.parquet`` writes Parquet; anything else CSV, with ``comment`` as leading ``#`` lines.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frame = campaign.to_frame()
    with atomic_path(path) as tmp:
        if path.suffix.lower() in (".parquet", ".pq"):
            frame.to_parquet(tmp, index=False)
        else:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                for line in comment.splitlines():
                    fh.write(f"# {line}\n")
                frame.to_csv(fh, index=False, float_format="%.10g")
    return path


__all__ = ["Campaign", "read_campaign", "write_campaign", "parse_mapping", "load_mapping",
           "parse_column_name", "MAX_GAP_SAMPLES", "T_MIN_C", "T_MAX_C"]
