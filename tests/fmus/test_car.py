"""Seed 002 car components: plant, sensors, EKF (noise-free reproduces the truth)."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np

from fuzzycosim.controllers.car_ekf import measurement, measurement_jacobian, to_chained, transition
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.orchestrator.observer import Recorder


def _ekf_chain(tmp_path: Path, fmu_dir: Path, sensor_params: str) -> Execution:
    """Plant -> sensors -> EKF from (0, 0, 0.3), open-loop torques 2 and 1 N m, 1 s at 1e-4 s."""
    path = tmp_path / "car-ekf.yaml"
    path.write_text(textwrap.dedent(f"""
        name: car-ekf-chain
        stop_time: 1.0
        step_size: 0.0001
        components:
          plant: {{fmu: DiffDriveCar, parameters: {{"pose0[1]": 0.0, "pose0[2]": 0.0, "pose0[3]": 0.3}}}}
          sensors: {{fmu: CarSensors, parameters: {{{sensor_params}, "pose0[1]": 0.0, "pose0[2]": 0.0,
                    "pose0[3]": 0.3}}}}
          ekf: {{fmu: CarEKF, parameters: {{"pose0[1]": 0.0, "pose0[2]": 0.0, "pose0[3]": 0.3}}}}
        connections:
          - ["plant.pose[1]", "sensors.pose[1]"]
          - ["plant.pose[2]", "sensors.pose[2]"]
          - ["plant.pose[3]", "sensors.pose[3]"]
          - ["plant.eta[1]", "sensors.eta[1]"]
          - ["plant.eta[2]", "sensors.eta[2]"]
          - ["sensors.z[1]", "ekf.z[1]"]
          - ["sensors.z[2]", "ekf.z[2]"]
          - ["sensors.z[3]", "ekf.z[3]"]
          - ["sensors.u_meas", "ekf.u_meas"]
          - ["sensors.w_meas", "ekf.w_meas"]
    """))
    return Execution(load_system(path), fmu_dir, parameter_overrides={"plant.tau[1]": 2.0, "plant.tau[2]": 1.0})


def test_chained_form_and_jacobian() -> None:
    q = np.array([1.0, -2.0, 0.7])
    np.testing.assert_allclose(measurement(to_chained(q)), q, atol=1e-15)
    xi = to_chained(q)
    h = 1e-7
    fd = np.array([(measurement(xi + h * e) - measurement(xi - h * e)) / (2 * h) for e in np.eye(3)]).T
    np.testing.assert_allclose(measurement_jacobian(xi), fd, atol=1e-8)


def test_exact_discretisation_matches_closed_form_unicycle() -> None:
    q, u, w, T = np.array([0.5, 1.0, 0.3]), 1.2, 0.7, 0.05
    A, chi = transition(u, w, T)
    q2 = measurement(A @ to_chained(q) + chi)
    exact = [q[0] + u / w * (math.sin(q[2] + w * T) - math.sin(q[2])),
             q[1] - u / w * (math.cos(q[2] + w * T) - math.cos(q[2])), q[2] + w * T]
    np.testing.assert_allclose(q2, exact, atol=1e-15)


def test_noise_free_ekf_reproduces_the_true_pose(tmp_path: Path, fmu_dir: Path) -> None:
    """Plant -> sensors (noise 0) -> EKF, open-loop torques: the estimate equals the truth
    (to the Euler dead-reckoning-free exact transition: 1e-9 m over 1 s)."""
    ex = _ekf_chain(tmp_path, fmu_dir, "encoder_std: 0.0, compass_std: 0.0, position_std: 0.0")
    rec = Recorder(["plant.pose*", "ekf.pose_hat*", "ekf.P_diag*"])
    ex.add_observer(rec)
    ex.run()
    for i in (1, 2, 3):
        np.testing.assert_allclose(rec.series(f"ekf.pose_hat[{i}]"), rec.series(f"plant.pose[{i}]"), atol=1e-6)
    assert rec.series("plant.pose[1]")[-1] > 0.1  # the car moved
    assert np.all(rec.series("ekf.P_diag[1]") > 0)


def test_ekf_nees_consistent_on_a_noisy_run(tmp_path: Path, fmu_dir: Path) -> None:
    """Seeded sensor noise (encoders 0.05 rad/s, compass and position sqrt(3e-5)): the
    normalised estimation error squared NEES = e^T P^-1 e (chained form, e = xi_true -
    xi_hat) averaged over 1 s stays below the 95 % chi-square quantile for 3 degrees of
    freedom, 7.81 (the filter is not overconfident; with Q = 0.1 I it is conservative)."""
    ex = _ekf_chain(tmp_path, fmu_dir, "seed: 5")
    rec = Recorder(["plant.pose*", "ekf.xi_hat*", "ekf.P[*"])
    ex.add_observer(rec)
    ex.run()
    nees = []
    for k in range(100, len(rec.time)):
        q = np.array([rec.series(f"plant.pose[{i}]")[k] for i in (1, 2, 3)])
        e = to_chained(q) - np.array([rec.series(f"ekf.xi_hat[{i}]")[k] for i in (1, 2, 3)])
        e[0] = (e[0] + math.pi) % (2 * math.pi) - math.pi
        P = np.array([[rec.series(f"ekf.P[{i},{j}]")[k] for j in (1, 2, 3)] for i in (1, 2, 3)])
        nees.append(float(e @ np.linalg.solve(P, e)))
    mean = float(np.mean(nees))
    assert 0.0 < mean < 7.81, mean


def test_ekf_fmu_filterpy_and_written_out_filters_agree(tmp_path: Path, fmu_dir: Path) -> None:
    """The CarEKF FMU with ``use_filterpy = 1`` (filterpy's ExtendedKalmanFilter) and 0 (the
    same equations written out, the default) on the same seeded noisy chain."""
    out = {}
    for flag in (0, 1):
        ex = _ekf_chain(tmp_path, fmu_dir, "seed: 5")
        ex.overrides["ekf.use_filterpy"] = float(flag)
        rec = Recorder(["ekf.pose_hat*", "ekf.P[*"])
        ex.add_observer(rec)
        ex.run()
        out[flag] = rec.data.copy()
    assert out[0].shape == out[1].shape and out[0].shape[0] > 1000
    np.testing.assert_allclose(out[0], out[1], rtol=1e-8, atol=1e-12)
    assert not np.array_equal(out[0], out[1])  # two implementations (rounding differs), not one twice
