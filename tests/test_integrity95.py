"""The 95 % radius: right for any 2×2 covariance (against sampling), and the summary's
inside_radius95 — judged on the simulator's true pose — catches an estimator that claims more
than it has."""
import numpy as np
import pytest

from missionbot.config.robot import load_robot
from missionbot.estimation.ekf import PoseEstimator
from missionbot.estimation.radius import point_covariance, radius95
from missionbot.config.mission import load_mission
from missionbot.wiring.run import RunOptions, run_mission
from missionbot.config.scenario import GpsSpec, Scenario

from test_fault_suite import ROOT


@pytest.mark.parametrize("cov", [[[1.0, 0.0], [0.0, 1.0]], [[1.0, 0.3], [0.3, 0.2]], [[0.01, 0.0], [0.0, 1e-6]]])
def test_the_radius_holds_95_percent_of_samples(cov):
    samples = np.random.default_rng(3).multivariate_normal([0.0, 0.0], cov, 100_000)
    inside = float(np.mean(np.hypot(*samples.T) <= radius95(np.array(cov))))
    assert inside == pytest.approx(0.95, abs=0.01)


def test_a_point_ahead_of_the_axle_carries_the_heading_error():
    P3 = np.diag([0.01 ** 2, 0.01 ** 2, np.radians(2.0) ** 2])
    assert radius95(point_covariance(P3, 0.0, 1.0, 0.0)) > 2.0 * radius95(point_covariance(P3, 0.0, 0.0, 0.0))


@pytest.mark.sim
def test_inside_radius95_catches_an_overconfident_radius(tmp_path, monkeypatch):
    honest = PoseEstimator.radius95
    monkeypatch.setattr(PoseEstimator, "radius95", lambda self, *a: 0.05 * honest(self, *a))  # claims 20× more
    summary = run_mission(load_mission(ROOT / "missions" / "demo.yaml"), load_robot(),
                          RunOptions(db=str(tmp_path / "j.db"), record=False, max_sim_s=300,
                                     scenario=Scenario(gps=GpsSpec(model="rtk_float"))))
    shares = [w["inside_radius95"] for w in summary["waypoints"]]
    assert all(s is not None for s in shares) and max(shares) < 0.5
