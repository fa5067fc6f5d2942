"""The machine facts that benchmarks and sweeps state: the OpenBLAS kernel, which decides marginal episodes."""

import os
import platform
import subprocess
import sys

import pytest

from fm2gym.machine import blas_kernel


def test_blas_kernel_names_the_kernel_that_openblas_coretype_picks():
    if blas_kernel() == "unknown":
        pytest.skip("this NumPy bundles no scipy-openblas")
    if platform.machine().lower() not in ("x86_64", "amd64"):
        pytest.skip("Haswell is an x86-64 kernel")
    out = subprocess.run(
        [sys.executable, "-c", "from fm2gym.machine import blas_kernel; print(blas_kernel())"],
        env={**os.environ, "OPENBLAS_CORETYPE": "Haswell"},
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.strip() == "Haswell"


def test_describe_names_the_machine_python_and_kernel():
    import os
    import platform

    from fm2gym.machine import blas_kernel, describe

    tail = f"Python {platform.python_version()}, OpenBLAS kernel {blas_kernel()}"
    assert describe() == f"{platform.machine()}, {tail}"
    assert describe(cores=True) == f"{platform.machine()}, {os.cpu_count()} cores, {tail}"
