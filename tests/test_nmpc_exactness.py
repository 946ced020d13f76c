"""The fast NMPC against the IPOPT reference (tol 1e-8) on the same closed loop.

Issue 5's exactness target: closed-loop E_CS within 0.5 % and T_cl1 max within 0.05 K. The
default run uses a 20 min synthetic drive; the paper's cycles are ``slow`` tests. The reference's
compiled exact Hessian is cached on disk after its first build (a few minutes of gcc).
"""

from __future__ import annotations

import numpy as np
import pytest

from synthetic_disturbances import synthetic_frame
from truckcool.control.nmpc import NMPCConfig, NMPCController
from truckcool.simulation import simulate


def _compare(frame, x0=None):
    fast = NMPCController()
    ref = NMPCController(NMPCConfig(mode="reference"))
    r_fast = simulate(fast, frame, x0=x0)
    r_ref = simulate(ref, frame, x0=x0)
    assert fast.diagnostics()["nmpc_fallbacks"] == 0
    assert ref.diagnostics()["nmpc_fallbacks"] == 0
    return r_fast, r_ref


def _check(r_fast, r_ref):
    e_fast, e_ref = r_fast.summary["energy_kwh"], r_ref.summary["energy_kwh"]
    assert abs(e_fast / e_ref - 1) < 0.005
    assert abs(r_fast.summary["t_cl1_max_c"] - r_ref.summary["t_cl1_max_c"]) < 0.05


def test_fast_matches_reference_on_a_synthetic_drive():
    frame = synthetic_frame(1200, 38.0, seed=5)
    r_fast, r_ref = _compare(frame, x0=np.full(5, 47.0))
    _check(r_fast, r_ref)
    # step by step, too: the commands agree to a few rpm (both converge to the same optimum)
    diff = np.abs(r_fast.inputs[::10, 5:] - r_ref.inputs[::10, 5:])
    assert np.percentile(diff, 95) < 5.0


@pytest.mark.slow
@pytest.mark.parametrize(("cycle", "ambient_c", "duration_s"), [
    ("vecto-urban-delivery", 35.0, None),
    ("selv-like", 40.0, 7200),
])
def test_fast_matches_reference_on_the_paper_cycles(cycles_dir, cycle, ambient_c, duration_s):
    from truckcool.vehicle import build_disturbances
    frame = build_disturbances(cycle, ambient_c, cycles_dir=cycles_dir)
    if duration_s is not None:
        frame = frame.iloc[: duration_s + 1]
    _check(*_compare(frame))
