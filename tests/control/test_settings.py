"""Bad controller settings: one line naming the value and its valid range."""

import numpy as np
import pytest

import flatarm
from flatarm.control import Controller, ControlSettings, ControlSettingsError


@pytest.mark.parametrize("kwargs, message", [
    ({"delay_samples": -1}, r"control.delay_samples = -1 must be an integer in \[0, 100\] \(samples\)"),
    ({"delay_samples": 1.5}, r"control.delay_samples = 1.5 must be an integer in \[0, 100\]"),
    ({"encoder_counts": 0}, r"control.encoder_counts = 0 must be an integer in \[1, 2147483648\] \(counts per rev"),
    ({"encoder_counts": [16384, 0, 4096]}, r"control.encoder_counts = 0 must be an integer in \[1, 2147483648\]"),
    ({"rate_hz": 0.0}, r"control.rate_hz = 0.0 must be a number in \[0.001, 100000\] Hz"),
    ({"rate_hz": float("nan")}, r"control.rate_hz = nan must be a number in \[0.001, 100000\] Hz"),
    ({"noise_rad": -1e-4}, r"control.noise_rad = -0.0001 must be a number in \[0, 1\] rad"),
    ({"settle_tolerance_rad": 0.0}, r"control.settle_tolerance_rad = 0.0 must be a number in \[1e-12, 1\] rad"),
    ({"decay_rate_per_s": 600.0}, r"control.decay_rate_per_s = 600.0 must be a number in \[0, 500\] 1/s"),
    ({"feedforward": "sampled"}, r"control.feedforward = 'sampled' must be one of \('continuous', 'held'\)"),
    ({"weights": ([1.0] * 6, [1.0, 0.0])}, r"control.weights.torque has smallest eigenvalue 0: it must be positive "
                                           r"definite \(every eigenvalue > 0\)"),
    ({"weights": ([1.0] * 5 + [-1.0], [1.0, 1.0])}, r"control.weights.state has smallest eigenvalue -1: it must be "
                                                    r"positive semi-definite \(every eigenvalue >= 0\)"),
    ({"weights": (np.eye(6), [[1.0, 2.0], [0.0, 1.0]])}, r"control.weights.torque has shape \(2, 2\): it must be a "
                                                        "symmetric square matrix"),
    ({"weights": {"state": np.eye(6)}}, r"control.weights has keys \['state'\]: it needs exactly 'state' and 'torque'"),
])
def test_bad_settings_are_refused_in_one_line(kwargs, message):
    with pytest.raises(ControlSettingsError, match=message) as info:
        ControlSettings(**kwargs)
    assert "\n" not in str(info.value)


def test_rate_below_twice_the_highest_natural_frequency_is_refused(paper):
    plan = flatarm.plan(paper)
    highest = float(np.max(plan.arm.natural_frequencies))  # the torque drive's one elastic mode, 1.419 Hz
    with pytest.raises(ControlSettingsError, match=r"control.rate_hz = 2.8 must be in \[2.83882, 100000\] Hz: at least "
                                                   r"twice the highest natural frequency of the arm and its drive "
                                                   r"\(1.41941 Hz\)"):
        Controller(plan, ControlSettings(rate_hz=2.8, decay_rate_per_s=0.0))
    assert 2 * highest == pytest.approx(2.83882, rel=1e-5)
    Controller(plan, ControlSettings(rate_hz=2.9, decay_rate_per_s=0.0))  # just above: accepted


def test_weights_of_the_wrong_size_are_refused(paper):
    with pytest.raises(ControlSettingsError, match=r"control.weights.state has shape \(4, 4\): it must be "
                                                   r"\(6, 6\)"):
        Controller(flatarm.plan(paper), ControlSettings(weights=(np.eye(4), np.eye(2))))
    with pytest.raises(ControlSettingsError, match=r"control.encoder_counts = \[16384, 16384\] must be one count or "
                                                   r"one per joint \(3\)"):
        Controller(flatarm.plan(paper), ControlSettings(encoder_counts=(16384, 16384)))


def test_given_weights_replace_brysons(paper):
    plan = flatarm.plan(paper)
    Q, R = np.diag([1e6, 1e6, 1e8, 1e3, 1e3, 1e5]), np.diag([50.0, 50.0])
    c = Controller(plan, ControlSettings(weights=(np.diag(Q), np.diag(R))))
    np.testing.assert_array_equal(c.weights[0], Q)
    assert not np.allclose(c.gains, Controller(plan).gains)
