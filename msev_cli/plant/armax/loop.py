"""The known linear test plant A(q⁻¹)y = B(q⁻¹)u + D(q⁻¹)e, eq. (6), for proving the estimator.

It is simulated in the observer canonical form of eqs. (4)-(8) (see
:func:`msev_cli.innovations.observer_form`), which reproduces the ARMAX difference equation
exactly. As a plant kind (``kind: armax``, :mod:`msev_cli.plant.loop`) it reads no section besides
``plant`` and ``truth``; a case that does not adapt holds the model's true parameters.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ...errors import ConfigError
from ...validators import as_float, as_float_list
from ..loop import LoopPlant
from ..presets import truth_section
from ..scenario import Schedule
from ..scenario import validate as validate_scenario
from . import scenario as truth_events

__all__ = ["SAMPLE_FLOATS", "SECTIONS", "ArmaxPlant", "build", "default_samples", "from_config", "validate",
           "validate_plant"]  # fmt: skip

#: Sections the kind reads besides ``plant`` and ``truth``.
SECTIONS = ("scenario",)


#: float64 values per sample: per case the output, the input's three series and the two errors
#: against the truth (the parameter and the model error), nothing per run.
SAMPLE_FLOATS = (1 + 3 + 2, 0)


def validate_plant(section: Mapping, *, T=None, T_key="T", key="plant") -> dict:
    """Check a plant section of ``kind: armax``; return it with floats, or raise ConfigError
    naming the key (``key`` is ``plant`` or ``truth``)."""
    out = dict(section)
    for name in ("a", "b", "d"):
        value = section.get(name)
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise ConfigError(f"{key}.{name}", value, "must be a list of numbers (may be empty)")
        out[name] = as_float_list(f"{key}.{name}", value, min_length=0)
    if not out["b"]:
        raise ConfigError(f"{key}.b", section.get("b"), "must have at least one coefficient")
    for name in ("noise_std", "excitation_std"):
        out[name] = as_float(f"{key}.{name}", section.get(name), low=0.0)
    out["load"] = as_float(f"{key}.load", section.get("load", 0.0))
    return out


def validate(cfg: Mapping) -> dict:
    """The kind's sections of a composed configuration, checked: ``plant`` and ``truth``."""
    plant = validate_plant(cfg["plant"])
    truth = truth_section(cfg.get("truth"), plant)
    truth = None if truth is None else validate_plant(truth, key="truth")
    flown = plant if truth is None else truth
    scenario = validate_scenario(cfg.get("scenario"), truth_events.quantities(flown),
                                 cfg["samples"], cfg["T"], "armax")  # fmt: skip
    return {"plant": plant, "truth": truth, "scenario": scenario}


def default_samples(cfg: Mapping):
    """No default: ``conf/plant/armax.yaml`` sets ``samples``."""
    return None


def from_config(section: Mapping, *, T=None) -> ArmaxPlant:
    """The plant of a validated section (``T`` is not used: the plant is discrete)."""
    return ArmaxPlant(section["a"], section["b"], section["d"], section["noise_std"],
                      section["excitation_std"], section.get("load", 0.0))  # fmt: skip


def build(config: Mapping, progress=False) -> ArmaxPlant:
    """The loop plant of a validated configuration: the truth (the model unless ``truth`` names
    another plant), holding the model's parameters as the prior of the cases that do not adapt
    (with ``model.integral: constant``, and the constant c of its load)."""
    model = from_config(config["plant"])
    model.constant = config["model"].get("integral", "none") == "constant"
    truth = model if config.get("truth") is None else from_config(config["truth"])
    truth.model = model
    truth.excitation_std = model.excitation_std
    truth.events = list((config.get("scenario") or {}).get("events") or [])
    truth.T = float(config["T"])
    return truth


def stacked(a, b, d, order):
    """[a, b, d] as one vector of 3·``order`` entries, each polynomial padded with zeros (or
    truncated) to ``order`` coefficients."""
    out = np.zeros((3, int(order)))
    for row, v in zip(out, (a, b, d), strict=True):
        m = min(len(v), len(row))
        row[:m] = v[:m]
    return out.ravel()


class ArmaxPlant(LoopPlant):
    """ARMAX plant for the closed loop: y(k) = Hx(k) + e(k) + L, x(k+1) = Φx(k) + Ψu(k) + Γe(k).

    Parameters
    ----------
    a, b, d : sequence of float
        Coefficients of A, B, D in eq. (7), any lengths.
    noise_std : float
        Standard deviation of the white innovation e(k).
    excitation_std : float
        Standard deviation of the white excitation the loop adds to the input.
    load : float
        L, a constant load on the output (0: none): A(y − L) = B u + D e, i.e.
        A y = B u + D e + A(1)L, the model with the constant c = A(1)L of ``model.integral:
        constant``.
    """

    kind = "armax"
    output_units = "1"
    input_units = "1"
    units = {"u": "input"}

    #: Whether :meth:`true_theta` includes the constant c (``model.integral: constant``).
    constant = False

    def __init__(self, a, b, d, noise_std=1.0, excitation_std=1.0, load=0.0):
        super().__init__()
        self.a, self.b, self.d = (np.asarray(v, dtype=float) for v in (a, b, d))
        self.noise_std = float(noise_std)
        self.excitation_std = float(excitation_std)
        self.load = float(load)
        from ...innovations import observer_form  # compiled: loaded with the plant, not with
        # the validation of a configuration

        self.phi, self.psi, self.gamma, self.h = observer_form(self.a, self.b, self.d)
        self.model = self
        #: the scenario's events (validated) and the sampling period they are timed by
        self.events, self.T = [], 1.0

    @property
    def scenario_columns(self):
        """The columns of the log's ``/scenario/events``: this plant's coefficients."""
        return truth_events.columns({"a": self.a, "b": self.b, "d": self.d})

    @property
    def scenario_units(self):
        """The units of :attr:`scenario_columns`' columns: all dimensionless."""
        return ("1",) * sum(len(c.split(",")) for _, c in self.scenario_columns)

    @property
    def own_order(self):
        """The plant's order m: the length of its longest polynomial."""
        return max(len(self.a), len(self.b), len(self.d))

    def true_theta(self, order):
        """The true parameters [a, b, d] of eq. (10), each padded with zeros (or truncated) to
        ``order`` coefficients; with :attr:`constant`, then c = A(1)·L of the load."""
        out = stacked(self.a, self.b, self.d, order)
        if not self.constant:
            return out
        return np.append(out, (1.0 + self.a.sum()) * self.load)

    def true_parameters(self, samples):
        """The truth in force at each step (:meth:`~msev_cli.plant.scenario.Schedule.regimes`:
        the plant's coefficients, and after each of the scenario's events the new ones, from
        the step after the event's sample on), [a, b, d] each padded to :attr:`own_order`:
        shape (``samples``, 3m). The load's c is not in it, as the logged ``theta`` has no ĉ."""
        m = self.own_order
        initial = {"a": self.a, "b": self.b, "d": self.d}
        regimes = Schedule(self.events, self.T).regimes(
            initial, lambda coefficients, events, k: truth_events.updated(coefficients, events)
        )
        rows = np.empty((int(samples), 3 * m))
        for first, c in regimes:
            rows[first:] = stacked(c["a"], c["b"], c["d"], m)
        return rows

    def prior(self, order, adapts):
        """A case that does not adapt holds the model's true parameters; the others start from
        ``model.theta0``."""
        return None if adapts else self.model.true_theta(order)

    def start(self, samples, streams):
        """Reset the state and draw the innovations from the ``plant`` stream."""
        from . import kernels  # compiled: loaded with a case, not to validate a configuration

        self._kernels = kernels
        n = len(self.psi)
        self._args = kernels.ArmaxArgs(
            phi=np.ascontiguousarray(self.phi), psi=np.ascontiguousarray(self.psi),
            gamma=np.ascontiguousarray(self.gamma), h=np.ascontiguousarray(self.h, dtype=float),
            x=np.zeros(n), e=self.noise_std * streams("plant").standard_normal(samples),
            u=np.zeros(samples), scratch=np.zeros(n), load=self.load, y=np.zeros(samples),
            event_at=np.array([-1], dtype=np.int64),
        )  # fmt: skip
        self._model = (self.phi, self.psi, self.gamma)
        # the scenario's events: the compiled sample stops at each, for compiled_resolve
        self._schedule = Schedule(self.events, self.T)
        self._coefficients = {"a": self.a, "b": self.b, "d": self.d}
        self._args.event_at[0] = self._schedule.first()

    def output(self, k):
        """The true output y(k) (its reference is 0)."""
        return self._kernels.loop_output(self._args, k)

    def apply(self, k, du):
        """Apply input u(k) = du and advance the state; returns the input applied."""
        model = (self.phi, self.psi, self.gamma)
        if any(new is not old for new, old in zip(model, self._model, strict=True)):
            # a subclass changed the plant (docs/extending.md): step the new one
            self._model = model
            self._args = self._args._replace(
                **{name: np.ascontiguousarray(v, dtype=float)
                   for name, v in zip(("phi", "psi", "gamma"), model, strict=True)}
            )  # fmt: skip
        code, u, _ = self._kernels.loop_apply(self._args, k, float(du))
        while code == self._kernels.NEEDS_PYTHON:
            self.compiled_resolve(k)
            code, u, _ = self._kernels.loop_apply(self._args, k, float(du))
        return u

    def compiled_resolve(self, k):
        """The scenario's events that act from sample k, on the case's plant: the new
        coefficients' Φ, Ψ, Γ in the bundle and the state restated from the history
        (:func:`~msev_cli.plant.armax.scenario.restate`); the plant's own coefficients (the
        next case's start, the model's parameters) stay as they are."""
        from ...innovations import observer_form

        self._coefficients = truth_events.updated(self._coefficients, self._schedule.due(k))
        a, b, d = (self._coefficients[name] for name in truth_events.NAMES)
        phi, psi, gamma, _ = observer_form(a, b, d)
        args = self._args
        truth_events.restate(args.x, a, b, d, args.y, args.u, args.e, k)
        self._args = args._replace(phi=np.ascontiguousarray(phi), psi=np.ascontiguousarray(psi),
                                   gamma=np.ascontiguousarray(gamma))  # fmt: skip
        self._args.event_at[0] = self._schedule.after(k)

    def compiled_args(self):
        """The plant's :class:`~msev_cli.plant.armax.kernels.ArmaxArgs` for the case started
        (its own state), for :func:`msev_cli.compiled_loop.run_steps`; None for a subclass
        whose own ``output`` or ``apply`` the compiled loop would not run."""
        cls = type(self)
        if cls.output is not ArmaxPlant.output or cls.apply is not ArmaxPlant.apply:
            return None
        return self._args

    def arrays(self):
        """Per-case arrays for the log: the total input, which equals the deviation here."""
        return {"u": self._args.u.copy()}
