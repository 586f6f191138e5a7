"""How the plant's hot kernels are compiled: :data:`plant_kernel`.

``numba.njit`` with numba's disk cache and NumPy's error model: a division by zero gives an
infinity or a NaN, as in NumPy, instead of the check before every division that Python's error
model needs to raise :class:`ZeroDivisionError`. The right-hand side divides about twenty
times (docs/benchmarks.md measures the gain); the results are bitwise those of Python's error
model wherever no divisor is zero. A non-finite state is caught by
:func:`msev_cli.plant.aircraft.integrate.domain_error` and recorded as the model's domain left, where a
ZeroDivisionError would have stopped the run.
"""

from numba import njit

__all__ = ["plant_kernel"]

#: The decorator of every compiled function of the plant.
plant_kernel = njit(cache=True, error_model="numpy")
