"""Calling a compiled CasADi function through ctypes, with preallocated buffers.

``casadi.external`` called from Python costs tens of microseconds per call (argument conversion
to ``DM`` and back), more than the whole NMPC budget allows per SQP iteration. Here the C entry
point of the generated code (``int f(const double** arg, double** res, long long* iw,
double* w, int mem)``) is called directly on numpy buffers allocated once. Without a compiler
(:func:`truckcool.codegen.library` returns None) the CasADi function itself is called: slower,
same numbers.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import casadi as ca
import numpy as np

from truckcool.codegen import library

_DP = ctypes.POINTER(ctypes.c_double)
_LL = ctypes.c_longlong


class NativeFunction:
    """A CasADi function with dense inputs and outputs, callable on numpy arrays.

    Parameters
    ----------
    fun : casadi.Function
        Function with dense outputs (``densify`` them when building it).
    """

    def __init__(self, fun: ca.Function):
        self.fun = fun
        self.n_in, self.n_out = fun.n_in(), fun.n_out()
        self.in_shapes = [(fun.size1_in(i), fun.size2_in(i)) for i in range(self.n_in)]
        self.out_shapes = [(fun.size1_out(i), fun.size2_out(i)) for i in range(self.n_out)]
        for i in range(self.n_out):
            if not fun.sparsity_out(i).is_dense():
                raise ValueError(f"output {i} of {fun.name()} must be dense")
        self._lib_path: Path | None = library(fun)
        self._c = None
        if self._lib_path is not None:
            self._bind(self._lib_path)

    @property
    def native(self) -> bool:
        """Whether calls run compiled code (False: CasADi's virtual machine)."""
        return self._c is not None

    def _bind(self, path: Path) -> None:
        lib = ctypes.CDLL(str(path))
        name = self.fun.name()
        entry = getattr(lib, name)
        entry.restype = ctypes.c_int
        work = getattr(lib, f"{name}_work")
        sz = [_LL() for _ in range(4)]
        work(*(ctypes.byref(s) for s in sz))
        n_arg, n_res, n_iw, n_w = (max(int(s.value), 1) for s in sz)
        self._inputs = [np.zeros(r * c) for r, c in self.in_shapes]
        self._outputs = [np.zeros(r * c) for r, c in self.out_shapes]
        self._arg = (_DP * n_arg)(*[a.ctypes.data_as(_DP) for a in self._inputs])
        self._res = (_DP * n_res)(*[o.ctypes.data_as(_DP) for o in self._outputs])
        self._iw = (_LL * n_iw)()
        self._w = (ctypes.c_double * n_w)()
        self._lib = lib  # keep the library loaded as long as the buffers point into it
        self._c = entry

    def __call__(self, *args) -> list[np.ndarray]:
        """Evaluate; inputs are array-likes of the declared shapes, outputs fresh numpy arrays.

        Outputs keep their declared shape except that column vectors come back 1-D.
        """
        if self._c is None:
            out = self.fun(*args)
            out = out if isinstance(out, tuple) else (out,)
            return [self._shape(np.asarray(o, float).ravel(order="F"), i)
                    for i, o in enumerate(out)]
        for buf, a in zip(self._inputs, args, strict=True):
            # CasADi stores column-major; transposing a C-ordered array gives exactly that.
            buf[:] = np.asarray(a, float).T.ravel()
        status = self._c(self._arg, self._res, self._iw, self._w, 0)
        if status != 0:
            raise RuntimeError(f"{self.fun.name()} returned status {status}")
        return [self._shape(o.copy(), i) for i, o in enumerate(self._outputs)]

    def _shape(self, flat: np.ndarray, i: int) -> np.ndarray:
        rows, cols = self.out_shapes[i]
        return flat if cols == 1 else flat.reshape(cols, rows).T
