"""numpy held to its AVX2 kernels, so a seeded session takes the same course on any x86-64 host with AVX2.

numpy picks its vector kernels when it is imported, from the CPU it finds, and its AVX-512 kernels
for exp, log and arctan2 round differently from its AVX2 ones (sin, cos and sqrt do not). A
session's course can hang on those last bits (a trace's heading, a point near a mask's edge): on an
AVX-512 host, rows of the test-set table recorded on AVX2 hosts took other courses (paper-flowchart
D1 3003: 96 actions to the time limit instead of 19), and with numpy's AVX-512 kernels off the same
row replayed action for action and robot second for robot second. torch's over/under network gave
the same bits under AVX-512 and AVX2; ONNX Runtime, which runs the tracer, has no such switch
(README, reproducibility).

Every entry point calls `hold_numpy_to_avx2()` first (on x86-64 only: the names are numpy's x86
targets). A user who wants numpy's native kernels sets NPY_DISABLE_CPU_FEATURES themselves (even to
""): a value already set is left alone.
"""

from __future__ import annotations

import os
import platform
import sys

NUMPY_SWITCH = "NPY_DISABLE_CPU_FEATURES"
NUMPY_AVX512_TARGETS = "X86_V4 AVX512_ICL AVX512_SPR"  # numpy 2's AVX-512 dispatch targets (constraints.txt: numpy 2.4)


def hold_numpy_to_avx2() -> None:
    """Turn numpy's AVX-512 kernels off before numpy loads; if it has loaded already, run this process again with them off."""
    if NUMPY_SWITCH in os.environ or platform.machine().lower() not in ("x86_64", "amd64"):
        return
    os.environ[NUMPY_SWITCH] = NUMPY_AVX512_TARGETS
    if "numpy" in sys.modules:
        sys.stdout.flush()
        sys.stderr.flush()
        os.execv(sys.executable, sys.orig_argv)


def numpy_simd() -> str:
    """The vector instruction sets numpy dispatches to in this process, as numpy names them ("X86_V3")."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    found = [feature for feature in __cpu_dispatch__ if __cpu_features__.get(feature)]
    return " ".join(found) or "baseline"
