"""Measured or logged disturbances as the input of a run (``simulate --disturbances FILE``).

A disturbance file has the columns ``truckcool disturbances`` writes (Parquet or CSV): ``t_s``
at 1 Hz from 0 and the five measured disturbances of Eq. 31, ``q_loss_m_w`` (per motor, W),
``q_loss_aux_w`` (W), ``v_kmh``, ``mdot_oil_kg_s`` and ``t_amb_c`` (degC; optional: a
constant ``--ambient`` fills it). ``s_m`` (distance, m) is optional and, when present, gives
the distance-based figures (e_CS); without it the distance is the integral of ``v_kmh``. Any
other column is kept (the route forecast, for instance, needs ``grade_pct``, ``gear`` and
``soc``, which the file has when ``truckcool disturbances`` wrote it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from truckcool.control.base import DISTURBANCE_NAMES
from truckcool.errors import InputError
from truckcool.params import AMBIENT_RANGE_C


def read_disturbances(path: str | Path, ambient_c: float | None = None) -> pd.DataFrame:
    """Read and check a disturbance file (see the module doc).

    Parameters
    ----------
    path : path
        ``.parquet`` or ``.csv`` file.
    ambient_c : float, optional
        Constant ambient temperature, degC, for a file without ``t_amb_c``. A file with its own
        ``t_amb_c`` and a different ``ambient_c`` is refused (which one would be meant?).

    Returns
    -------
    pandas.DataFrame
        With ``attrs["cycle"]`` the file's stem (or the name ``truckcool disturbances`` stored).

    Raises
    ------
    InputError
        Unreadable file, missing columns (all named at once), a time column that is not 1 Hz
        from 0, a missing or non-numeric value (with its line), an ambient outside the model's
        range.
    """
    path = Path(path)
    try:
        df = pd.read_parquet(path) if path.suffix.lower() == ".parquet" else pd.read_csv(path)
    except FileNotFoundError:
        raise InputError("disturbance file not found", path=path) from None
    except (OSError, ValueError, pd.errors.ParserError) as err:
        msg = " ".join(str(err).split())
        raise InputError(f"cannot read the disturbance file ({msg}); write Parquet or a "
                         "comma-separated CSV with a header line", path=path) from None
    need = ["t_s", *(c for c in DISTURBANCE_NAMES if c != "t_amb_c")]
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise InputError(f"missing column(s) {', '.join(missing)}; a disturbance file needs "
                         f"t_s, {', '.join(DISTURBANCE_NAMES)} (t_amb_c optional)", path=path)
    if "t_amb_c" in df.columns:
        if ambient_c is not None and not np.allclose(df["t_amb_c"].to_numpy(float), ambient_c):
            raise InputError(f"the file has its own t_amb_c column; drop --ambient "
                             f"{ambient_c:g} (or the column)", path=path)
    elif ambient_c is None:
        raise InputError("no t_amb_c column: give the ambient temperature (--ambient)",
                         path=path)
    else:
        df = df.assign(t_amb_c=float(ambient_c))
    csv_line = 2 if path.suffix.lower() != ".parquet" else None
    for col in ("t_s", *DISTURBANCE_NAMES, *(["s_m"] if "s_m" in df.columns else [])):
        values = pd.to_numeric(df[col], errors="coerce").to_numpy(float)
        bad = ~np.isfinite(values)
        if bad.any():
            row = int(np.argmax(bad))
            raise InputError(f"{col} in row {row + 1} is missing or not a number "
                             f"({df[col].iloc[row]!r})", path=path,
                             line=None if csv_line is None else row + csv_line)
        df[col] = values
    t = df["t_s"].to_numpy()
    if len(t) < 2 or t[0] != 0.0 or not np.allclose(np.diff(t), 1.0):
        raise InputError("t_s must run 0, 1, 2, ... s (1 Hz, at least 2 rows); resample the "
                         "log to 1 s first", path=path)
    lo, hi = AMBIENT_RANGE_C
    amb = df["t_amb_c"].to_numpy()
    if amb.min() < lo or amb.max() > hi:
        raise InputError(f"t_amb_c spans {amb.min():g}..{amb.max():g} degC, outside the "
                         f"model's {lo:g}..{hi:g} degC", path=path)
    if (df["v_kmh"] < 0).any() or (df["q_loss_aux_w"] < 0).any() or (df["q_loss_m_w"] < 0).any():
        raise InputError("negative speed or heat load: v_kmh, q_loss_m_w and q_loss_aux_w "
                         "must be >= 0", path=path)
    df.attrs["cycle"] = str(df.attrs.get("cycle") or path.stem)
    return df.reset_index(drop=True)
