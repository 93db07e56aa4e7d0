"""Butcher tableau of the Dormand-Prince 8(5,3) method with dense output.

The coefficients are read from scipy (a dependency of pitchbot), whose
``DOP853`` is the tight-tolerance reference the fast engine is tested
against, rather than re-typed by hand: one source of truth for ~300 digits.
"""

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop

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
