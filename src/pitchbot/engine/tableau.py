"""Butcher tableau of the Dormand-Prince 8(5,3) method with dense output.

The coefficients are read from scipy (a dependency of pitchbot), whose
``DOP853`` is the tight-tolerance reference the fast engine is tested
against, rather than re-typed by hand: one source of truth for ~300 digits.

The coefficient file is loaded on its own, by path, without importing the
``scipy.integrate`` package (about 0.5 s of start-up the engine does not need).
"""

import importlib.util
import sys

import numpy as np


def _load_coefficients():
    name = "scipy.integrate._ivp.dop853_coefficients"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec("scipy")  # finds the package without importing it
    if spec is not None and spec.submodule_search_locations:
        for root in spec.submodule_search_locations:
            path = f"{root}/integrate/_ivp/dop853_coefficients.py"
            file_spec = importlib.util.spec_from_file_location("_pitchbot_dop853_coefficients", path)
            if file_spec is not None and file_spec.loader is not None:
                try:
                    module = importlib.util.module_from_spec(file_spec)
                    file_spec.loader.exec_module(module)
                    return module
                except OSError:
                    continue
    return importlib.import_module(name)  # pragma: no cover - unusual scipy layout


_dop = _load_coefficients()

N_STAGES = 12
A = np.ascontiguousarray(_dop.A[:N_STAGES, :N_STAGES], dtype=np.float64)
B = np.ascontiguousarray(_dop.B, dtype=np.float64)
C = np.ascontiguousarray(_dop.C[:N_STAGES], dtype=np.float64)
E3 = np.ascontiguousarray(_dop.E3, dtype=np.float64)
E5 = np.ascontiguousarray(_dop.E5, dtype=np.float64)
D = np.ascontiguousarray(_dop.D, dtype=np.float64)
A_EXTRA = np.ascontiguousarray(_dop.A[N_STAGES + 1 :], dtype=np.float64)
C_EXTRA = np.ascontiguousarray(_dop.C[N_STAGES + 1 :], dtype=np.float64)

assert A_EXTRA.shape == (3, 16) and D.shape == (4, 16) and E5.shape == (13,)
