"""Strict reading of small numeric text tables (cycle files, map files).

Every problem is a one-line :class:`~truckcool.errors.InputError` naming the file, the line and
what is wrong: an unreadable file, an empty file, a missing or repeated column, text in a number
field, NaN or infinity.
Tolerates a UTF-8 byte-order mark, spaces around fields, blank lines, ``#`` comment lines and a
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


@dataclass(frozen=True)
class Table:
    """Columns of a numeric table, with the file line of every row (for error messages)."""

    path: Path
    header: tuple[str, ...]
    columns: dict[str, np.ndarray]
    lines: np.ndarray  # 1-based file line number of each row
    header_line: int = 1

    def __len__(self) -> int:
        return len(self.lines)

    def line_of(self, row: int) -> int:
        """File line (1-based) of data row ``row`` (0-based)."""
        return int(self.lines[row])


def _is_skippable(first_field: str) -> bool:
    f = first_field.strip().lower()
    return f.startswith("#") or f.startswith("[") or (f.startswith("c") and not f.startswith("c_"))


def read_table(path: str | Path) -> Table:
    """Read a comma-separated numeric table with a header line.

    Raises
    ------
    InputError
        If the file is missing, empty, has no data row, a row of the wrong width, or a field
        that is not a finite number.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise InputError("file not found", path=path) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a file", path=path) from None
    except OSError as err:  # permissions, a device, ...
        raise InputError(f"cannot read the file ({err.strerror or type(err).__name__})",
                         path=path) from None
    except UnicodeDecodeError as err:
        raise InputError(f"not a UTF-8 text file ({err.reason})", path=path) from None
    all_lines = text.splitlines()
    header: tuple[str, ...] | None = None
    header_line = 1
    for lineno, raw in enumerate(all_lines, start=1):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#"):
            continue
        header = tuple(f.strip() for f in raw.split(","))
        header_line = lineno
        if any(not h for h in header):
            raise InputError("empty column name in the header", path=path, line=lineno)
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
            or (raw.strip() and not _is_skippable(raw.split(",", 1)[0]))]
    if not body:
        raise InputError("no data rows after the header", path=path)
    lines = np.fromiter((i for i, _ in body), dtype=int, count=len(body))
    try:
        # fast path (C parser); any problem is located by the strict per-line pass below
        data = pd.read_csv(io.StringIO("\n".join(raw for _, raw in body)), header=None,
                           dtype=float, skipinitialspace=True).to_numpy()
        ok = data.shape[1] == len(header) and bool(np.isfinite(data).all())
    except (ValueError, pd.errors.ParserError):
        ok = False
    if not ok:
        data = _strict_rows(path, header, body)
    return Table(path=path, header=header,
                 columns={h: data[:, j].copy() for j, h in enumerate(header)},
                 lines=lines, header_line=header_line)


def _strict_rows(path: Path, header: tuple[str, ...], body: list[tuple[int, str]]) -> np.ndarray:
    rows = []
    for lineno, raw in body:
        fields = [f.strip() for f in raw.split(",")]
        if len(fields) != len(header):
            raise InputError(f"{len(fields)} fields, the header has {len(header)}",
                             path=path, line=lineno)
        values = []
        for name, field in zip(header, fields, strict=True):
            try:
                value = float(field)
            except ValueError:
                raise InputError(f"column '{name}': '{field}' is not a number",
                                 path=path, line=lineno) from None
            if not math.isfinite(value):
                raise InputError(f"column '{name}': '{field}' is not a finite number",
                                 path=path, line=lineno)
            values.append(value)
        rows.append(values)
    return np.asarray(rows, dtype=float)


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
                     f"{', '.join(table.header)})", path=table.path, line=table.header_line)


def has_column(table: Table, aliases: tuple[str, ...]) -> bool:
    """Whether one of ``aliases`` names a column."""
    lower = {h.lower() for h in table.header}
    return any(a.lower() in lower for a in aliases)


def first_bad(mask: np.ndarray) -> int | None:
    """Index of the first True of a boolean array, or None."""
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None
