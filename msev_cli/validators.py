"""The small checks that every configuration section is validated with.

Each takes the dotted config key (for the message), the value and the rule's parameters, and
returns the value normalised (a float, an int, a list of floats) or raises
:class:`~msev_cli.errors.ConfigError` naming the key, the value and the rule. This module is a
leaf: it imports nothing of msev but the exceptions of :mod:`msev_cli.errors`, which import
nothing at all, so any module may use it without an import cycle.

There is one finite-number check, :func:`as_finite`; the others are built on it. An unknown key's
rule names the closest known ones (:func:`unknown_key_rule`, :func:`did_you_mean`).
"""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Mapping, Sequence

from .errors import ConfigError

__all__ = [
    "as_bool",
    "as_choice",
    "as_finite",
    "as_float",
    "as_float_list",
    "as_int",
    "as_mapping",
    "did_you_mean",
    "is_number",
    "range_text",
    "unknown_key_rule",
]

#: Where the keys are listed, for the rule of an unknown key.
KEYS_HELP = "msev run --help lists the keys"


def is_number(value) -> bool:
    """Whether ``value`` is a real number (numpy scalars included), booleans excluded."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def as_finite(key, value, rule="must be a finite number"):
    """Return ``value``, any finite real number (numpy scalars included), as a float; else raise
    ConfigError naming ``key`` with ``rule``."""
    if not is_number(value):
        raise ConfigError(key, value, rule)
    number = float(value)
    if not math.isfinite(number):
        raise ConfigError(key, value, rule)
    return number


def range_text(low=None, high=None, low_open=False, high_open=False) -> str:
    """`` >= 0 and < 1``: the text of a range rule, empty without bounds."""
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {high}")
    return (" " + " and ".join(parts)) if parts else ""


def as_float(key, value, low=None, high=None, low_open=False, high_open=False):
    """Return ``value`` as a finite float within the given range, or raise ConfigError."""
    rule = "must be a finite number" + range_text(low, high, low_open, high_open)
    number = as_finite(key, value, rule)
    if low is not None and (number < low or (low_open and number == low)):
        raise ConfigError(key, value, rule)
    if high is not None and (number > high or (high_open and number == high)):
        raise ConfigError(key, value, rule)
    return number


def as_int(key, value, minimum=None):
    """Return ``value`` (an int, a numpy integer or an integral float) as an int, or raise
    ConfigError naming ``key``."""
    rule = "must be an integer" + range_text(minimum)
    if isinstance(value, bool):
        raise ConfigError(key, value, rule)
    if not isinstance(value, numbers.Integral) and not as_finite(key, value, rule).is_integer():
        raise ConfigError(key, value, rule)
    value = int(value)
    if minimum is not None and value < minimum:
        raise ConfigError(key, value, f"must be an integer >= {minimum}")
    return value


def as_float_list(key, value, length=None, min_length=1, what="the model order"):
    """Return ``value`` as a list of finite floats, optionally of an exact ``length``."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise ConfigError(key, value, "must be a list of numbers")
    rule = "must be a list of finite numbers"
    out = []
    for item in value:
        try:
            out.append(as_finite(key, item))
        except ConfigError:
            raise ConfigError(key, value, rule) from None
    if length is not None and len(out) != length:
        raise ConfigError(key, value, f"must have length {length} ({what})")
    if len(out) < min_length:
        raise ConfigError(key, value, f"must have at least {min_length} element(s)")
    return out


def as_bool(key, value):
    """Return ``value`` if it is a boolean, else raise ConfigError."""
    if not isinstance(value, bool):
        raise ConfigError(key, value, "must be true or false")
    return value


def as_choice(key, value, choices):
    """Return ``value`` if it is one of ``choices``, else raise ConfigError listing them."""
    if value not in choices:
        raise ConfigError(key, value, f"must be one of {', '.join(map(str, choices))}")
    return value


def as_mapping(key, value):
    """Return ``value`` as a plain dict if it is a mapping (a config group), else raise."""
    if not isinstance(value, Mapping):
        raise ConfigError(key, value, "must be a config group (mapping)")
    return dict(value)


def did_you_mean(name, known, prefix="", suffix=""):
    """``"did you mean horizon?"``: the entries of ``known`` closest to ``name`` (difflib's
    ratio >= 0.6, at most three, best first), each between ``prefix`` and ``suffix``; ``""``
    when none is close."""
    words = sorted({str(k) for k in known} - {str(name)})
    matches = difflib.get_close_matches(str(name), words, n=3, cutoff=0.6)
    if not matches:
        return ""
    return f"did you mean {' or '.join(prefix + m + suffix for m in matches)}?"


def unknown_key_rule(name, known, prefix=""):
    """The rule of the unknown key ``name`` of a section whose keys are ``known``: ``"unknown key;
    did you mean order? (msev run --help lists the keys)"``, the suggestion only when one is
    close (:func:`did_you_mean`, each suggestion after ``prefix``)."""
    hint = did_you_mean(name, known, prefix)
    return f"unknown key{'; ' + hint if hint else ''} ({KEYS_HELP})"
