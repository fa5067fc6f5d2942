"""The facts of the machine that a measurement depends on, for benchmarks and sweeps to state beside it."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np


def blas_kernel() -> str:
    """The OpenBLAS kernel NumPy picked for this CPU ("unknown" where NumPy's wheel bundles none).

    Kernels round differently in the last bits, and marginal physics episodes with them: the same seed can
    end otherwise on another CPU (BENCHMARKS.md, the five-finger expert). ``OPENBLAS_CORETYPE`` picks one.
    """
    for lib in sorted(Path(np.__file__).parent.parent.glob("numpy.libs/libscipy_openblas*.so*")):
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename"):
            get = getattr(ctypes.CDLL(str(lib)), name, None)
            if get is not None:
                get.restype = ctypes.c_char_p
                return get().decode()
    return "unknown"
