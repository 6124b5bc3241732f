"""filterpy's ``KalmanFilter.update`` (Joseph form) for the estimator's calls, in the same
operations and order — the same ``dot`` products and ``kf.inv`` (numpy's inverse), so the state
and covariance are bit for bit filterpy's — without what the estimator never reads: the deep copy
of z, the posterior copies, the likelihood resets."""
from __future__ import annotations

from numpy import dot


def kalman_update(kf, z, R, H) -> None:
    """``kf.update(z, R=R, H=H)`` with an array R and an explicit H."""
    y = z - dot(H, kf.x)
    PHT = dot(kf.P, H.T)
    S = dot(H, PHT) + R
    SI = kf.inv(S)
    K = dot(PHT, SI)
    kf.x = kf.x + dot(K, y)
    I_KH = kf._I - dot(K, H)
    kf.P = dot(dot(I_KH, kf.P), I_KH.T) + dot(dot(K, R), K.T)
    kf.y, kf.S, kf.SI, kf.K, kf.z = y, S, SI, K, z
    kf._log_likelihood = kf._likelihood = kf._mahalanobis = None
