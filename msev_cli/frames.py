"""A case as a pandas DataFrame: one row per sample, indexed by time, one column per quantity.

The 2-D datasets become named columns: ``theta`` → ``a1…an, b1…bn, d1…dn`` (eq. 10, as
corrected); ``x`` (the aircraft's state, eq. 29) → ``u, v, w, p, q, r, phi, psi, theta, X, Y, Z``
(the state at the start of each sample; the final state of the run, row K, is left out);
``u`` on the aircraft → ``delta_A, delta_E, delta_R`` (eq. 30); ``gain`` → ``gain1…gainn``,
``xhat`` → ``xhat1…xhatn``, ``gust`` → ``gust_u, gust_v, gust_w``. One-dimensional datasets keep
their names.

:class:`CaseTables` holds ``frame(case)`` and ``metrics``, written once for the two result types:
:class:`msev_cli.simulate.RunResult` (a run in memory) and :class:`msev_cli.log.RunLog` (a log
read from disk).
"""

from __future__ import annotations

import numpy as np

__all__ = ["CaseTables", "case_frame", "column_names"]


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


class CaseTables:
    """``frame(case)`` and ``metrics`` of a run's cases, whether held in memory or read from a log.

    The mixin of :class:`msev_cli.simulate.RunResult` and :class:`msev_cli.log.RunLog`. A class
    that uses it gives ``cases`` (the case names, in the order run), ``time`` (t_k = kT [s]),
    ``_case_arrays(name)`` (the case's datasets, name -> array) and ``_case_record(name)``
    (its ``status``, ``failed_step``, ``metrics`` and ``du_clips``), and may set ``_where`` (how
    a "no such case" error names it).
    """

    _where = ""

    def _check_case(self, name):
        if name not in self.cases:
            raise KeyError(f"no case {name!r}{self._where}; cases: {', '.join(self.cases)}")

    def frame(self, name):
        """Case ``name`` as a pandas DataFrame indexed by time, the 2-D datasets as named columns
        (:func:`case_frame`); KeyError for a case the run does not have."""
        self._check_case(name)
        return case_frame(self._case_arrays(name), self.time)

    @property
    def metrics(self):
        """One row per case, indexed by its name: ``status``, ``failed_step`` (-1 when none), the
        metrics (:data:`msev_cli.metrics.METRICS`, in that order, then any other), and
        ``du_clips`` (the steps whose Δu was clipped at the case's bound)."""
        import pandas as pd

        from .metrics import METRICS

        rows = []
        for name in self.cases:
            record = self._case_record(name)
            values = record["metrics"]
            order = [m for m in METRICS if m in values] + [m for m in values if m not in METRICS]
            rows.append({"case": name, "status": record["status"],
                         "failed_step": record["failed_step"],
                         **{m: float(values[m]) for m in order},
                         "du_clips": record["du_clips"]})  # fmt: skip
        if not rows:
            return pd.DataFrame(columns=["status", "failed_step", "du_clips"]).rename_axis("case")
        return pd.DataFrame(rows).set_index("case")
