"""The loop-plant protocol: what the closed loop of Fig. 1 needs from a plant.

A plant kind (``plant.kind`` in the configuration) is a module of this package, listed in
:data:`msev_cli.plant.KINDS`, with these module-level names:

``SECTIONS``
    The top-level configuration sections that the kind reads besides ``plant`` and ``truth``
    (the aircraft: ``trajectory``, ``nominal``, ``disturbance``, ``mismatch``, ``prior``).
``validate(cfg) -> dict``
    Check the kind's sections of a composed configuration (a plain dict) and return them
    normalised, ``plant`` and ``truth`` included. It must load neither numba nor SciPy: it runs
    before every job of a sweep.
``default_samples(cfg) -> int or None``
    The number of samples K when the configuration leaves ``samples`` null.
``SAMPLE_FLOATS``
    ``(per_case, per_run)``: the float64 values per sample that the kind keeps for each case
    (its arrays and the random streams) and for the whole run (the nominal control, the
    linearisation), for the memory estimate of :func:`msev_cli.memory.estimate`.
``prediction_cost(config) -> (steps, step_seconds, prediction_seconds)``
    Only for a kind that searches the nominal control (``"nominal"`` in ``SECTIONS``): the cost
    of its prediction, which bounds ``horizon`` before any work
    (:func:`msev_cli.nominal.settings.check_horizon`).
``build(config, progress=False) -> LoopPlant``
    The loop plant of a validated configuration: the *true* plant that the loop flies, with
    everything the run needs from the *model* (the nominal control, the prior), and the
    ``scenario``'s events, which it applies to the truth only (:mod:`msev_cli.plant.scenario`:
    its compiled sample returns a negative code at an event's sample, and its
    :meth:`LoopPlant.compiled_resolve` changes the truth there).

The model (``plant``) is what the nominal control and the prior are computed on; the truth
(``truth``: null for the model itself, with the kind's mismatch, or the name of another
``conf/plant`` configuration of the same kind) is what the loop flies.

:class:`LoopPlant` is the interface of the object that ``build`` returns.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from ..errors import SimulationFailure
from ..failures import domain_reason

__all__ = ["LoopPlant"]


class LoopPlant(ABC):
    """The plant in the loop of Fig. 1, as the loop sees it.

    Per case, the loop calls :meth:`start`, then for k = 0 … K−1 :meth:`output` and
    :meth:`apply`, then :meth:`arrays` and :meth:`finish_case`. After every case it calls
    :meth:`finish_run` once. A plant that the compiled loop can fly (:mod:`msev_cli.compiled_loop`)
    also gives :meth:`compiled_args` and :meth:`domain_failure`; the compiled loop then steps
    the plant instead of :meth:`output` and :meth:`apply`.

    Attributes
    ----------
    kind : str
        The plant kind, recorded as the log's root attribute ``plant_kind``.
    output_units, input_units : str
        Units of the output deviation y and of the input deviation u; ``input_units`` is
        recorded as the log's root attribute of that name.
    input_symbol : str
        The input's symbol in matplotlib's mathtext (``$\\delta_E$``), for the report's axes:
        the log's root attribute ``input_symbol``.
    units : dict
        Units of the arrays of :meth:`arrays` (``"output"``/``"input"`` mean the two above).
    excitation_std : float
        Standard deviation of the white excitation that the loop adds to the input (0: none).
    groups : dict
        Run-level datasets for the log: HDF5 path → array or (array, units).
    attrs : dict
        Run-level group attributes for the log: group path → attributes.
    scenario_columns : tuple of (str, str)
        The kind's scenario quantities and their columns in the log's ``/scenario/events``
        (:func:`msev_cli.plant.scenario.events_table`); empty for a kind without any.
    scenario_units : tuple of str
        The units of those columns, in order.
    """

    kind: str = ""
    output_units: str = "1"
    input_units: str = "1"
    input_symbol: str = r"$u$"
    units: dict = {}
    #: standard deviation of the white excitation that the loop adds to the input
    excitation_std: float = 0.0
    scenario_columns: tuple = ()
    scenario_units: tuple = ()

    def __init__(self):
        self.groups, self.attrs = {}, {}

    @abstractmethod
    def start(self, samples, streams):
        """Reset for a new case of ``samples`` steps; ``streams(purpose)`` gives the random
        stream of a purpose (the same numbers in every case)."""

    @abstractmethod
    def output(self, k):
        """The true output deviation y(k) from its reference, before measurement noise."""

    @abstractmethod
    def apply(self, k, du):
        """Apply the correction Δu(k) over one sample; return the input deviation actually
        applied (after saturation)."""

    @abstractmethod
    def arrays(self):
        """Per-case arrays for the log (for example the state history)."""

    @abstractmethod
    def prior(self, order, adapts):
        """The model Θ = [a, b, d] of order ``order`` that a case starts from (``adapts``) or holds
        (not ``adapts``), or None for ``model.theta0``."""

    def input_limited(self, k):
        """Whether the plant's actuator limited the input of sample k beyond the loop's bound
        (the aircraft's servo: its rate limit acted), after :meth:`apply`; such a step counts as
        clipped (``du_clips``, :func:`msev_cli.failures.actuator_clip`). The compiled sample
        returns the same as its third value. False by default."""
        return False

    #: Whether the case flown next keeps a model (``simulate.run_case`` sets it before
    #: :meth:`start`; False for a model-free law): only then are its errors against the truth
    #: measured (:meth:`true_parameters`, :meth:`true_markov`), so a plant that works for the
    #: truth while it flies (JSBSim's linearisations in the loop) may skip that work.
    model_kept = True

    def true_parameters(self, samples):
        """The true plant's ARMAX parameters in force at each step, for the parameter error
        (docs/model.md, the health of the adaptive loop).

        Optional: a plant with known coefficients (the ARMAX test plant) returns [a, b, d] of
        the equation that produced y(k), each polynomial padded to the plant's own order m,
        shape (``samples``, 3m). None (the default): the plant has no true ARMAX parameters
        (the aircraft kinds)."""
        return None

    def true_markov(self, samples, length):
        """The true plant's first ``length`` Markov parameters h(1) … h(M) from the input
        deviation to the output deviation at each step, (``samples``, M), for the model error
        (:mod:`msev_cli.model_error`): by default those of B/A of :meth:`true_parameters`
        (:func:`~msev_cli.model_error.armax_markov`); None where the truth is not known."""
        rows = self.true_parameters(samples)
        if rows is None:
            return None
        from ..model_error import armax_markov

        return armax_markov(rows, rows.shape[1] // 3, length)

    def finish_case(self, arrays, metrics):  # noqa: B027 - optional, nothing by default
        """Add plant-specific datasets and metrics of one case, in place."""

    def finish_run(self, cases):  # noqa: B027 - optional, nothing by default
        """Add plant-specific run-level datasets (to :attr:`groups`) after every case."""

    def compiled_args(self):
        """The plant's arguments of the compiled loop, :func:`msev_cli.compiled_loop.run_steps`,
        for the case started.

        Optional: a plant that the compiled loop can fly returns its bundle (the aircraft's
        :class:`~msev_cli.plant.aircraft.loop_kernels.PlantArgs`, whose arrays are the plant's own
        state of the case, written in place), and gives its :meth:`domain_failure`.

        Returns
        -------
        PlantArgs or None
            None (the default): the case runs in the Python loop, through :meth:`output` and
            :meth:`apply`.
        """
        return None

    def compiled_resolve(self, k):
        """Do what sample k needs from Python before the compiled loop can do it.

        Optional, for a plant whose compiled sample can return ``NEEDS_PYTHON`` (a negative
        code: the aircraft in turbulence, at a grid point not yet discretised; any plant at the
        sample of a scenario's event, where it changes the truth): called by the
        compiled loop's driver before it does the sample again, after which it reads
        :meth:`compiled_args` anew. It raises the case's
        :class:`~msev_cli.errors.SimulationFailure` where the Python loop's :meth:`apply` would.
        """
        raise NotImplementedError(f"the {self.kind} plant's compiled step needs no Python")

    def domain_failure(self, k, code):
        """The failure of sample k, whose step took the plant out of its domain with ``code``.

        The compiled loop records it when the plant's compiled step returns the code; a plant's
        :meth:`apply` raises the same, so that both loops record the same step and reason. By
        default the step is k + 1 (the state that left) and the reason names the code
        (:func:`msev_cli.failures.domain_reason`).

        Parameters
        ----------
        k : int
            The sample.
        code : int
            The plant's non-zero domain code.

        Returns
        -------
        msev_cli.errors.SimulationFailure
        """
        return SimulationFailure(k + 1, domain_reason({}, code))
