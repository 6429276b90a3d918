import math

import numpy as np
import pytest

from tfs import PAPER, ParameterError, TFSParams


def test_paper_defaults():
    assert (PAPER.n_primitives, PAPER.gamma, PAPER.eps, PAPER.beta, PAPER.mu) == (20, 0.005, 0.005, 4.0, 3.0)
    tau = PAPER.tau
    assert tau.shape == (20,)
    np.testing.assert_allclose(tau[[0, 1, 2, -1]], [15.0, 19.4, 25.1, 2000.0], rtol=2e-3)
    np.testing.assert_allclose(np.diff(np.log(tau)), np.log(2000 / 15) / 19, rtol=1e-12)


@pytest.mark.parametrize(
    "field, value",
    [("gamma", 0.0), ("gamma", -1.0), ("eps", 0.0), ("beta", -4.0), ("tau_min", 0.0), ("tau_max", -1.0),
     ("gamma", math.nan), ("beta", math.inf), ("n_primitives", 0), ("n_primitives", 2.5), ("mu", -1.0),
     ("mu", math.nan), ("eps", "0.1")],
)
def test_invalid_values_name_the_field(field, value):
    with pytest.raises(ParameterError, match=field):
        TFSParams(**{field: value})


def test_tau_order_checked():
    with pytest.raises(ParameterError, match="tau_min"):
        TFSParams(tau_min=3000.0)


def test_frozen_and_round_trip():
    with pytest.raises(AttributeError):
        PAPER.beta = 1.0  # type: ignore[misc]
    assert TFSParams.from_dict(PAPER.to_dict()) == PAPER
    with pytest.raises(ParameterError, match="unknown"):
        TFSParams.from_dict({"betta": 4.0})


def test_time_scaling_scales_every_rate():
    fast = PAPER.time_scaled(2.0)
    assert (fast.beta, fast.mu, fast.tau_min, fast.tau_max) == (8.0, 6.0, 30.0, 4000.0)
    assert (fast.gamma, fast.eps) == (PAPER.gamma, PAPER.eps)
    with pytest.raises(ParameterError):
        PAPER.time_scaled(0.0)
