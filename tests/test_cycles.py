"""Cycle readers, the driver model, the selv-like generator and cycle statistics."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from truckcool.cycles import CYCLE_NAMES, Cycle, load_cycle, read_cycle_file
from truckcool.cycles.selv import (
    FILL_ROW,
    FILL_TO_S,
    SelvLikeParams,
    generate_rows,
    selv_like_cycle,
)
from truckcool.cycles.stats import cycle_statistics, runs
from truckcool.errors import InputError
from truckcool.vehicle import DriverParams, VehicleParams, drive, sized_cycle
from truckcool.vehicle.longitudinal import motor_operation, road_forces_n
from truckcool.vehicle.maps import load_torque_limits

VECTO = ("vecto-long-haul", "vecto-regional-delivery", "vecto-urban-delivery")


@pytest.fixture(scope="module")
def _trace_cache():
    return {}


@pytest.fixture
def traces(request, _trace_cache):
    """(cycle, drive trace) by name, built once per module; VECTO ones need ``vecto_dir``."""

    class Traces:
        def __getitem__(self, name):
            if name not in _trace_cache:
                c = (selv_like_cycle() if name == "selv-like"
                     else load_cycle(name, request.getfixturevalue("vecto_dir")))
                _trace_cache[name] = (c, drive(c))
            return _trace_cache[name]

    return Traces()


def test_names():
    assert set(CYCLE_NAMES) == {"selv-like", *VECTO}


@pytest.mark.parametrize("name", [*VECTO, "selv-like"])
def test_distance_matches_cycle(traces, name):
    c, tr = traces[name]
    assert abs(tr.distance_km * 1000 - c.distance_m) <= 0.005 * c.distance_m
    assert np.all(np.diff(tr.s_m) >= -1e-9)
    assert np.array_equal(tr.t_s, np.arange(len(tr)))


@pytest.mark.parametrize("name", [*VECTO, "selv-like"])
def test_stops_are_honoured(traces, name):
    c, tr = traces[name]
    c = sized_cycle(c)  # the selv-like break: sized by the driver model
    still = runs(tr.v_kmh <= 1e-9)
    for s_stop, v, dwell in zip(c.s_m, c.v_kmh, c.stop_s, strict=True):
        if v > 0 and dwell == 0:
            continue
        # a standstill at that point lasting at least the stop time (samples - 1 = seconds)
        hit = [b - a - 1 for a, b in still if abs(tr.s_m[a] - s_stop) < 0.5]
        assert hit, f"no standstill at {s_stop} m"
        assert max(hit) >= round(dwell)


@pytest.mark.parametrize("name", [*VECTO, "selv-like"])
def test_driver_limits_hold_every_second(traces, name):
    c, tr = traces[name]
    dp, vp = DriverParams(), VehicleParams()
    v, a = tr.v_m_s, tr.a_m_s2
    # kinematics: v[n+1] = v[n] + a[n]; s[n+1] = s[n] + v[n] + a[n]/2 (but for the last half
    # second before a standstill, put on the stop point)
    assert np.allclose(np.diff(v), a[:-1], atol=1e-9)
    ds = np.diff(tr.s_m) - (v[:-1] + 0.5 * a[:-1])
    assert np.abs(ds).max() < 0.5
    v_low = np.minimum(v, np.append(v[1:], v[-1]))
    assert np.all(a <= dp.acc_limit(v_low) + 1e-9)
    # deceleration beyond the limit only where the drive is at its limit (a climb it cannot hold)
    lim = load_torque_limits()
    f = road_forces_n(v, a, tr.grade_pct, vp)["f_total_n"]
    op = motor_operation(v, f, vp, lim.m_max_nm, lim.m_min_nm)
    hard = -a > dp.dec_limit(v_low) + 1e-9
    at_limit = ((op.m_req_nm >= lim.m_max_nm(op.n_m_rpm) * (1 - 1e-6))
                | (f * v >= vp.p_wheel_peak_w * (1 - 1e-9)))
    assert np.all(at_limit[hard])
    # never beyond the drive's power and torque
    assert np.all(f * v <= vp.p_wheel_peak_w * (1 + 1e-9))
    assert np.all(op.p_shortfall_w <= 1e-6)


@pytest.mark.parametrize("name", [*VECTO, "selv-like"])
def test_targets_respected_and_lower_targets_reached_in_time(traces, name):
    c, tr = traces[name]
    v_target = c.v_kmh
    idx = np.clip(np.searchsorted(c.s_m, tr.s_m, side="right") - 1, 0, len(c.s_m) - 1)
    prev = np.clip(np.searchsorted(c.s_m, np.append(tr.s_m[0], tr.s_m[:-1]), side="right") - 1,
                   0, len(c.s_m) - 1)
    seg = np.maximum(v_target[idx], v_target[prev])
    moving = tr.v_kmh > 0
    # no speeding (a zero-target row is a stop marker: the next target applies after it)
    nxt = np.maximum.accumulate(np.where(v_target > 0, v_target, 0)[::-1])[::-1]
    allowed = np.maximum(seg, np.where(v_target[idx] == 0, nxt[idx], 0))
    assert np.all(tr.v_kmh[moving] <= allowed[moving] + 1e-6)
    # each drop of the target is reached by its distance
    drops = np.flatnonzero(np.diff(v_target) < 0) + 1
    for k in drops[::max(len(drops) // 200, 1)]:
        n = np.searchsorted(tr.s_m, c.s_m[k])
        if n < len(tr):
            assert np.interp(c.s_m[k], tr.s_m, tr.v_kmh) <= v_target[k] + 0.5


def test_time_based_and_csv_formats(tmp_path):
    p = tmp_path / "tb.vdri"
    p.write_text("\ufeff<t>,<v>,<grad>\nc [s],[km/h],[%]\n 0, 0, 0\n1,3.6, 1\n2, 7.2,1\n3,7.2,1\n",
                 encoding="utf-8")
    c = read_cycle_file(p)
    assert c.kind == "time"
    tr = drive(c)
    assert np.allclose(tr.v_kmh, [0, 3.6, 7.2, 7.2])
    assert np.allclose(tr.s_m, [0, 0.5, 2.0, 4.0])
    q = tmp_path / "named.csv"
    q.write_text("s_m,v_m_s,grade_pct,stop_s\n0,0,0,3\n10,10,0.5,0\n2000,0,0,0\n")
    c2 = read_cycle_file(q)
    assert c2.kind == "distance" and c2.v_kmh[1] == pytest.approx(36.0)
    tr2 = drive(c2)
    assert tr2.s_m[-1] == pytest.approx(2000.0)
    assert tr2.v_kmh.max() == pytest.approx(36.0)
    assert np.all(tr2.v_kmh[:4] == 0)  # stands 3 s at the start


BAD = {
    "missing column": ("<s>,<v>,<stop>\n0,0,1\n10,50,0\n", 1, "missing column grade"),
    "text": ("<s>,<v>,<grad>,<stop>\n0,0,0,1\n10,fast,0,0\n", 3, "is not a number"),
    "nan": ("<s>,<v>,<grad>,<stop>\n0,0,0,1\n10,50,nan,0\n", 3, "not a finite number"),
    "decreasing distance": ("<s>,<v>,<grad>,<stop>\n0,0,0,1\n10,50,0,0\n5,50,0,0\n", 4,
                            "decreasing distance"),
    "negative speed": ("<s>,<v>,<grad>,<stop>\n0,0,0,1\n10,-5,0,0\n", 3, "negative speed"),
    "grade": ("<s>,<v>,<grad>,<stop>\n0,0,0,1\n10,50,31,0\n", 3, "grade beyond"),
    "empty": ("", None, "empty file"),
    "header only": ("<s>,<v>,<grad>,<stop>\n", None, "no data rows"),
    "short row": ("<s>,<v>,<grad>,<stop>\n0,0,0\n", 2, "fields"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_malformed_cycles_refused_with_file_and_line(tmp_path, case):
    text, line, words = BAD[case]
    p = tmp_path / "bad.vdri"
    p.write_text(text)
    with pytest.raises(InputError) as err:
        read_cycle_file(p)
    msg = str(err.value)
    assert "\n" not in msg and words in msg
    assert msg.startswith(f"{p}:{line}: " if line else f"{p}: ")


def test_missing_cycles_dir_is_one_clear_line(tmp_path, monkeypatch):
    monkeypatch.delenv("TRUCKCOOL_CYCLES_DIR", raising=False)
    with pytest.raises(InputError, match="TRUCKCOOL_CYCLES_DIR"):
        load_cycle("vecto-long-haul")
    with pytest.raises(InputError, match=str(tmp_path / "nope")):
        load_cycle("vecto-long-haul", tmp_path / "nope")
    with pytest.raises(InputError, match="named cycles are"):
        load_cycle("no-such-cycle")


def test_selv_like_matches_published_statistics(traces):
    c, tr = traces["selv-like"]
    st = cycle_statistics(tr)
    assert abs(st.duration_s - 34895) <= 0.01 * 34895
    assert abs(st.distance_km - 550) <= 0.05 * 550
    assert st.grade_max_pct == pytest.approx(7.9, abs=0.05)
    assert abs(st.climb_longest_s - 310) <= 0.1 * 310
    assert st.climb_mean_grade_pct == pytest.approx(5.8, abs=0.3)
    assert st.climb_max_grade_pct == pytest.approx(7.9, abs=0.05)
    assert st.acc_event_p95_s <= 24
    assert 40 <= st.acc_event_longest_s <= 56
    # a highway and rural route: most of the distance at 60 km/h or more
    assert np.mean(tr.v_kmh[tr.v_kmh > 0] >= 55) > 0.7


def test_a_fill_stop_fills_the_cycle_to_its_duration_for_every_vehicle():
    # 2 km at 60 km/h, a stop of 0 s marked as filling the cycle to 900 s, 1 km more
    c = Cycle(name="fill", kind="distance", s_m=np.array([0.0, 2000.0, 2000.0, 3000.0]),
              v_kmh=np.array([60.0, 0.0, 60.0, 0.0]), grade_pct=np.array([0.0, 0.0, 1.0, 0.0]),
              stop_s=np.zeros(4), notes={FILL_TO_S: 900.0, FILL_ROW: 1})
    tr = drive(c)
    assert tr.duration_s == 900.0
    sized = sized_cycle(c)
    assert FILL_TO_S not in sized.notes and sized.notes["break_s"] == sized.stop_s[1] > 600
    # the standstill at the stop lasts the break (samples - 1 = seconds)
    still = [b - a - 1 for a, b in runs(tr.v_kmh <= 1e-9) if abs(tr.s_m[a] - 2000.0) < 0.5]
    assert max(still) >= sized.stop_s[1]
    # the break is sized with the reference truck: a heavier one drives the same cycle
    heavy = drive(c, VehicleParams(m_payload_kg=40000.0))
    assert sized_cycle(c).stop_s[1] == sized.stop_s[1]
    assert heavy.s_m[-1] == pytest.approx(3000.0, abs=0.5)
    assert not np.array_equal(heavy.v_kmh, tr.v_kmh[: len(heavy)])
    # and the selv-like cycle's break brings the reference truck to the published 34 895 s
    assert drive(selv_like_cycle()).duration_s == SelvLikeParams().duration_s


def test_selv_like_is_deterministic_and_seeded():
    a, b = generate_rows(SelvLikeParams()), generate_rows(SelvLikeParams())
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
    other = generate_rows(SelvLikeParams(seed=7))
    assert len(other[0]) != len(a[0]) or not np.array_equal(other[1], a[1])


@st.composite
def _random_cycles(draw):
    n = draw(st.integers(2, 10))
    gaps = draw(st.lists(st.floats(0, 3000), min_size=n - 1, max_size=n - 1))
    s = np.round(draw(st.floats(0, 100)) + np.concatenate([[0.0], np.cumsum(gaps)]), 1)
    v = np.array(draw(st.lists(st.sampled_from([0, 5, 30, 50, 60, 85, 90]), min_size=n,
                               max_size=n)), float)
    v[-1] = 0.0  # ends with a stop, as the VECTO cycles do
    grade = np.array(draw(st.lists(st.floats(-12, 12), min_size=n, max_size=n))).round(2)
    stop = np.array(draw(st.lists(st.sampled_from([0, 0, 3, 20]), min_size=n, max_size=n)), float)
    return Cycle(name="random", kind="distance", s_m=np.maximum.accumulate(s), v_kmh=v,
                 grade_pct=grade, stop_s=stop)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(_random_cycles())
def test_driver_on_random_cycles(c):
    try:
        tr = drive(c)
    except InputError as err:  # only the undrivable kind: a 0 km/h stretch with nothing after
        assert "target speed 0 km/h" in str(err)
        return
    dp = DriverParams()
    v, a = tr.v_m_s, tr.a_m_s2
    v_low = np.minimum(v, np.append(v[1:], v[-1]))
    assert np.all(a <= dp.acc_limit(v_low) + 1e-9)
    vp, lim = VehicleParams(), load_torque_limits()
    f = road_forces_n(v, a, tr.grade_pct, vp)["f_total_n"]
    op = motor_operation(v, f, vp, lim.m_max_nm, lim.m_min_nm)
    hard = -a > dp.dec_limit(v_low) + 1e-9
    at_limit = ((op.m_req_nm >= lim.m_max_nm(op.n_m_rpm) * (1 - 1e-6))
                | (f * v >= vp.p_wheel_peak_w * (1 - 1e-9)))
    assert np.all(at_limit[hard])
    assert np.all(f * v <= vp.p_wheel_peak_w * (1 + 1e-9))
    assert np.all(op.p_shortfall_w <= 1e-6)
    assert np.all(v >= 0) and tr.v_kmh[-1] == 0.0
    assert tr.s_m[-1] == pytest.approx(c.s_m[-1], abs=0.5)
    assert np.abs(np.diff(tr.s_m) - (v[:-1] + 0.5 * a[:-1])).max(initial=0.0) < 0.5
    still = runs(v <= 1e-9)
    for s_stop, dwell in zip(c.s_m[c.stop_s > 0], c.stop_s[c.stop_s > 0], strict=True):
        assert max((b - a_ - 1 for a_, b in still if abs(tr.s_m[a_] - s_stop) < 0.5),
                   default=-1) >= dwell


def test_undrivable_cycle_refused_with_line(tmp_path):
    p = tmp_path / "zero.vdri"
    p.write_text("<s>,<v>,<grad>,<stop>\n0,50,0,0\n100,0,0,5\n900,0,0,0\n")
    with pytest.raises(InputError, match=r"zero.vdri:3: target speed 0 km/h from 100 m"):
        drive(read_cycle_file(p))
