"""The estimator's Kalman update (estimation/kf_update.py) is filterpy's, bit for bit."""
import copy

import numpy as np
from filterpy.kalman import KalmanFilter

from missionbot.estimation.kf_update import kalman_update


def test_the_update_equals_filterpys_bit_for_bit_on_random_filters():
    rng = np.random.default_rng(3)
    for trial in range(200):
        n, m = 12, int(rng.integers(1, 3))
        kf = KalmanFilter(dim_x=n, dim_z=2)
        a = rng.normal(size=(n, n))
        kf.P = a @ a.T + np.eye(n) * 0.01
        kf.x = rng.normal(size=(n, 1))
        theirs = copy.deepcopy(kf)
        H, z = rng.normal(size=(m, n)), rng.normal(size=(m, 1))
        R = np.eye(m) * rng.uniform(1e-4, 1.0)
        theirs.update(z, R=R, H=H)
        kalman_update(kf, z, R, H)
        assert np.array_equal(kf.x, theirs.x) and np.array_equal(kf.P, theirs.P), trial
        assert np.array_equal(kf.K, theirs.K) and np.array_equal(kf.y, theirs.y)
