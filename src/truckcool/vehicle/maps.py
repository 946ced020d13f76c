"""Component data files: motor and inverter loss maps, torque limits, fuel-cell auxiliary heat.

Formats (CSV, ``#`` comment lines allowed, see the shipped files in ``truckcool/data``):

* loss maps: ``n_m_rpm,m_m_nm,p_loss_w``, one row per grid point, speed-major (all torques of the
  first speed, then the next speed), both axes strictly increasing, a full rectangular grid;
* torque limits: ``n_m_rpm,m_max_nm,m_min_nm`` with ``m_max >= 0 >= m_min``;
* fuel-cell auxiliary heat: ``p_fc_net_w,q_aux_heat_w`` (per fuel-cell system).

Validation refuses, with a one-line :class:`~truckcool.errors.InputError` naming file, line and
problem: a missing column, text, NaN, a non-monotonic axis, a hole in the grid, a negative loss
(efficiency > 1) and a limit of the wrong sign. Outside a map's range values are held at the edge.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

# the strict table reader is the cycles package's (the layer below the vehicle: a legal import)
from truckcool.cycles.table import Table, first_bad, pick_columns, read_table
from truckcool.errors import InputError

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
"""The package's data folder with the shipped surrogates (see :mod:`.surrogates`)."""
MOTOR_LOSS_FILE = "motor_loss_map.csv"
INVERTER_LOSS_FILE = "inverter_loss_map.csv"
TORQUE_LIMITS_FILE = "motor_torque_limits.csv"
FC_AUX_HEAT_FILE = "fc_aux_heat.csv"


def _fail(table: Table, row: int, message: str) -> None:
    raise InputError(message, path=table.path, line=table.line_of(row))


def _check(table: Table, mask: np.ndarray, message: str) -> None:
    row = first_bad(mask)
    if row is not None:
        _fail(table, row, message)


@dataclass(frozen=True)
class LossMap:
    """A loss map over (speed, torque) with bilinear interpolation, values held at the edges."""

    path: Path
    n_rpm: np.ndarray
    m_nm: np.ndarray
    loss_w: np.ndarray  # shape (len(n_rpm), len(m_nm))

    def __call__(self, n_rpm, m_nm) -> np.ndarray:
        """Loss (W) at operating points (broadcast arrays of rpm and Nm)."""
        n = np.clip(np.abs(np.asarray(n_rpm, float)), self.n_rpm[0], self.n_rpm[-1])
        m = np.clip(np.asarray(m_nm, float), self.m_nm[0], self.m_nm[-1])
        n, m = np.broadcast_arrays(n, m)
        i = np.clip(np.searchsorted(self.n_rpm, n, side="right") - 1, 0, len(self.n_rpm) - 2)
        k = np.clip(np.searchsorted(self.m_nm, m, side="right") - 1, 0, len(self.m_nm) - 2)
        tn = (n - self.n_rpm[i]) / (self.n_rpm[i + 1] - self.n_rpm[i])
        tm = (m - self.m_nm[k]) / (self.m_nm[k + 1] - self.m_nm[k])
        z = self.loss_w
        return ((1 - tn) * (1 - tm) * z[i, k] + tn * (1 - tm) * z[i + 1, k]
                + (1 - tn) * tm * z[i, k + 1] + tn * tm * z[i + 1, k + 1])

    def efficiency(self, n_rpm, m_nm) -> np.ndarray:
        """Efficiency (motoring: P_mech/(P_mech+loss); generating: ``(|P|-loss)/|P|``); NaN at P=0."""
        p = np.asarray(m_nm, float) * np.asarray(n_rpm, float) * np.pi / 30.0
        loss = self(n_rpm, m_nm)
        with np.errstate(divide="ignore", invalid="ignore"):
            eta = np.where(p > 0, p / (p + loss), (np.abs(p) - loss) / np.abs(p))
        return np.where(p != 0, eta, np.nan)


def read_loss_map(path: str | Path) -> LossMap:
    """Read and validate a loss map file (see module docstring).

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.

    Returns
    -------
    LossMap
        The validated data.

    Raises
    ------
    InputError
        Naming the file, the line and the problem.
    """
    t = read_table(path)
    n, m, loss = pick_columns(t, ("n_m_rpm", "m_m_nm", "p_loss_w"))
    _check(t, loss < 0, "negative loss: efficiency > 1")
    _check(t, n < 0, "negative speed on the speed axis")
    dn = np.diff(n)
    _check(t, np.concatenate([[False], dn < 0]), "non-monotonic speed axis (speed decreases)")
    starts = np.flatnonzero(np.concatenate([[True], dn > 0]))
    n_axis = n[starts]
    first = m[starts[0]: starts[1] if len(starts) > 1 else len(m)]
    if len(first) < 2 or len(n_axis) < 2:
        raise InputError("a loss map needs at least 2 speeds and 2 torques", path=t.path)
    _check(t, np.concatenate([[False], np.diff(first) <= 0]),
           "non-monotonic torque axis (torque must increase within a speed)")
    ends = np.append(starts[1:], len(n))
    for a, b in zip(starts, ends, strict=True):
        block = m[a:b]
        if len(block) != len(first) or not np.array_equal(block, first):
            bad = np.flatnonzero(np.diff(block) <= 0)
            if bad.size:
                _fail(t, a + int(bad[0]) + 1, "non-monotonic torque axis (torque must "
                      "increase within a speed)")
            row = a + min(len(block), len(first)) - 1
            for r in range(min(len(block), len(first))):
                if block[r] != first[r]:
                    row = a + r
                    break
            _fail(t, row, f"hole in the grid: speed {n[a]:g} rpm has {len(block)} torque "
                          f"values, not the {len(first)} of the first speed")
    return LossMap(path=t.path, n_rpm=n_axis, m_nm=first,
                   loss_w=loss.reshape(len(n_axis), len(first)))


@dataclass(frozen=True)
class TorqueLimits:
    """Drive and recuperation torque limits of one motor over speed."""

    path: Path
    n_rpm: np.ndarray
    max_nm: np.ndarray
    min_nm: np.ndarray

    def m_max_nm(self, n_rpm):
        """Drive limit (Nm, >= 0) at speed(s) n (rpm)."""
        return np.interp(np.abs(n_rpm), self.n_rpm, self.max_nm)

    def m_min_nm(self, n_rpm):
        """Recuperation limit (Nm, <= 0) at speed(s) n (rpm)."""
        return np.interp(np.abs(n_rpm), self.n_rpm, self.min_nm)


def read_torque_limits(path: str | Path) -> TorqueLimits:
    """Read and validate a torque-limit file (``n_m_rpm,m_max_nm,m_min_nm``).

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.

    Returns
    -------
    TorqueLimits
        The validated data.

    Raises
    ------
    InputError
        Naming the file, the line and the problem.
    """
    t = read_table(path)
    n, hi, lo = pick_columns(t, ("n_m_rpm", "m_max_nm", "m_min_nm"))
    _check(t, np.concatenate([[False], np.diff(n) <= 0]), "non-monotonic speed axis")
    _check(t, hi < 0, "negative drive limit m_max_nm")
    _check(t, lo > 0, "positive recuperation limit m_min_nm (must be <= 0)")
    return TorqueLimits(path=t.path, n_rpm=n, max_nm=hi, min_nm=lo)


@dataclass(frozen=True)
class FcAuxHeat:
    """Auxiliary heat of one fuel-cell system over its net power."""

    path: Path
    p_fc_w: np.ndarray
    q_w: np.ndarray

    def __call__(self, p_fc_w):
        """Heat (W) at net power(s) (W), held at the ends."""
        return np.interp(p_fc_w, self.p_fc_w, self.q_w)


def read_fc_aux_heat(path: str | Path) -> FcAuxHeat:
    """Read and validate a fuel-cell auxiliary heat curve (``p_fc_net_w,q_aux_heat_w``).

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.

    Returns
    -------
    FcAuxHeat
        The validated data.

    Raises
    ------
    InputError
        Naming the file, the line and the problem.
    """
    t = read_table(path)
    p, q = pick_columns(t, ("p_fc_net_w", "q_aux_heat_w"))
    _check(t, np.concatenate([[False], np.diff(p) <= 0]), "non-monotonic power axis")
    _check(t, p < 0, "negative fuel-cell power")
    _check(t, q < 0, "negative heat")
    _check(t, q > p + 1e-9, "auxiliary heat above the net power: efficiency > 1 is impossible "
           "for the auxiliaries' share")
    return FcAuxHeat(path=t.path, p_fc_w=p, q_w=q)


@lru_cache(maxsize=16)
def _read_once(kind: str, path: str, mtime_ns: int):
    # keyed on the modification time too: an edited file is read again
    reader = {"loss": read_loss_map, "limits": read_torque_limits, "fc": read_fc_aux_heat}[kind]
    data = reader(path)
    for value in vars(data).values():  # shared between callers: make the arrays read-only
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    return data


def _cached(kind: str, path: Path):
    try:
        mtime = path.stat().st_mtime_ns
    except FileNotFoundError:
        raise InputError("file not found", path=path) from None
    return _read_once(kind, str(path), mtime)


def load_motor_loss_map(path: str | Path | None = None) -> LossMap:
    """The motor loss map (per motor): a user's file, or the shipped surrogate.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        A motor loss map file of the documented format (default: the shipped surrogate).

    Returns
    -------
    LossMap
        The validated data.
    """
    return _cached("loss", Path(path or DATA_DIR / MOTOR_LOSS_FILE))


def load_inverter_loss_map(path: str | Path | None = None) -> LossMap:
    """The SiC inverter loss map (per inverter): a user's file, or the shipped surrogate.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        A inverter loss map file of the documented format (default: the shipped surrogate).

    Returns
    -------
    LossMap
        The validated data.
    """
    return _cached("loss", Path(path or DATA_DIR / INVERTER_LOSS_FILE))


def load_torque_limits(path: str | Path | None = None) -> TorqueLimits:
    """The motor torque limits (per motor): a user's file, or the shipped surrogate.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        A torque-limit file of the documented format (default: the shipped surrogate).

    Returns
    -------
    TorqueLimits
        The validated data.
    """
    return _cached("limits", Path(path or DATA_DIR / TORQUE_LIMITS_FILE))


def load_fc_aux_heat(path: str | Path | None = None) -> FcAuxHeat:
    """The fuel-cell auxiliary heat curve (per unit): a user's file, or the shipped surrogate.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        A fuel-cell auxiliary heat file of the documented format (default: the shipped surrogate).

    Returns
    -------
    FcAuxHeat
        The validated data.
    """
    return _cached("fc", Path(path or DATA_DIR / FC_AUX_HEAT_FILE))
