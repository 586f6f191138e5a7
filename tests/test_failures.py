"""The loop's checks and failure reasons (msev_cli.failures): the texts that the logs record, and
the compiled copies that the compiled loop runs, the same as the Python functions."""

import numpy as np
import pytest

from msev_cli import compiled_loop, failures
from msev_cli.errors import SimulationFailure

EDGES = [0.0, -0.0, 0.5, -0.5, 0.5000000001, -0.7, 1e300, np.inf, -np.inf, np.nan]


def test_the_reasons_are_the_logged_texts():
    assert failures.loop_failure(failures.NONFINITE_OUTPUT, 3, np.nan, 0.5).reason == (
        "non-finite plant output"
    )
    failure = failures.loop_failure(failures.MAX_ERROR, 7, -1.23456, 0.5)
    assert (failure.step, failure.reason) == (7, "|tracking error| 1.235 exceeds max_error 0.5")
    assert failures.loop_failure(failures.NONFINITE_DU, 2, 0.0, np.inf).reason == (
        "non-finite control correction"
    )
    with pytest.raises(ValueError, match="not a failure"):
        failures.loop_failure(failures.DONE, 0, 0.0, 1.0)
    assert failures.numerical_reason(ZeroDivisionError("float division by zero")) == (
        "ZeroDivisionError: float division by zero"
    )
    assert failures.domain_reason({1: "NaN"}, 1) == "NaN"
    assert failures.domain_reason({1: "NaN"}, np.int64(5)) == "domain error code 5"
    assert failures.case_outcome(None) == ("complete", -1, "")
    assert failures.case_outcome(SimulationFailure(4, "x")) == ("failed", 4, "x")


@pytest.mark.parametrize("value", EDGES)
def test_the_compiled_checks_are_the_python_ones(value):
    for limit in (0.5, np.inf):
        assert compiled_loop._output_failure(value, limit) == failures.output_failure(value, limit)
        du, clipped = compiled_loop._bound_correction(value, limit)
        expected = failures.bound_correction(value, limit)
        assert np.float64(du).tobytes() == np.float64(expected[0]).tobytes()
        assert clipped == expected[1]
    assert compiled_loop._correction_failure(value) == failures.correction_failure(value)
