"""The one buffered-call helper: same numbers on both back ends, fixed and caller-owned buffers."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from truckcool.buffered import BufferedFunction
from truckcool.params import CircuitParams
from truckcool.thermal.integrator import step_function


@pytest.fixture(scope="module")
def step() -> ca.Function:
    return step_function(2, name="buffered_test_step")


X0 = np.array([80.0, 70.0, 65.0, 55.0, 50.0])
U = np.array([30.0, 5e3, 1.9e4, 40.0, 60.0, 1200.0, 3000.0])


def test_compiled_and_casadi_buffers_give_casadi_numbers(step):
    p = CircuitParams().to_vector()
    want = np.asarray(step(X0, U, p, 10.0)).ravel()
    for compile_ in (True, False):
        call = BufferedFunction(step, {2: p, 3: [10.0]}, compile=compile_)
        np.testing.assert_allclose(call(X0, U)[0], want, rtol=1e-14, atol=0)


def test_fixed_inputs_stay_until_set_and_outputs_are_reused(step):
    p = CircuitParams().to_vector()
    call = BufferedFunction(step, {2: p, 3: [10.0]})
    first = call(X0, U)[0]
    kept = first.copy()
    second = call(X0 + 1.0, U)[0]
    assert second is first and not np.allclose(second, kept)  # the buffer is overwritten
    call.set_input(3, [5.0])  # a fixed input changes only when set
    np.testing.assert_allclose(call(X0, U)[0], np.asarray(step(X0, U, p, 5.0)).ravel(),
                               rtol=1e-14)
    with pytest.raises(TypeError):
        call(X0, U, p)  # only the free inputs are passed


def test_matrix_inputs_and_outputs_are_column_major():
    a = ca.SX.sym("a", 2, 3)
    fun = ca.Function("buffered_test_t", [a], [a.T, 2 * a])
    call = BufferedFunction(fun, compile=False)
    m = np.arange(6.0).reshape(2, 3)
    call(m)
    np.testing.assert_array_equal(call.matrix(0), m.T)
    np.testing.assert_array_equal(call.matrix(1), 2 * m)
    np.testing.assert_array_equal(call.outputs[1], 2 * m.ravel(order="F"))


def test_caller_arrays_are_bound_without_copies(step):
    # A mapaccum roll evaluated straight from and into the caller's arrays (the identification's
    # use): a C-ordered (n, 7) array is the column-major (7, n) input.
    n = 4
    roll = step.mapaccum("roll", n, [0], [0])
    p = CircuitParams().to_vector()
    inputs = np.tile(U, (n, 1))
    out = np.zeros((n, 5))
    call = BufferedFunction(roll, {2: np.tile(p, n), 3: np.full(n, 10.0)}, compile=False)
    call.set_input(0, X0)
    call.bind_input(1, inputs)
    call.bind_output(0, out)
    call.evaluate()
    want = np.asarray(roll(X0, inputs.T, np.tile(p, (n, 1)).T, np.full((1, n), 10.0))).T
    np.testing.assert_allclose(out, want, rtol=1e-14)
    inputs[:, 5] = 2500.0  # the bound array itself is read by the next evaluation
    call.evaluate()
    assert not np.allclose(out, want)
    with pytest.raises(ValueError, match="C-contiguous float64"):
        call.bind_input(1, np.asfortranarray(inputs))
    with pytest.raises(ValueError, match="values"):
        call.bind_output(0, np.zeros((n, 4)))
