"""The jit module's start-up promise: numba comes in without its BLAS probe (scipy.linalg)."""

from __future__ import annotations

import subprocess
import sys

CODE = """
import sys
import rtneat.jit
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import warm_up_core
warm_up_core(load_experiment("xor2-connected"))  # loads compiled code: numba's registries too
assert "numba.np.arraymath" in sys.modules
assert "scipy.linalg" not in sys.modules, "numba probed for BLAS by importing scipy.linalg"
import scipy.linalg  # the guard is gone: scipy imports as usual afterwards
from scipy import stats
print(float(stats.norm.cdf(0.0)))
"""


def test_numba_loads_without_importing_scipy_linalg_and_scipy_still_imports():
    done = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "0.5"
