"""The scenario's events on the ARMAX test plant (``kind: armax``): new coefficients.

An event sets ``a``, ``b`` or ``d`` of the true plant (the flown one: ``truth``, else ``plant``),
each a list as long as the true plant's own (its order in that polynomial); a polynomial that
the event does not name keeps its coefficients. From the event's sample k_e on, the output
follows the new difference equation

    y(k) = −a′₁y(k−1) − … − a′ₙy(k−n) + b′₁u(k−1) + … + b′ₙu(k−n) + e(k) + d′₁e(k−1) + …

for every k > k_e, on the outputs, inputs and innovations that the plant had (y(k_e) and those
before are the old plant's). In the observer canonical form of eqs. (4)–(8) that the plant is
simulated in, this is Φ′, Ψ′, Γ′ from k_e on and the state's components 2…n recomputed from
that history with the new coefficients (:func:`restate`); the first, x₁(k_e) = y(k_e) − e(k_e),
is kept. The model (``fixed``'s true parameters, the prior) keeps the coefficients of ``plant``.

Nothing here loads numba: it is imported to validate a configuration.
"""

from __future__ import annotations

import numpy as np

from ..scenario import vector_rule

__all__ = ["columns", "quantities", "restate", "updated"]

#: The polynomials an event may set.
NAMES = ("a", "b", "d")


def quantities(truth):
    """The quantities of the true plant's section ``truth`` (validated) and their rules: each of
    :data:`NAMES`, a list of its length."""
    return {name: vector_rule(len(truth[name]), f"the true plant's {name} has {len(truth[name])}")
            for name in NAMES}  # fmt: skip


def columns(truth):
    """The quantities' columns of the log's ``/scenario/events`` (``a1, a2, b1, …``)."""
    return tuple((name, ",".join(f"{name}{i + 1}" for i in range(len(truth[name]))))
                 for name in NAMES if len(truth[name]))  # fmt: skip


def updated(coefficients, events):
    """The coefficients ``{"a": …, "b": …, "d": …}`` after ``events`` (validated, acting in the
    order given): each polynomial an event names replaced by its new coefficients, the others
    kept. A new dict; the argument is not changed."""
    out = dict(coefficients)
    for event in events:
        out.update({name: np.asarray(event[name], dtype=float) for name in NAMES if name in event})
    return out


def restate(x, a, b, d, y, u, e, k):
    """The observer-form state x(k) of the coefficients ``a, b, d`` (padded to n = ``x.size``)
    from the history y, u, e before k: components 2…n recomputed, x₁ kept (in place).

    x_i(k) = Σ_{j=i}^{n} [−a_j y(k+i−1−j) + b_j u(k+i−1−j) + d_j e(k+i−1−j)] (1-based i, j;
    samples before 0 are 0, the plant's start at rest).
    """
    n = x.size
    coeffs = np.zeros((3, n))
    for row, v in zip(coeffs, (a, b, d), strict=True):
        row[: len(v)] = v
    for i in range(1, n):
        total = 0.0
        for j in range(i, n):
            m = k + i - j - 1
            if m >= 0:
                total += -coeffs[0, j] * y[m] + coeffs[1, j] * u[m] + coeffs[2, j] * e[m]
        x[i] = total
    return x
