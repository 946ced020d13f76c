"""Strict reading of small numeric text tables (cycle files, weather files, map files).

Decoding, the CSV dialect (separator, decimal mark) and ISO timestamps are those of
:mod:`truckcool.tabular`. Every problem is a one-line :class:`~truckcool.errors.InputError`
naming the file, the line and what is wrong: an unreadable file, an empty file, a missing or
repeated column, text in a number field, NaN or infinity.
Tolerates a byte-order mark, spaces around fields, blank lines, ``#`` comment lines and a
unit line whose first field starts with ``c`` (VECTO style, e.g. ``c [m],[km/h],[%],[s]``) or
with ``[``.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from truckcool.errors import InputError
from truckcool.tabular import (
    Dialect,
    apply_mapping,
    dialect_hint,
    is_time_column,
    iso_error,
    iso_seconds,
    missing_message,
    read_text,
    sniff_dialect,
    split_fields,
)


@dataclass(frozen=True)
class Table:
    """Columns of a numeric table, with the file line of every row (for error messages)."""

    path: Path
    header: tuple[str, ...]
    columns: dict[str, np.ndarray]
    lines: np.ndarray  # 1-based file line number of each row
    header_line: int = 1
    hint: str = ""  # the dialect the file seems to have, if not the one read (for errors)

    def __len__(self) -> int:
        return len(self.lines)

    def line_of(self, row: int) -> int:
        """File line (1-based) of data row ``row`` (0-based)."""
        return int(self.lines[row])


def _is_skippable(first_field: str) -> bool:
    f = first_field.strip().lower()
    return f.startswith("#") or f.startswith("[") or (f.startswith("c") and not f.startswith("c_"))


def read_table(path: str | Path, dialect: Dialect | None = None,
               mapping: dict[str, str] | None = None) -> Table:
    """Read a numeric table with a header line (dialect detected, see :mod:`truckcool.tabular`).

    Parameters
    ----------
    path : str or Path
        The file.
    dialect : truckcool.tabular.Dialect, optional
        Separator, decimal mark, encoding; what is not given is detected.
    mapping : dict, optional
        Source column name -> name to read it as (``{"Speed": "v_kmh"}``).

    A ``time``/``timestamp`` column of ISO 8601 date-times is read as ``t_s`` (seconds from the
    first row).

    Returns
    -------
    Table
        The header, every column as floats by its header name, the file line of each data
        row and of the header, and the dialect hint for later errors.

    Raises
    ------
    InputError
        If the file is missing, empty, has no data row, a row of the wrong width, or a field
        that is not a finite number (with the dialect the file seems to have, if another).
    """
    path = Path(path)
    text, encoding = read_text(path, dialect.encoding if dialect else None)
    used = sniff_dialect(text, dialect, encoding)
    hint = dialect_hint(text, used)
    all_lines = text.splitlines()
    header: tuple[str, ...] | None = None
    header_line = 1
    for lineno, raw in enumerate(all_lines, start=1):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#"):
            continue
        header = tuple(f.strip() for f in raw.split(used.sep))
        header_line = lineno
        if any(not h for h in header):
            raise InputError(f"empty column name in the header{hint}", path=path, line=lineno)
        header = tuple(apply_mapping(header, mapping, path))
        seen: dict[str, str] = {}
        for h in header:
            if h.lower() in seen:
                raise InputError(f"column '{h}' appears twice in the header (as "
                                 f"'{seen[h.lower()]}'); keep one", path=path, line=lineno)
            seen[h.lower()] = h
        break
    if header is None:
        raise InputError("empty file (no header line)", path=path)
    numeric_start = frozenset("0123456789-+.")
    body = [(i, raw) for i, raw in enumerate(all_lines[header_line:], start=header_line + 1)
            if raw[:1] in numeric_start
            or (raw.strip() and not _is_skippable(raw.split(used.sep, 1)[0]))]
    if not body:
        raise InputError("no data rows after the header", path=path)
    lines = np.fromiter((i for i, _ in body), dtype=int, count=len(body))
    times = [j for j, h in enumerate(header) if is_time_column(h)]
    if times and not any(h.lower() == "t_s" for h in header):
        data = _strict_rows(path, header, body, used, hint, iso_column=times[0])
        header = tuple("t_s" if j == times[0] else h for j, h in enumerate(header))
    else:
        try:
            # fast path (C parser); any problem is located by the strict per-line pass
            data = pd.read_csv(io.StringIO("\n".join(raw for _, raw in body)), header=None,
                               dtype=float, skipinitialspace=True, sep=used.sep,
                               decimal=used.decimal).to_numpy()
            if data.shape[1] != len(header) or not bool(np.isfinite(data).all()):
                data = None
        except (ValueError, pd.errors.ParserError):
            data = None
        if data is None:
            data = _strict_rows(path, header, body, used, hint)
    return Table(path=path, header=header,
                 columns={h: data[:, j].copy() for j, h in enumerate(header)},
                 lines=lines, header_line=header_line, hint=hint)


def _strict_rows(path: Path, header: tuple[str, ...], body: list[tuple[int, str]],
                 dialect: Dialect, hint: str, iso_column: int | None = None) -> np.ndarray:
    rows = []
    stamps = []
    for lineno, raw in body:
        fields = split_fields(raw, dialect)
        if len(fields) != len(header):
            raise InputError(f"{len(fields)} fields, the header has {len(header)}{hint}",
                             path=path, line=lineno)
        values = []
        for j, (name, field) in enumerate(zip(header, fields, strict=True)):
            if j == iso_column:
                stamps.append(raw.split(dialect.sep)[j])
                values.append(0.0)
                continue
            try:
                value = float(field)
            except ValueError:
                raise InputError(f"column '{name}': '{field}' is not a number{hint}",
                                 path=path, line=lineno) from None
            if not math.isfinite(value):
                raise InputError(f"column '{name}': '{field}' is not a finite number",
                                 path=path, line=lineno)
            values.append(value)
        rows.append(values)
    data = np.asarray(rows, dtype=float)
    if iso_column is not None:
        data[:, iso_column] = iso_seconds(stamps, iso_error(path, header[iso_column],
                                                            lambda r: body[r][0]))
    return data


def pick_column(table: Table, aliases: tuple[str, ...], what: str) -> np.ndarray:
    """The column whose name matches one of ``aliases`` (case-insensitive) or an error.

    Two columns that both match (``<v>`` and ``v_kmh``) are refused: which one is meant is
    not for the reader to guess.
    """
    wanted = {a.lower() for a in aliases}
    found = [h for h in table.header if h.lower() in wanted]  # in header order
    if len(found) > 1:
        raise InputError(f"columns '{found[0]}' and '{found[1]}' both give {what}; keep one",
                         path=table.path, line=table.header_line)
    if found:
        return table.columns[found[0]]
    raise InputError(f"missing column {what} (expected one of: {', '.join(aliases)}; found: "
                     f"{', '.join(table.header)}){table.hint}", path=table.path,
                     line=table.header_line)


def pick_columns(table: Table, names: tuple[str, ...]) -> tuple[np.ndarray, ...]:
    """The columns ``names`` (exact names, case-insensitive); every missing one named in one
    message.

    Parameters
    ----------
    table : Table
        The table read by :func:`read_table`.
    names : tuple of str
        The column names wanted.

    Returns
    -------
    tuple of numpy.ndarray
        The columns, in the order of ``names``.

    Raises
    ------
    InputError
        Missing columns (all named at once, with the header found), or two header names
        equal but for case.
    """
    lower = {h.lower() for h in table.header}
    missing = [n for n in names if n.lower() not in lower]
    if missing:
        raise InputError(missing_message(missing, table.header) + table.hint, path=table.path,
                         line=table.header_line)
    return tuple(pick_column(table, (n,), n) for n in names)


def has_column(table: Table, aliases: tuple[str, ...]) -> bool:
    """Whether one of ``aliases`` names a column."""
    lower = {h.lower() for h in table.header}
    return any(a.lower() in lower for a in aliases)


def first_bad(mask: np.ndarray) -> int | None:
    """Index of the first True of a boolean array, or None."""
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None
