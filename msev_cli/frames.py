"""A case as a pandas DataFrame: one row per sample, indexed by time, one column per quantity.

The 2-D datasets become named columns: ``theta`` → ``a1…an, b1…bn, d1…dn`` (eq. 10, as
corrected); ``x`` (the aircraft's state, eq. 29) → ``u, v, w, p, q, r, phi, psi, theta, X, Y, Z``
(the state at the start of each sample; the final state of the run, row K, is left out);
``u`` on the aircraft → ``delta_A, delta_E, delta_R`` (eq. 30); ``gain`` → ``gain1…gainn``,
``xhat`` → ``xhat1…xhatn``, ``gust`` → ``gust_u, gust_v, gust_w``. One-dimensional datasets keep
their names. Used by :meth:`msev_cli.log.RunLog.frame` and :meth:`msev_cli.api.Result.frame`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["case_frame", "column_names"]


def column_names(name, width):
    """The column names of a 2-D dataset ``name`` of ``width`` columns."""
    from .state import INPUT_NAMES, STATE_NAMES

    if name == "theta" and width % 3 == 0:
        n = width // 3
        return [f"{p}{i}" for p in "abd" for i in range(1, n + 1)]
    if name == "x" and width == len(STATE_NAMES):
        return list(STATE_NAMES)
    if name == "u" and width == len(INPUT_NAMES):
        return list(INPUT_NAMES)
    if name == "gust" and width == 3:
        return ["gust_u", "gust_v", "gust_w"]
    return [f"{name}{i}" for i in range(1, width + 1)]


def case_frame(arrays, time):
    """The DataFrame of one case.

    Parameters
    ----------
    arrays : Mapping[str, ndarray]
        The case's datasets (``/cases/<case>/*`` of a log, or :attr:`CaseResult.arrays`).
    time : ndarray, shape (K,)
        The sample times t_k = kT [s].

    Returns
    -------
    pandas.DataFrame
        K rows indexed by ``t`` [s]; datasets with K + 1 rows (states) are cut to K.
    """
    import pandas as pd

    K = len(time)
    columns = {}
    for name, value in arrays.items():
        value = np.asarray(value)
        if value.ndim == 0 or value.shape[0] not in (K, K + 1):
            continue
        value = value[:K]
        if value.ndim == 1:
            columns[name] = value
        else:
            flat = value.reshape(K, -1)
            for col, label in zip(flat.T, column_names(name, flat.shape[1]), strict=True):
                columns[label] = col
    return pd.DataFrame(columns, index=pd.Index(np.asarray(time, dtype=float), name="t"))
