"""The estimator's attitude filter: the gyro's integral pulled toward the IMU's quaternion."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ezr.control.estimator import AttitudeFilter

DT = 0.001


def _spin(rate: np.ndarray, ticks: int) -> list[Rotation]:
    """The true orientations of a body turning at a constant body-frame ``rate``."""
    rot, out = Rotation.identity(), []
    for _ in range(ticks):
        rot = rot * Rotation.from_rotvec(rate * DT)
        out.append(rot)
    return out


def _errors(
    tau_s: float, noise: float, gyro_bias: np.ndarray | None = None, turning: bool = True
) -> np.ndarray:
    """Each tick's angle [rad] between the filter's orientation and the truth."""
    rate = np.array([0.3, -0.5, 0.8]) if turning else np.zeros(3)
    bias = np.zeros(3) if gyro_bias is None else gyro_bias
    rng = np.random.default_rng(0)
    filt, errors = AttitudeFilter(DT, tau_s), []
    for truth in _spin(rate, 5000):
        quat = truth.as_quat(scalar_first=True) + noise * rng.standard_normal(4)
        quat /= np.linalg.norm(quat)
        estimate = Rotation.from_quat(filt.update(quat, rate + bias), scalar_first=True)
        errors.append((estimate * truth.inv()).magnitude())
    return np.array(errors)


def test_without_a_time_constant_the_imus_quaternion_is_taken_as_it_is() -> None:
    filt = AttitudeFilter(DT, 0.0)
    quat = np.array([0.5, 0.5, -0.5, 0.5])
    np.testing.assert_array_equal(filt.update(quat, np.array([9.0, 9.0, 9.0])), quat)


def test_it_follows_a_turning_body_with_exact_readings() -> None:
    # First-order rate integration, pulled to the exact quaternion: no drift, no lag.
    assert _errors(0.5, 0.0).max() < 1e-5


def test_it_leaves_the_quaternions_noise_at_sqrt_dt_over_two_tau() -> None:
    noise, tau = 0.002, 0.5
    raw = float(np.mean(_errors(0.0, noise)[1000:]))
    filtered = float(np.mean(_errors(tau, noise)[1000:]))
    assert filtered < raw * 1.5 * np.sqrt(DT / (2 * tau))
    assert filtered > raw * 0.5 * np.sqrt(DT / (2 * tau))


def test_a_gyro_bias_leaves_tau_times_the_bias() -> None:
    bias = np.array([0.0, 0.01, 0.0])  # rad/s, on a body at rest
    steady = _errors(0.5, 0.0, bias, turning=False)[-1]
    np.testing.assert_allclose(steady, 0.5 * 0.01, rtol=0.05)


def test_the_quaternions_sign_does_not_matter() -> None:
    filt = AttitudeFilter(DT, 0.5)
    quat = Rotation.from_rotvec([0.2, 0.1, -0.3]).as_quat(scalar_first=True)
    filt.update(quat, np.zeros(3))
    for _ in range(100):
        out = filt.update(-quat, np.zeros(3))
    assert min(np.abs(out - quat).max(), np.abs(out + quat).max()) < 1e-12
