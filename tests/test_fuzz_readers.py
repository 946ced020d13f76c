"""Fuzzing every reader: random bytes, random CSV/TOML/.vdri-shaped text, mutated real files.

Each reader must end in a result or a one-line :class:`~truckcool.errors.InputError` that
names the file: never another exception (a traceback), never a partial output file. Through the
CLI: exit status 0 or 2, on 2 one stderr line starting ``error:`` and no output written.

Bounded and deterministic (``derandomize``): :data:`N_EXAMPLES` inputs per reader and input
kind. Every bug the fuzzer found is pinned by an ``@example`` (comment: what it was).
"""

from __future__ import annotations

import io
import itertools
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

from truckcool.cli.main import main
from truckcool.cycles import load_cycle, read_cycle_file
from truckcool.cycles.selv import selv_like_cycle
from truckcool.cycles.weather import read_weather
from truckcool.errors import InputError
from truckcool.forecast import FileForecast
from truckcool.identification import BenchSettings, SensorNoise, read_campaign, run_bench
from truckcool.params import Params, load_params, params_to_toml
from truckcool.simulation.cases import load_run_config
from truckcool.simulation.disturbance_file import read_disturbances
from truckcool.vehicle import drive
from truckcool.vehicle.disturbances import ComponentData
from truckcool.vehicle.maps import (
    DATA_DIR,
    FC_AUX_HEAT_FILE,
    MOTOR_LOSS_FILE,
    TORQUE_LIMITS_FILE,
    read_fc_aux_heat,
    read_loss_map,
    read_torque_limits,
)

N_EXAMPLES = int(os.environ.get("TRUCKCOOL_FUZZ_EXAMPLES", "150"))
"""Inputs per reader and input kind (raise it for a long local fuzzing session)."""
FUZZ = settings(max_examples=N_EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.filter_too_much])
FEW = settings(FUZZ, max_examples=25)

_counter = itertools.count()


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def put(folder: Path, data: bytes | str, suffix: str) -> Path:
    """A new file (a fresh name per example: no reader sees a stale cached file)."""
    path = folder / f"f{next(_counter)}{suffix}"
    path.write_bytes(data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data)
    return path


def _event(what: str) -> None:
    if currently_in_test_context():  # statistics: pytest --hypothesis-show-statistics
        event(what)


def outcome(reader, path: Path, *args, **kwargs):
    """``reader(path, ...)``: its result, or the InputError it raised (checked: one line, names
    the file). Any other exception propagates and fails the test."""
    name = getattr(reader, "__name__", "reader")
    try:
        result = reader(path, *args, **kwargs)
    except InputError as err:
        _event(f"{name}: InputError")
        msg = str(err)
        assert msg.strip(), "empty message"
        assert len(msg.splitlines()) == 1, repr(msg)
        assert path.name in msg, f"message does not name the file: {msg}"
        return err
    _event(f"{name}: read")
    assert_finite(result)
    return result


def assert_finite(result) -> None:
    """What a reader returns holds finite numbers only (no inf from a unit conversion)."""
    for key, value in (vars(result).items() if hasattr(result, "__dict__") else ()):
        if isinstance(value, np.ndarray) and value.dtype.kind == "f":
            assert np.isfinite(value).all(), f"{key} holds non-finite values"
        elif hasattr(value, "__dict__") and not isinstance(value, (Path, type)):
            assert_finite(value)


# --- inputs -------------------------------------------------------------------------------

TOKENS = ("nan", "NaN", "inf", "-inf", "1e309", "-1e309", "1e308", "-1e300", "1e12", "-5", "0",
          "-0", "", " ", "NA", "null", "1,5", "0x10", "1_000", "\u22121", "\u0661", "abc",
          "\x00", '"', "#", "c", "[x]", "1e-320", "99999999999999999999", "e", ".", "+", "-")
SEPARATORS = (";", "\t", " ", ", ", ",,", "|")
FLIP_CHARS = "0123456789-+.eE,;\t #[]c\"x\x00\xe9\r"
OPS = ("delete", "duplicate", "swap", "flip", "cell", "sep", "truncate", "blank", "crlf",
       "bom", "header", "latin1")

mutation = st.tuples(st.sampled_from(OPS), st.integers(0, 10**6), st.integers(0, 10**6),
                     st.sampled_from(TOKENS))
mutations = st.lists(mutation, min_size=1, max_size=4)


def mutate(text: str, ops) -> bytes:
    """Apply line/character mutations to ``text`` (deterministic given ``ops``)."""
    lines = text.split("\n")
    latin1 = False
    for op, i, j, token in ops:
        n = len(lines)
        k = i % n
        if op == "delete" and n > 1:
            del lines[k]
        elif op == "duplicate":
            lines.insert(k, lines[k])
        elif op == "swap":
            lines[k], lines[j % n] = lines[j % n], lines[k]
        elif op == "flip" and lines[k]:
            pos = j % len(lines[k])
            lines[k] = lines[k][:pos] + FLIP_CHARS[i % len(FLIP_CHARS)] + lines[k][pos + 1:]
        elif op in ("cell", "header"):
            row = 0 if op == "header" else k
            fields = lines[row].split(",")
            fields[j % len(fields)] = token
            lines[row] = ",".join(fields)
        elif op == "sep":
            new = SEPARATORS[j % len(SEPARATORS)]
            if i % 2:
                lines = [line.replace(",", new) for line in lines]
            else:
                lines[k] = lines[k].replace(",", new)
        elif op == "truncate":
            flat = "\n".join(lines)
            lines = flat[: i % (len(flat) + 1)].split("\n")
        elif op == "blank":
            lines.insert(k, ("", "#", "# comment", "c [m],[km/h]", "   ")[j % 5])
        elif op == "crlf":
            lines = [line + ("\r" if j % 2 else "") for line in lines]
            if j % 3 == 0:
                lines = ["\r".join(lines)]
        elif op == "bom":
            lines[k] = "\ufeff" + lines[k]
        elif op == "latin1":
            latin1 = True
    out = "\n".join(lines)
    return out.encode("latin-1", "replace") if latin1 else out.encode("utf-8", "surrogatepass")


cell = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**20, 10**20).map(str),
    st.sampled_from(TOKENS),
    st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=4),
)


@st.composite
def table_text(draw, columns: tuple[str, ...]) -> str:
    """CSV-shaped text: a header from ``columns`` (and junk), rows of arbitrary cells."""
    header = draw(st.lists(st.sampled_from((*columns, "x", "", " ", "c", "#h")), min_size=1,
                           max_size=6))
    sep = draw(st.sampled_from((",", ",", ",", ";", "\t", ", ")))
    rows = draw(st.lists(st.lists(cell, min_size=0, max_size=7), max_size=25))
    lines = [sep.join(header)] + [sep.join(r) for r in rows]
    if draw(st.booleans()):
        lines.insert(draw(st.integers(0, len(lines))), draw(st.sampled_from(
            ("# comment", "c [m],[km/h],[%],[s]", "[m],[km/h]", ""))))
    return "\n".join(lines)


@st.composite
def numeric_cycle(draw) -> str:
    """Well-formed numeric cycle text (monotone axis) with values in and beyond any range, so
    that the checks after the parsing are reached too."""
    kind = draw(st.sampled_from(("s_m", "t_s", "<s>", "<t>")))
    n = draw(st.integers(1, 25))
    steps = draw(st.lists(st.floats(0, 5000), min_size=n, max_size=n))
    axis = np.cumsum(steps) - draw(st.sampled_from((0.0, 0.0, 10.0)))
    wild = draw(st.booleans())  # half the tables stay in range, to reach the driver
    speed = draw(st.lists(st.floats(-5, 200) if wild else st.floats(0, 90), min_size=n,
                          max_size=n))
    grade = draw(st.lists(st.floats(-35, 35) if wild else st.floats(-12, 12), min_size=n,
                          max_size=n))
    vcol = draw(st.sampled_from(("v_kmh", "<v>", "v_m_s", "speed_kmh")))
    gcol = "<grad>" if kind.startswith("<") else "grade_pct"
    cols = {kind: axis, vcol: speed, gcol: grade}
    if kind in ("s_m", "<s>") and draw(st.booleans()):
        cols["<stop>" if kind == "<s>" else "stop_s"] = draw(
            st.lists(st.floats(-1 if wild else 0, 600), min_size=n, max_size=n))
    buf = io.StringIO()
    pd.DataFrame(cols).to_csv(buf, index=False, float_format=draw(
        st.sampled_from((None, "%.3f", "%g"))))
    return buf.getvalue()


# --- real example files -------------------------------------------------------------------

@pytest.fixture(scope="module")
def selv_csv() -> str:
    """The generated selv-like cycle as a distance-based CSV (its first 120 rows)."""
    c = selv_like_cycle()
    frame = pd.DataFrame({"s_m": c.s_m, "v_kmh": c.v_kmh, "grade_pct": c.grade_pct,
                          "stop_s": c.stop_s}).iloc[:120]
    return frame.to_csv(index=False)


@pytest.fixture(scope="module")
def selv_time_csv() -> str:
    """A time-based CSV: the first 400 s of selv-like as driven."""
    tr = drive(selv_like_cycle())
    return tr.to_frame()[["t_s", "v_kmh", "grade_pct"]].iloc[:400].to_csv(index=False)


@pytest.fixture(scope="module")
def vdri_texts(vecto_dir) -> list[str]:
    """The head (200 lines) of each VECTO file of ``$TRUCKCOOL_CYCLES_DIR``."""
    return ["\n".join((vecto_dir / f).read_text(encoding="utf-8-sig").splitlines()[:200])
            for f in ("LongHaul.vdri", "RegionalDelivery.vdri", "UrbanDelivery.vdri")]


@pytest.fixture(scope="module")
def map_texts() -> dict[str, str]:
    return {f: (DATA_DIR / f).read_text() for f in (MOTOR_LOSS_FILE, TORQUE_LIMITS_FILE,
                                                    FC_AUX_HEAT_FILE)}


@pytest.fixture(scope="module")
def config_text() -> str:
    """A complete, valid run configuration: every section."""
    return (params_to_toml(Params()) + "\n[controller_circuit]\nm_cl1_kg = 20.0\n"
            "\n[nmpc]\nts_s = 10.0\nprediction_horizon = 12\nk1 = 50.0\n"
            "\n[simulation]\ninitial_state_c = [40.0, 40.0, 40.0, 40.0, 40.0]\n"
            "\n[estimator]\n\n[estimator.sensors]\n\n[vehicle]\nm_payload_kg = 10000.0\n")


@pytest.fixture(scope="module")
def bench_frame() -> pd.DataFrame:
    return run_bench(settings=BenchSettings(duration_h=0.05), noise=SensorNoise(),
                     seed=3).to_frame()


@pytest.fixture(scope="module")
def bench_csv(bench_frame) -> str:
    return "# virtual bench, seed 3\n" + bench_frame.to_csv(index=False, float_format="%.6g")


# --- cycles -------------------------------------------------------------------------------

CYCLE_COLUMNS = ("<s>", "<t>", "<v>", "<grad>", "<stop>", "s_m", "t_s", "v_kmh", "v_m_s",
                 "grade_pct", "stop_s", "distance_m", "time_s", "speed_kmh", "<gradient>")


def read_both(path: Path):
    """The two cycle entry points must agree on a file."""
    a = outcome(read_cycle_file, path)
    b = outcome(load_cycle, path)
    assert type(a) is type(b)
    return a


@FUZZ
@given(data=st.binary(max_size=3000), suffix=st.sampled_from((".csv", ".vdri")))
@example(data=b"\xff\xfe", suffix=".csv")  # UTF-16 byte-order mark: refused as non-UTF-8
def test_cycle_random_bytes(scratch, data, suffix):
    read_both(put(scratch, data, suffix))


@FUZZ
@given(text=table_text(CYCLE_COLUMNS), suffix=st.sampled_from((".csv", ".vdri")))
def test_cycle_random_tables(scratch, text, suffix):
    read_both(put(scratch, text, suffix))


@FUZZ
@given(text=numeric_cycle())
def test_cycle_numeric_tables_and_the_driver(scratch, text):
    result = read_both(put(scratch, text, ".csv"))
    if not isinstance(result, InputError) and result.distance_m < 50_000:
        # what a reader accepts, the driver model can drive (or refuses in one line)
        try:
            tr = drive(result)
        except InputError as err:
            assert len(str(err).splitlines()) == 1
        else:
            assert np.isfinite(tr.v_kmh).all() and np.isfinite(tr.s_m).all()


@FUZZ
@given(ops=mutations, which=st.sampled_from(("distance", "time")))
def test_cycle_mutated_csv(scratch, selv_csv, selv_time_csv, ops, which):
    base = selv_csv if which == "distance" else selv_time_csv
    read_both(put(scratch, mutate(base, ops), ".csv"))


@FUZZ
@given(ops=mutations, which=st.integers(0, 2))
def test_cycle_mutated_vdri(scratch, vdri_texts, ops, which):
    read_both(put(scratch, mutate(vdri_texts[which], ops), ".vdri"))


@st.composite
def formatted_cycle(draw):
    """A valid distance-based cycle and its text in one of the accepted spellings."""
    n = draw(st.integers(2, 30))
    s_m = np.cumsum(draw(st.lists(st.floats(0, 3000), min_size=n, max_size=n)))
    cols = {"s": s_m, "v": np.array(draw(st.lists(st.floats(0, 90), min_size=n, max_size=n))),
            "grad": np.array(draw(st.lists(st.floats(-12, 12), min_size=n, max_size=n))),
            "stop": np.array(draw(st.lists(st.floats(0, 600), min_size=n, max_size=n)))}
    vecto = draw(st.booleans())
    names = {"s": "<s>", "v": "<v>", "grad": "<grad>", "stop": "<stop>"} if vecto else \
        {"s": draw(st.sampled_from(("s_m", "distance_m", "S_M"))),
         "v": draw(st.sampled_from(("v_kmh", "speed_kmh", "V_kmh"))), "grad": "grade_pct",
         "stop": "stop_s"}
    order = draw(st.permutations(list(cols)))
    fmt = draw(st.sampled_from((repr, lambda x: f"{x:.6g}", lambda x: f"{x:.3f}",
                                lambda x: f"{x:.4e}")))
    sep = draw(st.sampled_from((",", ", ", " , ")))
    text_rows = [[fmt(float(cols[c][i])) for c in order] for i in range(n)]
    lines = [sep.join(names[c] for c in order)]
    if draw(st.booleans()):
        lines.append("c [m],[km/h],[%],[s]" if vecto else "# units in the names")
    for r in text_rows:
        lines.append(sep.join(r))
        if draw(st.integers(0, 9)) == 0:
            lines.append(draw(st.sampled_from(("", "# note", "   "))))
    eol = draw(st.sampled_from(("\n", "\r\n")))
    text = ("\ufeff" if draw(st.booleans()) else "") + eol.join(lines) + eol
    expected = {c: np.array([float(r[order.index(c)]) for r in text_rows]) for c in cols}
    return text, expected


@FUZZ
@given(case=formatted_cycle(), suffix=st.sampled_from((".csv", ".vdri")))
def test_cycle_round_trip_of_any_accepted_spelling(scratch, case, suffix):
    # the other side of "result or InputError": an accepted file is read exactly
    text, expected = case
    path = put(scratch, text, suffix)
    c = outcome(read_cycle_file, path, allow_implausible=True)
    if isinstance(c, InputError):
        # the only refusals a valid cycle may meet: a 0 km/h stretch ends the cycle early
        pytest.fail(f"valid cycle refused: {c}")
    np.testing.assert_array_equal(c.s_m, expected["s"])
    np.testing.assert_array_equal(c.v_kmh, expected["v"])
    np.testing.assert_array_equal(c.grade_pct, expected["grad"])
    np.testing.assert_array_equal(c.stop_s, expected["stop"])


# --- component maps -----------------------------------------------------------------------

MAP_READERS = {MOTOR_LOSS_FILE: read_loss_map, TORQUE_LIMITS_FILE: read_torque_limits,
               FC_AUX_HEAT_FILE: read_fc_aux_heat}
MAP_ARGS = {MOTOR_LOSS_FILE: "motor_loss", TORQUE_LIMITS_FILE: "torque_limits",
            FC_AUX_HEAT_FILE: "fc_aux_heat"}
MAP_COLUMNS = ("n_m_rpm", "m_m_nm", "p_loss_w", "m_max_nm", "m_min_nm", "p_fc_net_w",
               "q_aux_heat_w")


def read_map(kind: str, path: Path):
    a = outcome(MAP_READERS[kind], path)
    b = outcome(lambda p: ComponentData.load(**{MAP_ARGS[kind]: p}), path)
    assert isinstance(a, InputError) == isinstance(b, InputError)
    return a


@FUZZ
@given(data=st.binary(max_size=2000), kind=st.sampled_from(sorted(MAP_READERS)))
def test_map_random_bytes(scratch, data, kind):
    read_map(kind, put(scratch, data, ".csv"))


@FUZZ
@given(text=table_text(MAP_COLUMNS), kind=st.sampled_from(sorted(MAP_READERS)))
def test_map_random_tables(scratch, text, kind):
    read_map(kind, put(scratch, text, ".csv"))


@FUZZ
@given(ops=mutations, kind=st.sampled_from(sorted(MAP_READERS)))
def test_map_mutated_shipped_files(scratch, map_texts, ops, kind):
    read_map(kind, put(scratch, mutate(map_texts[kind], ops), ".csv"))


# --- run configurations and parameter files -----------------------------------------------

def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"


SECTION_NAMES = ("circuit", "actuators", "controller_circuit", "nmpc", "simulation",
                 "estimator", "estimator.sensors", "vehicle", "circuit.sub", "foo")
KEY_NAMES = ("m_m_kg", "m_oil_kg", "radiator_count", "b1_phx", "fan_sets", "n_pump_min_rpm",
             "n_fan_max_rpm", "ts_s", "prediction_horizon", "control_horizon", "k1", "k2",
             "initial_state_c", "m_payload_kg", "sensors", "t_cl1_c", "noise_k", "m_m_kgg", "x")
scalar = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-2**70, 2**70),
                   st.booleans(), st.text(max_size=5))


def _containers(children):
    return st.one_of(st.lists(children, max_size=6),
                     st.dictionaries(st.sampled_from(("a", "t_cl1_c", "k1")), children,
                                     max_size=2))


value = st.recursive(scalar, _containers, max_leaves=8)


@st.composite
def toml_text(draw) -> str:
    lines = []
    if draw(st.booleans()):  # top-level keys: a parameter, or a section that is no table
        key = draw(st.sampled_from(KEY_NAMES + SECTION_NAMES[:8]))
        lines.append(f"{json.dumps(key)} = {_toml_value(draw(value))}")
    for section in draw(st.lists(st.sampled_from(SECTION_NAMES), max_size=4, unique=True)):
        lines.append(f"[{section}]")
        for key in draw(st.lists(st.sampled_from(KEY_NAMES), max_size=4, unique=True)):
            lines.append(f"{key} = {_toml_value(draw(value))}")
    return "\n".join(lines) + "\n"


def read_config(path: Path):
    a = outcome(load_run_config, path)
    b = outcome(load_params, path, sections=("controller_circuit", "nmpc", "simulation",
                                             "estimator", "vehicle"))
    if not isinstance(a, InputError):
        assert not isinstance(b, InputError)  # a valid run config holds valid parameters
    return a


@FUZZ
@given(data=st.binary(max_size=2000))
@example(data=b"\x80")  # bug: UnicodeDecodeError from tomllib escaped read_toml
def test_config_random_bytes(scratch, data):
    read_config(put(scratch, data, ".toml"))


@FUZZ
@given(text=toml_text())
@example(text='"nmpc" = []\n')  # bug: TypeError merging a section that is not a table
@example(text='"controller_circuit" = []\n')  # the same bug, other section
def test_config_random_toml(scratch, text):
    read_config(put(scratch, text, ".toml"))


@FUZZ
@given(ops=mutations)
def test_config_mutated(scratch, config_text, ops):
    read_config(put(scratch, mutate(config_text, ops), ".toml"))


# --- bench / campaign files ---------------------------------------------------------------

CAMPAIGN_COLUMNS = ("t_s", "t_min", "t_cl1_c", "t_cl1_k", "t_m_c", "t_oil_c", "t_aux_c",
                    "t_cl2_c", "q_loss_m_w", "q_loss_m_kw", "q_loss_aux_w", "v_kmh", "v_ms",
                    "n_m_rpm", "m_m_nm", "mdot_oil_kg_s", "t_amb_c", "n_fan_rpm", "n_pump_rpm",
                    "q_loss_inv_w", "q_loss_fc_aux_w", "p_fc_w", "t_cl1_f", "other")


@FUZZ
@given(data=st.binary(max_size=3000), suffix=st.sampled_from((".csv", ".parquet")))
def test_campaign_random_bytes(scratch, data, suffix):
    outcome(read_campaign, put(scratch, data, suffix))


@FUZZ
@given(text=table_text(CAMPAIGN_COLUMNS))
def test_campaign_random_tables(scratch, text):
    outcome(read_campaign, put(scratch, text, ".csv"))


@FUZZ
@given(ops=mutations)
# bug: 1e308 kW is finite as written but infinite in W; it passed every check
@example(ops=[("cell", 1, 4, "q_loss_m_kw"), ("cell", 5, 4, "1e308")])
# bug: the same for a time in hours (an infinite time even passed the uniform-step check)
@example(ops=[("cell", 1, 0, "t_h"), ("cell", 5, 0, "1e306")])
def test_campaign_mutated_csv(scratch, bench_csv, ops):
    outcome(read_campaign, put(scratch, mutate(bench_csv, ops), ".csv"))


column_values = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=8, max_size=8),
    st.lists(st.integers(-2**63, 2**63 - 1), min_size=8, max_size=8),
    st.lists(st.one_of(st.none(), st.text(max_size=4)), min_size=8, max_size=8),
    st.lists(st.booleans(), min_size=8, max_size=8),
    st.lists(st.one_of(st.none(), st.floats(-300, 300)), min_size=8, max_size=8),
)


@FUZZ
@given(base_rows=st.integers(0, 40), changes=st.dictionaries(
    st.sampled_from(CAMPAIGN_COLUMNS), column_values, max_size=5),
    drop=st.lists(st.sampled_from(CAMPAIGN_COLUMNS), max_size=2))
def test_campaign_random_parquet(scratch, bench_frame, base_rows, changes, drop):
    frame = bench_frame.iloc[:8].copy() if base_rows >= 8 else bench_frame.iloc[:base_rows].copy()
    for col, vals in changes.items():
        frame[col] = pd.Series(vals[:len(frame)], dtype=object if any(
            isinstance(v, str) or v is None for v in vals) else None, index=frame.index)
    frame = frame.drop(columns=[c for c in drop if c in frame.columns])
    path = scratch / f"f{next(_counter)}.parquet"
    try:
        frame.to_parquet(path, index=False)
    except Exception:  # noqa: BLE001 - a frame pyarrow cannot store is no test input
        return
    outcome(read_campaign, path)


@FUZZ
@given(flips=st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), min_size=1,
                      max_size=6), cut=st.one_of(st.none(), st.integers(0, 10**6)))
def test_campaign_corrupted_parquet(scratch, bench_frame, flips, cut):
    buf = io.BytesIO()
    bench_frame.iloc[:50].to_parquet(buf, index=False)
    data = bytearray(buf.getvalue())
    for pos, byte in flips:
        data[pos % len(data)] = byte
    if cut is not None:
        data = data[: cut % (len(data) + 1)]
    outcome(read_campaign, put(scratch, bytes(data), ".parquet"))


# --- weather, disturbance and forecast files (truckcool.tabular) ---------------------------

TABULAR_READERS = {"weather": read_weather,
                   "disturbances": lambda p: read_disturbances(p, None),
                   "forecast": FileForecast}
TABULAR_COLUMNS = ("t_s", "s_m", "t_amb_c", "t_amb_k", "lead_s", "q_loss_m_w", "q_loss_aux_kw",
                   "v_kmh", "v_m_s", "mdot_oil_kg_s", "time")


@FUZZ
@given(data=st.binary(max_size=2000), kind=st.sampled_from(sorted(TABULAR_READERS)))
def test_tabular_random_bytes(scratch, data, kind):
    outcome(TABULAR_READERS[kind], put(scratch, data, ".csv"))


@FUZZ
@given(text=table_text(TABULAR_COLUMNS), kind=st.sampled_from(sorted(TABULAR_READERS)))
def test_tabular_random_tables(scratch, text, kind):
    outcome(TABULAR_READERS[kind], put(scratch, text, ".csv"))


# --- every reader on degenerate paths ------------------------------------------------------

READERS = {
    "read_cycle_file": read_cycle_file, "load_cycle": load_cycle,
    "read_loss_map": read_loss_map, "read_torque_limits": read_torque_limits,
    "read_fc_aux_heat": read_fc_aux_heat,
    "ComponentData.load": lambda p: ComponentData.load(motor_loss=p),
    "load_run_config": load_run_config, "load_params": load_params,
    "read_campaign": read_campaign,
    "read_weather": read_weather, "read_disturbances": lambda p: read_disturbances(p, 30.0),
    "FileForecast": FileForecast,
}


@pytest.mark.parametrize("reader", list(READERS.values()), ids=list(READERS))
@pytest.mark.parametrize("kind", ["missing", "folder", "empty", "blank", "bom", "nul"])
def test_every_reader_on_degenerate_paths(tmp_path, reader, kind):
    path = tmp_path / f"in_{kind}.csv"
    if kind == "folder":
        path.mkdir()
    elif kind != "missing":
        path.write_bytes({"empty": b"", "blank": b"\n \n\t\n", "bom": b"\xef\xbb\xbf",
                          "nul": b"\x00" * 64}[kind])
    result = outcome(reader, path)
    if kind in ("missing", "folder", "nul"):
        assert isinstance(result, InputError)


# --- through the command line -------------------------------------------------------------

def cli(argv, capsys) -> tuple[int, str]:
    status = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert status in (0, 2), (status, err)
    if status == 2:
        assert err.startswith("error: ") and err.count("\n") == 1, err
    return status, err


@FEW
@given(ops=mutations, ambient=st.one_of(st.floats(-100, 250), st.sampled_from(
    (float("nan"), float("inf"), 30.0))), which=st.sampled_from(("distance", "time")))
def test_cli_disturbances_mutated_cycle(scratch, capsys, selv_csv, selv_time_csv, ops, ambient,
                                        which):
    cyc = put(scratch, mutate(selv_csv if which == "distance" else selv_time_csv, ops), ".csv")
    out = scratch / f"d{next(_counter)}.parquet"
    status, _ = cli(["disturbances", "--cycle", cyc, f"--ambient={ambient!r}", "-o", out], capsys)
    assert out.exists() == (status == 0)
    assert not list(scratch.glob(f".{out.name}*"))  # no temporary file left behind


@settings(FUZZ, max_examples=15)
@given(ops=mutations)
# bug: a time-based cycle within one second passed the reader, then failed without the file
@example(ops=[("cell", 2, 0, "0.5"), ("truncate", 43, 0, "")])
def test_cli_simulate_mutated_short_cycle(scratch, capsys, selv_time_csv, ops):
    short = "\n".join(selv_time_csv.split("\n")[:61])  # the first minute
    cyc = put(scratch, mutate(short, ops), ".csv")
    out = scratch / f"s{next(_counter)}"
    status, err = cli(["simulate", "--cycle", cyc, "--controller", "rb", "--out", out, "--json"],
                      capsys)
    assert out.exists() == (status == 0)
    if status == 2:
        assert cyc.name in err  # the problem is the cycle file: it is named


@FEW
@given(ops=mutations)
def test_cli_cycles_plot_mutated_cycle(scratch, capsys, selv_csv, ops):
    cyc = put(scratch, mutate(selv_csv, ops), ".csv")
    out = scratch / f"p{next(_counter)}.png"
    status, _ = cli(["cycles", "plot", cyc, "-o", out], capsys)
    assert out.exists() == (status == 0)


@FEW
@given(text=toml_text())
def test_cli_params_random_config(scratch, capsys, text):
    cli(["params", "--config", put(scratch, text, ".toml")], capsys)


@FEW
@given(ops=mutations)
def test_cli_identify_mutated_campaign(scratch, capsys, bench_csv, ops):
    path = put(scratch, mutate(bench_csv, ops), ".csv")
    if not isinstance(outcome(read_campaign, path), InputError):
        return  # a readable campaign would start a minutes-long fit: the readers cover it
    out = scratch / f"id{next(_counter)}"
    status, _ = cli(["identify", "--data", path, "--out", out], capsys)
    assert status == 2 and not (out.exists() and any(out.iterdir()))


@pytest.mark.parametrize("argv", [
    ["cycles", "show", "{bad}"],
    ["simulate", "--cycle", "{bad}", "--controller", "rb", "--out", "{out}"],
    ["simulate", "--config", "{bad}", "--controller", "rb", "--out", "{out}"],
    ["identify", "--data", "{bad}", "--out", "{out}"],
    ["disturbances", "--cycle", "selv-like", "--ambient", "abc", "-o", "{out}"],
])
def test_cli_subprocess_one_line_no_traceback(tmp_path, argv):
    bad = tmp_path / "bad.csv"
    bad.write_bytes(bytes(range(256)) * 3)
    out = tmp_path / "out"
    args = [a.format(bad=bad, out=out) for a in argv]
    proc = subprocess.run([sys.executable, "-m", "truckcool.cli.main", *args],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


# --- heavier profile (pytest -m slow) -----------------------------------------------------

@pytest.mark.slow
@settings(FUZZ, max_examples=300)
@given(ops=st.lists(mutation, min_size=1, max_size=12), which=st.integers(0, 2))
def test_slow_whole_vdri_files_mutated_and_driven(scratch, vecto_dir, ops, which):
    name = ("LongHaul.vdri", "RegionalDelivery.vdri", "UrbanDelivery.vdri")[which]
    text = (vecto_dir / name).read_text(encoding="utf-8-sig")
    result = read_both(put(scratch, mutate(text, ops), ".vdri"))
    if not isinstance(result, InputError):
        try:
            drive(result)
        except InputError as err:
            assert len(str(err).splitlines()) == 1
