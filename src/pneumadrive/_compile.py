"""The one way kernels are compiled: numba nopython, cached on disk, NumPy error model.

The NumPy error model lets a division by zero give inf (caught by the loop's health
check) instead of a Python exception check on every division in the hot path.
"""

from numba import njit


def kernel(fn):
    """Compile ``fn`` as a cached nopython kernel."""
    return njit(cache=True, error_model="numpy")(fn)
