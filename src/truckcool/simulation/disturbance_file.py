"""Measured or logged disturbances as the input of a run (``simulate --disturbances FILE``).

A disturbance file has the columns ``truckcool disturbances`` writes (Parquet or CSV): ``t_s``
at 1 Hz from 0 and the five measured disturbances of Eq. 31, ``q_loss_m_w`` (per motor, W),
``q_loss_aux_w`` (W), ``v_kmh``, ``mdot_oil_kg_s`` and ``t_amb_c`` (degC; optional: a constant
``--ambient`` fills it). ``s_m`` (distance, m) is optional and, when present, gives the
distance-based figures (e_CS); without it the distance is the integral of ``v_kmh``. Any other
column is kept (numbers where it holds only numbers; the route forecast, for instance, needs
``grade_pct``, ``gear`` and ``soc``, which the file has when ``truckcool disturbances`` wrote
it). Columns may carry any unit suffix of :mod:`truckcool.tabular` (``q_loss_aux_kw``,
``t_amb_k``, ``v_m_s``), a ``time``/``timestamp`` column of ISO date-times gives ``t_s``, and
the CSV dialect (``;``, decimal commas, cp1252) is detected or given.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from truckcool.control.base import DISTURBANCE_NAMES
from truckcool.errors import InputError
from truckcool.params import check_ambient_series
from truckcool.tabular import QUANTITIES, Dialect, canonical_frame, read_frame


def read_disturbances(path: str | Path, ambient_c: float | None = None, *,
                      dialect: Dialect | None = None) -> pd.DataFrame:
    """Read and check a disturbance file (see the module doc).

    Parameters
    ----------
    path : path
        ``.parquet`` or ``.csv`` file.
    ambient_c : float, optional
        Constant ambient temperature, degC, for a file without ``t_amb_c``. A file with its own
        ``t_amb_c`` and a different ``ambient_c`` is refused (which one would be meant?).
    dialect : truckcool.tabular.Dialect, optional
        Separator, decimal mark, encoding of a CSV file (else detected).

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
    frame = read_frame(path, dialect)
    need = ["t_s", *(c for c in DISTURBANCE_NAMES if c != "t_amb_c")]
    df = canonical_frame(frame, QUANTITIES)
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise InputError(f"missing column(s) {', '.join(missing)}; a disturbance file needs "
                         f"t_s, {', '.join(DISTURBANCE_NAMES)} (t_amb_c optional; any unit "
                         f"suffix of truckcool.tabular){frame.hint}", path=path)
    if "t_amb_c" in df.columns:
        if ambient_c is not None and not np.allclose(df["t_amb_c"].to_numpy(float), ambient_c):
            raise InputError(f"the file has its own t_amb_c column; drop --ambient "
                             f"{ambient_c:g} (or the column)", path=path)
    elif ambient_c is None:
        raise InputError("no t_amb_c column: give the ambient temperature (--ambient)",
                         path=path)
    else:
        df = df.assign(t_amb_c=float(ambient_c))
    t = df["t_s"].to_numpy()
    if len(t) < 2 or t[0] != 0.0 or not np.allclose(np.diff(t), 1.0):
        raise InputError("t_s must run 0, 1, 2, ... s (1 Hz, at least 2 rows); resample the "
                         "log to 1 s first", path=path)
    check_ambient_series(df["t_amb_c"].to_numpy(), what="column 't_amb_c':", path=path,
                         line_of=frame.line)
    if (df["v_kmh"] < 0).any() or (df["q_loss_aux_w"] < 0).any() or (df["q_loss_m_w"] < 0).any():
        raise InputError("negative speed or heat load: v_kmh, q_loss_m_w and q_loss_aux_w "
                         "must be >= 0", path=path)
    df.attrs["cycle"] = str(df.attrs.get("cycle") or path.stem)
    return df.reset_index(drop=True)
