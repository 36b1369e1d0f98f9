"""numpy held to its AVX2 kernels: the arithmetic, and so a seeded course, of an AVX2 host on an AVX-512 one."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from config.numerics import NUMPY_SWITCH

ROOT = Path(__file__).resolve().parents[2]
CPU_FLAGS = Path("/proc/cpuinfo").read_text().split() if Path("/proc/cpuinfo").is_file() else []
# SHA-1 of numpy's exp over fixed numbers, as its AVX2 (and its baseline) kernels give it; its AVX-512 ones give a35042c86a08.
AVX2_EXP_SHA1 = "6782d6972bf2"
_EXP_DIGEST = "import hashlib, numpy as np; a = np.random.default_rng(0).random((1000, 64)); print(hashlib.sha1(np.exp(a).sum(axis=0).tobytes()).hexdigest()[:12])"


def _run(code: str, **env: str) -> str:
    clean = {k: v for k, v in os.environ.items() if k != NUMPY_SWITCH}
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env={**clean, **env}, capture_output=True, text=True, check=True, timeout=120
    )
    return done.stdout.strip()


@pytest.mark.skipif("avx2" not in CPU_FLAGS, reason="the held kernels are numpy's AVX2 ones")
def test_an_entry_point_that_loaded_numpy_first_runs_again_on_numpys_avx2_kernels():
    held = _run(f"import numpy; from config.numerics import hold_numpy_to_avx2; hold_numpy_to_avx2(); {_EXP_DIGEST}")
    assert held == AVX2_EXP_SHA1


@pytest.mark.skipif("avx512f" not in CPU_FLAGS, reason="only an AVX-512 host has other kernels to keep")
def test_a_users_own_numpy_setting_is_left_alone():
    native = _run(f"from config.numerics import hold_numpy_to_avx2; hold_numpy_to_avx2(); {_EXP_DIGEST}", **{NUMPY_SWITCH: ""})
    assert len(native) == 12 and native != AVX2_EXP_SHA1


@pytest.mark.skipif("avx512f" not in CPU_FLAGS, reason="only an AVX-512 host has other kernels to hold back")
def test_the_tests_themselves_run_on_the_held_kernels():
    from config.numerics import numpy_simd

    assert numpy_simd().split() == ["X86_V3"]
