"""The facts of the machine that a measurement depends on, for benchmarks and sweeps to state beside it."""

from __future__ import annotations

import ctypes
import os
import platform
from pathlib import Path

import numpy as np


def blas_kernel() -> str:
    """The OpenBLAS kernel NumPy picked for this CPU ("unknown" where no bundled scipy-openblas is found:
    NumPy built against another BLAS, or a wheel whose layout this does not know).

    Kernels round differently in the last bits, and marginal physics episodes with them: the same seed can
    end otherwise on another CPU (BENCHMARKS.md, the five-finger expert). ``OPENBLAS_CORETYPE`` picks one.
    """
    site = Path(np.__file__).parent.parent
    # Linux wheels keep it in numpy.libs/, macOS wheels in numpy/.dylibs/, Windows wheels in numpy.libs/ as a DLL.
    libs = [*site.glob("numpy.libs/*scipy_openblas*"), *site.glob("numpy/.dylibs/*scipy_openblas*")]
    for lib in sorted(libs):
        try:
            dll = ctypes.CDLL(str(lib))
        except OSError:  # not loadable here
            continue
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename"):
            get = getattr(dll, name, None)
            if get is not None:
                get.restype = ctypes.c_char_p
                return get().decode()
    return "unknown"


def describe(cores: bool = False) -> str:
    """The machine's architecture (with its core count when ``cores``), Python version and OpenBLAS kernel,
    as benchmark sections and sweep trials state them."""
    arch = f"{platform.machine()}, {os.cpu_count()} cores" if cores else platform.machine()
    return f"{arch}, Python {platform.python_version()}, OpenBLAS kernel {blas_kernel()}"
