"""Exceptions that msev turns into one-line messages, never tracebacks."""


class MsevError(Exception):
    """Base class of the errors that the CLI reports as one line and a non-zero exit.

    ``exit_code`` is the command's exit status: 1 for a failure of the work itself, 2 for input
    refused before any work (:class:`ConfigError`, :class:`UsageError`), as argparse and Hydra
    use 2 for a bad command line.
    """

    exit_code = 1


class ConfigError(MsevError, ValueError):
    """A configuration value breaks a rule.

    Parameters
    ----------
    key : str
        Dotted config key, for example ``"model.order"``.
    value : object
        The offending value, as given.
    rule : str
        What the value must satisfy, for example ``"must be an integer >= 1"``.
    """

    exit_code = 2

    def __init__(self, key, value, rule):
        self.key, self.value, self.rule = key, value, rule
        super().__init__(f"invalid config: {key}={value!r}: {rule}")

    def __reduce__(self):
        # picklable, so that a worker process can send it back (a parallel msev tune's trial)
        return type(self), (self.key, self.value, self.rule)


class UsageError(MsevError):
    """A command line refused before any work: a bad argument of ``msev tune`` or ``msev report``,
    or an override that Hydra could not compose. The message is the whole line (after ``msev:``);
    the exit status is 2."""

    exit_code = 2


class LogError(MsevError):
    """A file is not a readable msev log (missing, corrupt, foreign or too new)."""


class SimulationFailure(MsevError):
    """A numerical failure inside a case: divergence, NaN, a singular matrix, a stall.

    The simulation catches it, stops that case and records ``step`` and ``reason`` in the log.
    """

    def __init__(self, step, reason):
        self.step, self.reason = int(step), str(reason)
        super().__init__(f"step {self.step}: {self.reason}")
