"""Low-overhead repeated calls of one CasADi function on preallocated numpy buffers.

Owns the one zero-copy calling mechanism every repeated evaluation in truckcool uses (the
plant's 1 s stepper, the EKF's prediction and correction, the identification's trajectory
rolls, the NMPC's SQP iterations). Calling a ``casadi.Function`` with numpy arrays converts
every argument to ``DM`` and back, tens of microseconds per call; here each input and output is
a numpy array allocated (or handed in by the caller) once, parameter-like inputs are set once,
and a call copies only the inputs that change.

Two back ends, same numbers:

* the C entry point of the generated code (``int f(const double** arg, double** res,
  long long* iw, double* w, int mem)``) called through ``ctypes`` on the shared library of
  :func:`truckcool.codegen.library` (the fastest path);
* CasADi's own ``Function.buffer()`` when there is no compiled library (no compiler,
  ``TRUCKCOOL_NO_COMPILE=1``: the virtual machine), or for functions that are evaluated as they
  are (``compile=False``, e.g. ``mapaccum`` rolls of already compiled steps, which cannot be
  code-generated again).

Buffers hold CasADi's layout: the nonzeros of each input/output, column-major.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from truckcool.codegen import library

_DP = ctypes.POINTER(ctypes.c_double)
_LL = ctypes.c_longlong


@lru_cache(maxsize=128)
def _library(fun: ca.Function) -> Path | None:
    # library() generates the C source to find its hash: once per function object is enough.
    return library(fun)


class BufferedFunction:
    """Repeated calls of ``fun`` on numpy buffers bound once.

    Parameters
    ----------
    fun : casadi.Function
        The (symbolic) function. With ``compile=True`` it is compiled (disk-cached) and its C
        entry point called through ctypes; CasADi's buffers evaluate it where no library exists.
    fixed : mapping of int to array_like, optional
        Inputs set once (e.g. a parameter vector): ``{index: value}``. They can be changed later
        with :meth:`set_input`; calls do not touch them.
    compile : bool
        False: evaluate ``fun`` as given through ``Function.buffer()`` (for functions built from
        compiled pieces, such as ``mapaccum`` rolls).

    Attributes
    ----------
    inputs, outputs : list of numpy.ndarray
        Flat buffers (nonzeros, column-major) of every input and output.
    native : bool
        Whether calls run compiled code through ctypes.
    """

    def __init__(self, fun: ca.Function, fixed: Mapping[int, np.ndarray] | None = None, *,
                 compile: bool = True):
        self.fun = fun
        fixed = dict(fixed or {})
        self.inputs = [np.zeros(fun.nnz_in(i)) for i in range(fun.n_in())]
        self.outputs = [np.zeros(fun.nnz_out(i)) for i in range(fun.n_out())]
        self._free = [i for i in range(fun.n_in()) if i not in fixed]
        self._views: dict[int, np.ndarray] = {}
        lib = _library(fun) if compile else None
        self.native = lib is not None
        if self.native:
            self._bind_native(lib)
            # the pointer arrays are bound once: a call passes the same ctypes objects
            self._run_c = functools.partial(self._c, self._arg, self._res, self._iw, self._w, 0)
            self._run = self._run_native
        else:
            self._buf, self._run = fun.buffer()
        self._free_views: list[np.ndarray] = [self.inputs[i] for i in self._free]
        for i in range(fun.n_in()):
            self._attach_input(i)
        for i in range(fun.n_out()):
            self._attach_output(i)
        for i, value in fixed.items():
            self.set_input(i, value)

    # ----- binding
    def _bind_native(self, path: Path) -> None:
        lib = ctypes.CDLL(str(path))
        name = self.fun.name()
        entry = getattr(lib, name)
        entry.restype = ctypes.c_int
        sz = [_LL() for _ in range(4)]
        getattr(lib, f"{name}_work")(*(ctypes.byref(s) for s in sz))
        n_arg, n_res, n_iw, n_w = (max(int(s.value), 1) for s in sz)
        self._arg = (_DP * n_arg)()
        self._res = (_DP * n_res)()
        self._iw = (_LL * n_iw)()
        self._w = (ctypes.c_double * n_w)()
        self._lib = lib  # keeps the library loaded while the entry point is in use
        self._c = entry

    def _attach_input(self, i: int) -> None:
        arr = self.inputs[i]
        if self.native:
            self._arg[i] = arr.ctypes.data_as(_DP)
        else:
            self._buf.set_arg(i, memoryview(arr))
        rows, cols = self.fun.size1_in(i), self.fun.size2_in(i)
        dense = self.fun.sparsity_in(i).is_dense() and cols > 1
        # a matrix input takes a (rows, cols) array through a column-major view of its buffer
        self._views[i] = arr.reshape((rows, cols), order="F") if dense else arr
        if i in self._free:
            self._free_views[self._free.index(i)] = self._views[i]

    def _attach_output(self, i: int) -> None:
        arr = self.outputs[i]
        if self.native:
            self._res[i] = arr.ctypes.data_as(_DP)
        else:
            self._buf.set_res(i, memoryview(arr))

    @staticmethod
    def _check(arr: np.ndarray, nnz: int, what: str, writeable: bool = False) -> None:
        if (not isinstance(arr, np.ndarray) or arr.dtype != np.float64
                or not arr.flags.c_contiguous or arr.size != nnz
                or (writeable and not arr.flags.writeable)):
            raise ValueError(f"{what} must be a C-contiguous float64 array of {nnz} values"
                             f"{' (writeable)' if writeable else ''}, got "
                             f"{getattr(arr, 'dtype', type(arr))} shape {np.shape(arr)}")

    def bind_input(self, i: int, array: np.ndarray) -> None:
        """Evaluate input ``i`` straight from the caller's ``array`` (no copy; the caller keeps
        it alive and unchanged in layout). Its memory must hold CasADi's column-major nonzeros:
        e.g. a C-ordered (n, rows) numpy array for a (rows, n) input."""
        self._check(array, self.fun.nnz_in(i), f"input {i} of {self.fun.name()}")
        self.inputs[i] = array
        self._attach_input(i)

    def bind_output(self, i: int, array: np.ndarray) -> None:
        """Write output ``i`` straight into the caller's ``array`` (no copy; see
        :meth:`bind_input` for the layout)."""
        self._check(array, self.fun.nnz_out(i), f"output {i} of {self.fun.name()}", True)
        self.outputs[i] = array
        self._attach_output(i)

    def set_input(self, i: int, value) -> None:
        """Copy ``value`` into input ``i``: a (rows, cols) array, or its column-major nonzeros
        as a 1-D array."""
        value = np.asarray(value, dtype=float)
        if value.ndim <= 1:
            self.inputs[i][:] = value
        else:
            self._views[i][...] = value

    # ----- evaluation
    def __call__(self, *args) -> list[np.ndarray]:
        """Evaluate with new values of the free (not fixed) inputs, in index order.

        Returns the output buffers (flat, column-major); the next call overwrites them, so copy
        what you keep. Inputs not passed keep their last values.
        """
        if len(args) > len(self._free):
            raise TypeError(f"{self.fun.name()} takes {len(self._free)} free inputs, "
                            f"got {len(args)}")
        for k, (dst, value) in enumerate(zip(self._free_views, args, strict=False)):
            try:
                dst[...] = value  # the hot path: a vector, or a matrix of the input's shape
            except ValueError:
                self.set_input(self._free[k], value)
        self._run()
        return self.outputs

    def evaluate(self) -> None:
        """Evaluate on the buffers as they are (after :meth:`set_input` / bound arrays)."""
        self._run()

    def _run_native(self) -> None:
        if self._run_c() != 0:
            raise RuntimeError(f"{self.fun.name()} returned a nonzero status")

    def matrix(self, i: int) -> np.ndarray:
        """Output ``i`` as a (rows, cols) view of its buffer (dense outputs only)."""
        if not self.fun.sparsity_out(i).is_dense():
            raise ValueError(f"output {i} of {self.fun.name()} is not dense")
        return self.outputs[i].reshape((self.fun.size1_out(i), self.fun.size2_out(i)),
                                       order="F")

    def single(self, index: int = 0):
        """A callable ``f(*free_inputs) -> output index`` (the buffer; see ``__call__``).

        The lean path of the plant's 1 s stepper: the free inputs must be passed as arrays of
        their input's shape (vectors 1-D).
        """
        views, outputs, run = self._free_views, self.outputs, self._run

        def call(*args):
            for dst, value in zip(views, args, strict=False):
                dst[...] = value
            run()
            return outputs[index]
        return call
