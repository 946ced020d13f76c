"""Reading tables of unit-suffixed columns: text decoding, CSV dialects, ISO time, unit suffixes.

The one owner of how truckcool reads a CSV (or Parquet) table of named columns, used by every
reader of such files: cycle files and component maps (:mod:`truckcool.cycles.table`), weather
files (:mod:`truckcool.cycles.weather`), bench campaigns
(:mod:`truckcool.identification.dataformat`), disturbance files
(:mod:`truckcool.simulation.disturbance_file`) and forecast files
(:class:`truckcool.forecast.kinds.FileForecast`). Each reader keeps its own format checks.

Dialect
-------
Encoding, separator and decimal mark are detected unless given (:class:`Dialect`, CLI
``--encoding``, ``--sep``, ``--decimal``): the text is UTF-8 (with or without a byte-order mark;
UTF-16 with one, Excel's "Unicode Text"), else Windows-1252 (German Excel's "CSV
(Trennzeichen-getrennt)": a ``°`` is byte 0xB0), else Latin-1; the separator is the one of ``,``
``;`` tab that the header line holds most often; the decimal mark is ``,`` when the separator is
not ``,`` and the numbers look like ``1,5``. A parse that fails names the dialect the file seems
to have (:func:`dialect_hint`).

Time
----
A column ``time`` or ``timestamp`` of ISO 8601 date-times (``2026-07-01T08:00:00``,
``2026-07-01 08:00:00.5``) is read as ``t_s``, seconds from its first row
(:func:`iso_seconds`).

Unit suffixes
-------------
Column names are ``<quantity>_<unit>``; the unit is converted on reading to the canonical one
(the first of its row). The same suffixes hold in every file format:

=================  ===============================  ======================================
dimension          suffixes (first = canonical)     conversion to the canonical unit
=================  ===============================  ======================================
time               ``s``, ``min``, ``h``            x1, x60, x3600
distance           ``m``, ``km``                    x1, x1000
speed              ``kmh``, ``m_s`` (alias ``ms``)  x1, x3.6
grade              ``pct``                          percent
temperature        ``c``, ``k``                     x1, -273.15
power, heat flow   ``w``, ``kw``                    x1, x1000
torque             ``nm``                           N m
rotational speed   ``rpm``                          1/min
mass flow          ``kg_s``                         kg/s
=================  ===============================  ======================================

The quantities (:data:`QUANTITIES`) and their dimension: ``t``, ``lead``, ``stop`` (time);
``s`` (distance); ``v`` (speed); ``grade``; ``t_amb``, ``t_cl1``, ``t_cl2``, ``t_m``,
``t_oil``, ``t_aux`` (temperature); ``q_loss_m``, ``q_loss_aux``, ``q_loss_inv``,
``q_loss_fc_aux``, ``p_fc`` (power); ``m_m`` (torque); ``n_m``, ``n_fan``, ``n_pump``
(rotational speed); ``mdot_oil`` (mass flow). So ``v_m_s`` and ``v_ms`` both mean m/s,
``t_amb_k`` kelvin and ``q_loss_aux_kw`` kilowatts, in a cycle, bench, disturbance or forecast
file alike.

Column mapping
--------------
Files with other column names are read through a mapping ``{"Coolant T": "t_cl1_c"}`` (CLI
``--map "Coolant T=t_cl1_c"`` or a TOML file with a ``[columns]`` table):
:func:`parse_mapping`, :func:`load_mapping`, :func:`apply_mapping`.
"""

from __future__ import annotations

import io
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from truckcool.errors import InputError

SEPARATORS = (",", ";", "\t")
"""Separators :func:`sniff_dialect` chooses among."""
DECIMALS = (".", ",")
ENCODINGS = ("utf-8-sig", "cp1252", "latin-1")
"""Tried in this order when no encoding is given (``utf-8-sig`` also reads UTF-8 without BOM)."""
TIME_COLUMNS = ("time", "timestamp")
"""Column names read as ISO 8601 date-times (-> ``t_s``, seconds from the first row)."""
PARQUET_SUFFIXES = (".parquet", ".pq")

_SEP_NAMES = {",": "comma", ";": "semicolon", "\t": "tab"}
_SEP_FLAG = {",": "','", ";": "';'", "\t": "'\\t'"}

_TIME = {"s": (1.0, 0.0), "min": (60.0, 0.0), "h": (3600.0, 0.0)}
_TEMP = {"c": (1.0, 0.0), "k": (1.0, -273.15)}
_POWER = {"w": (1.0, 0.0), "kw": (1000.0, 0.0)}
UNITS: dict[str, dict[str, tuple[float, float]]] = {
    "time": _TIME,
    "distance": {"m": (1.0, 0.0), "km": (1000.0, 0.0)},
    "speed": {"kmh": (1.0, 0.0), "m_s": (3.6, 0.0), "ms": (3.6, 0.0)},
    "grade": {"pct": (1.0, 0.0)},
    "temperature": _TEMP,
    "power": _POWER,
    "torque": {"nm": (1.0, 0.0)},
    "rotational speed": {"rpm": (1.0, 0.0)},
    "mass flow": {"kg_s": (1.0, 0.0)},
}
"""Dimension -> {unit suffix: (factor, offset)}: canonical value = factor * value + offset."""

QUANTITIES: dict[str, str] = {
    "t": "time", "lead": "time", "stop": "time", "s": "distance", "v": "speed",
    "grade": "grade",
    "t_amb": "temperature", "t_cl1": "temperature", "t_cl2": "temperature",
    "t_m": "temperature", "t_oil": "temperature", "t_aux": "temperature",
    "q_loss_m": "power", "q_loss_aux": "power", "q_loss_inv": "power",
    "q_loss_fc_aux": "power", "p_fc": "power",
    "m_m": "torque", "n_m": "rotational speed", "n_fan": "rotational speed",
    "n_pump": "rotational speed", "mdot_oil": "mass flow",
}
"""Quantity -> dimension (its units in :data:`UNITS`)."""


def units_of(quantity: str) -> dict[str, tuple[float, float]]:
    """The unit suffixes of ``quantity`` (first = canonical) and their conversions.

    Parameters
    ----------
    quantity : str
        A quantity of :data:`QUANTITIES`, e.g. ``t_amb`` or ``v``.

    Returns
    -------
    dict of str to tuple of (float, float)
        ``{unit suffix: (factor, offset)}`` of its dimension (:data:`UNITS`): canonical value
        = factor * value + offset.

    Raises
    ------
    KeyError
        When ``quantity`` is not in :data:`QUANTITIES`.
    """
    return UNITS[QUANTITIES[quantity]]


def canonical_name(quantity: str) -> str:
    """``quantity_<canonical unit>``, e.g. ``v_kmh``, ``t_amb_c``.

    Parameters
    ----------
    quantity : str
        A quantity of :data:`QUANTITIES`.

    Returns
    -------
    str
        The column name of ``quantity`` in its canonical unit (the first of its row).
    """
    return f"{quantity}_{next(iter(units_of(quantity)))}"


def parse_column_name(name: str, quantities: Iterable[str] = QUANTITIES) -> tuple[str, str] | None:
    """``(quantity, unit)`` of a unit-suffixed column name, ``None`` for an unrelated column.

    Parameters
    ----------
    name : str
        A column name such as ``t_cl1_c`` or ``v_m_s``.
    quantities : iterable of str
        The quantities of the format being read (default: all of :data:`QUANTITIES`).

    Returns
    -------
    tuple of (str, str) or None
        ``(quantity, unit suffix)``; ``None`` when the name starts with none of
        ``quantities`` followed by ``_``, or its suffix is longer than any unit of the
        quantity (another column sharing the prefix, ``t_coolant_in_c``).

    Raises
    ------
    ValueError
        When the name starts with a known quantity but its unit is unknown (``t_cl1_f``).
    """
    for quantity in sorted(quantities, key=len, reverse=True):
        if not name.startswith(quantity + "_"):
            continue
        unit = name[len(quantity) + 1:]
        units = units_of(quantity)
        if unit in units:
            return quantity, unit
        # A unit-shaped suffix (as many tokens as a valid unit) is a unit we do not know;
        # anything longer is another column that merely shares the prefix (t_coolant_in_c).
        if unit.count("_") in {u.count("_") for u in units}:
            raise ValueError(f"unit '{unit}' of column '{name}' does not parse; "
                             f"valid units of {quantity}: {', '.join(units)}")
    return None


def to_canonical(values: np.ndarray, quantity: str, unit: str) -> np.ndarray:
    """``values`` in ``unit`` converted to the canonical unit of ``quantity``.

    Parameters
    ----------
    values : numpy.ndarray
        Values in ``unit``.
    quantity : str
        A quantity of :data:`QUANTITIES`.
    unit : str
        A unit suffix of ``quantity`` (a key of :func:`units_of`).

    Returns
    -------
    numpy.ndarray
        The values as floats in the canonical unit (factor * value + offset); overflow gives
        ``inf`` without a warning.
    """
    factor, offset = units_of(quantity)[unit]
    if factor == 1.0 and offset == 0.0:
        return np.asarray(values, float)
    with np.errstate(over="ignore", invalid="ignore"):
        return factor * np.asarray(values, float) + offset


def missing_message(missing: Sequence[str], found: Iterable[str], what: str = "column") -> str:
    """One message naming every missing column at once (``missing column(s) a, b; found: ...``).

    Parameters
    ----------
    missing : sequence of str
        The missing names, joined with semicolons.
    found : iterable
        The names that are there, joined with commas (a dash when none).
    what : str
        The word for one item (``column``); an ``s`` is added for more than one.

    Returns
    -------
    str
        ``missing <what> <a; b> (found: <c, d>)``.
    """
    word = what if len(missing) == 1 else what + "s"
    return f"missing {word} {'; '.join(missing)} (found: {', '.join(map(str, found)) or '-'})"


# --- dialect -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Dialect:
    """How a CSV file is written: separator, decimal mark, encoding (None: detected)."""

    sep: str | None = None
    decimal: str | None = None
    encoding: str | None = None

    def __post_init__(self):
        if self.sep is not None and self.sep not in SEPARATORS:
            raise InputError(f"--sep {self.sep!r}: choose one of ',' ';' '\\t' (tab)")
        if self.decimal is not None and self.decimal not in DECIMALS:
            raise InputError(f"--decimal {self.decimal!r}: choose '.' or ','")
        if self.sep is not None and self.sep == self.decimal:
            raise InputError("--sep and --decimal cannot both be ','")
        if self.encoding is not None:
            import codecs

            try:
                codecs.lookup(self.encoding)
            except LookupError:
                raise InputError(f"--encoding {self.encoding!r}: unknown encoding (try utf-8, "
                                 f"cp1252 or latin-1)") from None

    @classmethod
    def from_options(cls, sep: str | None = None, decimal: str | None = None,
                     encoding: str | None = None) -> Dialect | None:
        """The dialect of the CLI options (``\\t`` or ``tab`` for a tab); None if none given."""
        if sep in ("\\t", "tab", "TAB"):
            sep = "\t"
        if sep is None and decimal is None and encoding is None:
            return None
        return cls(sep, decimal, encoding)


def read_text(path: str | Path, encoding: str | None = None) -> tuple[str, str]:
    """The text of ``path`` and the encoding it was read with (see the module doc).

    Parameters
    ----------
    path : str or pathlib.Path
        The file to read.
    encoding : str, optional
        The encoding to decode with (``utf-8`` also strips a byte-order mark); None detects
        it: UTF-16 by its byte-order mark, else the first of :data:`ENCODINGS` that decodes.

    Returns
    -------
    tuple of (str, str)
        The decoded text and the encoding used (``utf-16``, the given one or one of
        :data:`ENCODINGS`).

    Raises
    ------
    InputError
        Missing file, a folder, an unreadable file, text not in the given encoding.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError("file not found", path=path) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a file", path=path) from None
    except OSError as err:  # permissions, a device, ...
        raise InputError(f"cannot read the file ({err.strerror or type(err).__name__})",
                         path=path) from None
    if encoding is None and data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        try:  # Excel's "Unicode Text" (UTF-16 with a byte-order mark, tab-separated)
            return data.decode("utf-16"), "utf-16"
        except UnicodeDecodeError as err:
            raise InputError(f"not a UTF-16 text file ({err.reason})", path=path) from None
    if b"\x00" in data:
        raise InputError("not a text file (it holds NUL bytes; UTF-16 without a byte-order "
                         "mark? save as CSV UTF-8 or pass --encoding utf-16)", path=path)
    if encoding is not None:
        try:
            return data.decode("utf-8-sig" if encoding.lower().replace("_", "-") == "utf-8"
                               else encoding), encoding
        except UnicodeDecodeError as err:
            raise InputError(f"not a {encoding} text file ({err.reason} at byte {err.start}); "
                             f"try --encoding cp1252", path=path) from None
    for enc in ENCODINGS:
        try:
            return data.decode(enc), enc
        except UnicodeDecodeError:
            continue
    raise AssertionError("latin-1 decodes any byte")  # pragma: no cover


def _header_and_data(text: str) -> tuple[str, list[str]]:
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    return (lines[0] if lines else ""), lines[1:6]


_DECIMAL_COMMA = re.compile(r"(?:^|[;\t ])[-+]?\d+,\d+(?:[eE][-+]?\d+)?\s*(?:[;\t]|$)")


def sniff_dialect(text: str, given: Dialect | None = None, encoding: str = "utf-8") -> Dialect:
    """The dialect of ``text``: the given fields, the rest detected (see the module doc).

    Parameters
    ----------
    text : str
        The decoded file text; its first non-blank, non-``#`` line is the header, the next
        five such lines the data looked at for decimal commas.
    given : Dialect, optional
        Fields fixed by the user; None (or a field None) is detected.
    encoding : str
        The encoding to record when ``given`` names none (the one the text was read with).

    Returns
    -------
    Dialect
        Separator, decimal mark and encoding, all set.
    """
    given = given or Dialect()
    header, data = _header_and_data(text)
    sep = given.sep
    if sep is None:
        counts = {s: header.count(s) for s in SEPARATORS}
        sep = max(SEPARATORS, key=lambda s: (counts[s], s == ","))
        if counts[sep] == 0:
            sep = ","
    decimal = given.decimal
    if decimal is None:
        decimal = "," if sep != "," and any(_DECIMAL_COMMA.search(ln) for ln in data) else "."
    return Dialect(sep, decimal, given.encoding or encoding)


def dialect_hint(text: str, used: Dialect) -> str:
    """``"; looks like ...: pass --sep ';' --decimal ','"`` when the data seem written in
    another dialect than ``used``, else ``""`` (appended to a parse error).

    The data lines count too: a header written with commas above rows separated by
    semicolons (hand-edited Excel exports) is recognised by its rows.

    Parameters
    ----------
    text : str
        The decoded file text.
    used : Dialect
        The dialect the text was parsed with.

    Returns
    -------
    str
        The hint naming the likely dialect and the ``--sep``/``--decimal`` flags to pass, or
        ``""`` when the likely separator and decimal mark are the ones used.
    """
    likely = sniff_dialect(text, encoding=used.encoding or "utf-8")
    _, data = _header_and_data(text)
    for sep in (";", "\t"):
        if sep != used.sep and data and all(sep in line for line in data):
            likely = sniff_dialect(text, Dialect(sep=sep), used.encoding or "utf-8")
            break
    if (likely.sep, likely.decimal) == (used.sep, used.decimal):
        return ""
    what = f"{_SEP_NAMES[likely.sep]}-separated" + (" with decimal commas"
                                                     if likely.decimal == "," else "")
    flags = (f"--sep {_SEP_FLAG[likely.sep]}" if likely.sep != used.sep else "") + (
        f" --decimal '{likely.decimal}'" if likely.decimal != used.decimal else "")
    return f"; looks like {what}: pass {flags.strip()}"


def split_fields(line: str, dialect: Dialect) -> list[str]:
    """The stripped fields of one CSV line, decimal commas turned into points.

    Parameters
    ----------
    line : str
        One line of the file.
    dialect : Dialect
        Its dialect; ``sep`` splits the line, ``decimal == ","`` turns every comma of a field
        into a point.

    Returns
    -------
    list of str
        The fields, whitespace stripped.
    """
    fields = [f.strip() for f in line.split(dialect.sep)]
    if dialect.decimal == ",":
        fields = [f.replace(",", ".") for f in fields]
    return fields


# --- ISO time ----------------------------------------------------------------------------

def is_time_column(name: str) -> bool:
    """Whether ``name`` is a column of ISO 8601 timestamps (:data:`TIME_COLUMNS`).

    Parameters
    ----------
    name : str
        A column name; compared stripped and in lower case.

    Returns
    -------
    bool
        True for ``time`` or ``timestamp``.
    """
    return name.strip().lower() in TIME_COLUMNS


def iso_seconds(values: Sequence[str], on_error: Callable[[int, str], Exception]) -> np.ndarray:
    """Seconds since the first row of ISO 8601 date-times (``2026-07-01T08:00:00``).

    ``on_error(row, text)`` makes the exception raised for the first field that is not one.

    Parameters
    ----------
    values : sequence of str
        The cells of the time column, one per row.
    on_error : callable
        ``on_error(row, text) -> Exception`` for the first cell (0-based ``row``, stripped
        ``text``) that does not parse; the exception it returns is raised.

    Returns
    -------
    numpy.ndarray
        Float seconds of each row since the first row, s (time-zone aware stamps are
        compared in UTC); empty for no values.
    """
    text = pd.Series([str(v).strip() for v in values], dtype=object)
    if text.empty:
        return np.zeros(0)
    stamps = pd.to_datetime(text, format="ISO8601", errors="coerce")
    bad = np.flatnonzero(stamps.isna().to_numpy())
    if bad.size:
        raise on_error(int(bad[0]), text.iloc[int(bad[0])])
    if stamps.dt.tz is not None:
        stamps = stamps.dt.tz_convert("UTC")
    return (stamps - stamps.iloc[0]).dt.total_seconds().to_numpy(float)


def iso_error(path, name: str,
              line_of: Callable[[int], int | None]) -> Callable[[int, str], Exception]:
    """The ``on_error`` of :func:`iso_seconds` for column ``name`` of file ``path``.

    Parameters
    ----------
    path : str or pathlib.Path
        The file, named in the error.
    name : str
        The time column, named in the error.
    line_of : callable
        ``line_of(row) -> int or None``: the file line of data row ``row`` (e.g.
        :meth:`Frame.line`).

    Returns
    -------
    callable
        ``make(row, text) -> InputError`` naming the file, its line, the column and the bad
        text.
    """
    def make(row: int, text: str) -> Exception:
        return InputError(f"column '{name}': '{text}' is not an ISO 8601 date-time "
                          f"(2026-07-01T08:00:00); name a column of seconds t_s",
                          path=path, line=line_of(row))
    return make


# --- frames (pandas readers) -------------------------------------------------------------

@dataclass
class Frame:
    """A table read as text: string cells, its dialect, the file line of each row.

    ``first_line`` is the file line of row 0 (CSV) or None (Parquet: rows are counted from 1);
    ``hint`` a :func:`dialect_hint` to append to a parse error.
    """

    path: Path
    data: pd.DataFrame
    first_line: int | None
    dialect: Dialect | None = None
    hint: str = ""

    def where(self, row: int) -> str:
        """``line N`` (CSV) or ``row N`` (Parquet) of data row ``row`` (0-based)."""
        return f"line {self.first_line + row}" if self.first_line else f"row {row + 1}"

    def line(self, row: int) -> int | None:
        """File line of data row ``row`` (CSV) or None."""
        return self.first_line + row if self.first_line else None


def read_frame(path: str | Path, dialect: Dialect | None = None,
               mapping: dict[str, str] | None = None) -> Frame:
    """Read a CSV or Parquet table with a header line; CSV cells as text (see the module doc).

    ``mapping`` renames columns first (:func:`apply_mapping`), so a mapped ``time`` column is
    read as ISO date-times too.

    Leading ``#`` lines of a CSV are comments. A ``time``/``timestamp`` column of ISO
    date-times becomes ``t_s`` (seconds from the first row). Parquet columns keep their types.

    Parameters
    ----------
    path : str or pathlib.Path
        The file; ``.parquet`` or ``.pq`` is read as Parquet, anything else as CSV.
    dialect : Dialect, optional
        The CSV dialect; None (or fields None) detected by :func:`sniff_dialect`. Ignored for
        Parquet.
    mapping : dict of str to str, optional
        ``{source column: new name}`` applied to the header (:func:`apply_mapping`).

    Returns
    -------
    Frame
        The table (CSV cells as stripped text with decimal points, Parquet columns typed),
        the file line of its first data row (None for Parquet), the dialect used and the
        dialect hint.

    Raises
    ------
    InputError
        Missing or unreadable file, a table pandas cannot parse (with a dialect hint).
    """
    path = Path(path)
    if path.suffix.lower() in PARQUET_SUFFIXES:
        if not path.exists():
            raise InputError("file not found", path=path)
        try:
            data = pd.read_parquet(path)
        except Exception as err:  # pyarrow raises many types for a corrupt file
            raise InputError(f"not a readable Parquet file ({type(err).__name__})",
                             path=path) from None
        frame = Frame(path, data, None)
    else:
        text, encoding = read_text(path, dialect.encoding if dialect else None)
        used = sniff_dialect(text, dialect, encoding)
        hint = dialect_hint(text, used)
        lines = text.splitlines()
        n_comment = 0
        for line in lines:
            if not line.startswith("#"):
                break
            n_comment += 1
        try:
            data = pd.read_csv(io.StringIO("\n".join(lines[n_comment:])), sep=used.sep,
                               dtype=str, keep_default_na=False, skipinitialspace=True)
        except (pd.errors.ParserError, pd.errors.EmptyDataError, ValueError) as err:
            raise InputError(f"not a readable CSV table: {str(err).splitlines()[0]}{hint}",
                             path=path) from None
        data.columns = [str(c).strip() for c in data.columns]
        if used.decimal == ",":
            data = data.apply(lambda col: col.str.replace(",", ".", regex=False))
        frame = Frame(path, data, n_comment + 2, used, hint)
    frame.data.columns = apply_mapping(list(map(str, frame.data.columns)), mapping, path)
    times = [c for c in frame.data.columns if is_time_column(str(c))]
    if times and "t_s" not in frame.data.columns:
        col = times[0]
        seconds = iso_seconds(frame.data[col].astype(str).tolist(),
                              iso_error(path, col, frame.line))
        frame.data = frame.data.drop(columns=[col]).assign(t_s=seconds.astype(str)
                                                           if frame.first_line else seconds)
    return frame


def numeric(frame: Frame, name: str, *, allow_missing: bool = False) -> np.ndarray:
    """Column ``name`` of ``frame`` as floats; text that is not a number is an error.

    With ``allow_missing``, blank cells, ``nan``, ``NA``, ``n/a`` and ``null`` are NaN;
    otherwise they are errors too (naming the line or row and the dialect hint).

    Parameters
    ----------
    frame : Frame
        The table read by :func:`read_frame`.
    name : str
        The column.
    allow_missing : bool
        Whether missing cells become NaN instead of an error.

    Returns
    -------
    numpy.ndarray
        The column as floats (NaN only for missing cells with ``allow_missing``).

    Raises
    ------
    InputError
        A cell that is not a finite number (or missing without ``allow_missing``).
    """
    col = frame.data[name]
    text = col.astype(object).where(col.notna(), "").astype(str).str.strip()
    missing = text.str.lower().isin(("", "nan", "na", "n/a", "null", "none"))
    nums = pd.to_numeric(text.where(~missing, "nan"), errors="coerce").to_numpy(float, copy=True)
    bad = np.isnan(nums) & ~missing.to_numpy() | np.isinf(nums)
    if not allow_missing:
        bad |= missing.to_numpy()
    idx = np.flatnonzero(bad)
    if idx.size:
        i = int(idx[0])
        raise InputError(f"column '{name}': value '{text.iloc[i]}' is not a finite number "
                         f"({frame.where(i)}){frame.hint}", path=frame.path)
    return nums


# --- column mapping ----------------------------------------------------------------------

def parse_mapping(items: Iterable[str], source: str = "--map",
                  check: Callable[[dict[str, str], str], None] | None = None) -> dict[str, str]:
    """``["Coolant T=t_cl1_c", ...]`` -> ``{"Coolant T": "t_cl1_c"}``; ``check`` validates the
    targets of the format being read (it raises :class:`InputError`).

    Parameters
    ----------
    items : iterable of str
        ``SOURCE COLUMN=canonical_name`` items; split at the last ``=``, both sides stripped.
    source : str
        Where the items come from, named in an error (the CLI option).
    check : callable, optional
        ``check(mapping, source)`` validating the targets, e.g. a
        :func:`check_mapping_targets` with the format's quantities.

    Returns
    -------
    dict of str to str
        ``{source column: target name}``.

    Raises
    ------
    InputError
        An item without ``=``, or a target ``check`` refuses.
    """
    mapping = {}
    for item in items:
        if "=" not in item:
            raise InputError(f"mapping '{item}' must read 'SOURCE COLUMN=canonical_name'",
                             path=source)
        src, dst = (s.strip() for s in item.rsplit("=", 1))
        mapping[src] = dst
    if check is not None:
        check(mapping, source)
    return mapping


def load_mapping(path: str | Path,
                 check: Callable[[dict[str, str], str], None] | None = None) -> dict[str, str]:
    """Column mapping from a TOML file with a ``[columns]`` table: ``"Coolant T" = "t_cl1_c"``.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file; it holds only the ``[columns]`` table, of string values.
    check : callable, optional
        ``check(mapping, source)`` validating the targets (see :func:`parse_mapping`).

    Returns
    -------
    dict of str to str
        ``{source column: target name}``.

    Raises
    ------
    InputError
        An unreadable file, other tables or keys, a non-string value, a target ``check``
        refuses.
    """
    from truckcool.params import read_toml

    data = read_toml(path)
    table = data.get("columns") if set(data) == {"columns"} else None
    if not isinstance(table, dict) or not all(isinstance(v, str) for v in table.values()):
        raise InputError("expected only a [columns] table of \"source name\" = \"canonical_name\"",
                         path=path)
    if check is not None:
        check(table, str(path))
    return dict(table)


def check_mapping_targets(mapping: dict[str, str], source: str, quantities: Iterable[str],
                          extra: Iterable[str] = (), what: str = "column") -> None:
    """Refuse a mapping target that is no ``quantity_unit`` of ``quantities`` nor in ``extra``.

    Parameters
    ----------
    mapping : dict of str to str
        ``{source column: target name}``.
    source : str
        Where the mapping comes from (CLI option or file), named in the error.
    quantities : iterable of str
        The quantities of the format being read; the first names the example in the error.
    extra : iterable of str
        Other target names the format accepts as they are.
    what : str
        The word for a target in the error (``column``).

    Raises
    ------
    InputError
        A target with an unknown unit or that is no column of the format.
    """
    quantities = tuple(quantities)
    for src, dst in mapping.items():
        if dst in extra:
            continue
        try:
            parsed = parse_column_name(dst, quantities)
        except ValueError as err:
            raise InputError(f"mapping '{src}={dst}': {err}", path=source) from None
        if parsed is None:
            raise InputError(f"mapping '{src}={dst}': '{dst}' is not a {what}; valid "
                             f"quantities: {', '.join(quantities)} (name_unit, e.g. "
                             f"{canonical_name(quantities[0])})", path=source)


def apply_mapping(header: Sequence[str], mapping: dict[str, str] | None, path) -> list[str]:
    """``header`` with the mapped names replaced; a mapped column not in it is an error.

    Parameters
    ----------
    header : sequence of str
        The column names of the file.
    mapping : dict of str to str or None
        ``{source column: new name}``; None or empty leaves the header as it is.
    path : str or pathlib.Path
        The file, named in the error.

    Returns
    -------
    list of str
        The header, mapped names replaced.

    Raises
    ------
    InputError
        A source column of ``mapping`` that is not in ``header``.
    """
    if not mapping:
        return list(header)
    for src in mapping:
        if src not in header:
            raise InputError(f"mapped column '{src}' is not in the file; columns: "
                             f"{', '.join(map(str, header))}", path=path)
    return [mapping.get(h, h) for h in header]


def canonical_frame(frame: Frame, quantities: Iterable[str]) -> pd.DataFrame:
    """The numeric table of ``frame`` with every unit-suffixed column of ``quantities`` in its
    canonical name and unit (``t_amb_k`` -> ``t_amb_c``, ``q_loss_aux_kw`` -> ``q_loss_aux_w``).

    Other columns are kept, as numbers where every cell is one. Two columns giving one
    quantity, an unknown unit and text in a unit-suffixed column are errors.

    Parameters
    ----------
    frame : Frame
        The table read by :func:`read_frame`.
    quantities : iterable of str
        The quantities of the format being read (see :func:`parse_column_name`).

    Returns
    -------
    pandas.DataFrame
        One column per column of ``frame`` (same index and ``attrs``): the unit-suffixed ones
        as floats in canonical name and unit, the others as numbers where every cell is one,
        else unchanged.

    Raises
    ------
    InputError
        An unknown unit, two columns of one quantity, a cell that is not a finite number or
        a value out of range after conversion.
    """
    out = pd.DataFrame(index=frame.data.index)
    given: dict[str, str] = {}
    for col in map(str, frame.data.columns):
        try:
            parsed = parse_column_name(col, quantities)
        except ValueError as err:
            raise InputError(str(err), path=frame.path) from None
        if parsed is None:
            values = frame.data[col]
            nums = pd.to_numeric(values, errors="coerce")
            out[col] = nums if not nums.isna().any() or values.isna().all() else values
            continue
        name = canonical_name(parsed[0])
        if name in given:
            raise InputError(f"columns '{given[name]}' and '{col}' both give {parsed[0]}; "
                             f"keep one", path=frame.path)
        given[name] = col
        values = to_canonical(numeric(frame, col), *parsed)
        if not np.isfinite(values).all():
            raise InputError(f"column '{col}': a value is out of range in "
                             f"{canonical_name(parsed[0])}", path=frame.path)
        out[name] = values
    out.attrs.update(frame.data.attrs)
    return out
