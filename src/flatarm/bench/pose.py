"""The pose of a link from its markers: a weighted least-squares rigid fit (2-D Kabsch)."""

from __future__ import annotations

import numpy as np

from ..base.errors import MeasurementError
from ..model.kinematics import placed


def rigid_fit(xy: np.ndarray, local: np.ndarray):
    """Least-squares rigid pose (Kabsch) of a link from its markers, per frame.

    Parameters
    ----------
    xy : ndarray (N, K, 2)
        Measured marker positions (m); NaN markers are left out of that frame's fit.
    local : ndarray (K, 2)
        Marker positions in the link frame (m).

    Returns
    -------
    angle : ndarray (N,)
        Absolute angle of the link (rad).
    origin : ndarray (N, 2)
        Position of the link frame's origin (its joint) (m).
    residual : ndarray (N,)
        RMS distance between the fitted and measured markers (m).
    """
    xy = np.asarray(xy, dtype=float)
    local = np.asarray(local, dtype=float)
    w = np.all(np.isfinite(xy), axis=2).astype(float)  # (N, K)
    if np.any(w.sum(axis=1) < 2):
        i = int(np.flatnonzero(w.sum(axis=1) < 2)[0])
        raise MeasurementError(f"frame {i + 1}: fewer than 2 markers seen, no pose")
    X = np.where(w[..., None] > 0, xy, 0.0)
    wn = w / w.sum(axis=1, keepdims=True)
    cx = np.einsum("nk,nkd->nd", wn, X)
    cl = wn @ local  # (N, 2)
    P = X - cx[:, None, :]
    Q = local[None] - cl[:, None, :]
    # 2-D Kabsch: the rotation angle maximising sum w (Q_k rotated . P_k)
    sxx = np.einsum("nk,nk->n", w, Q[..., 0] * P[..., 0] + Q[..., 1] * P[..., 1])
    sxy = np.einsum("nk,nk->n", w, Q[..., 0] * P[..., 1] - Q[..., 1] * P[..., 0])
    angle = np.arctan2(sxy, sxx)
    origin = cx - placed(cl, angle, np.zeros(2))
    fitted = placed(local, angle[:, None], origin[:, None, :])
    err2 = np.where(w > 0, np.sum((fitted - X) ** 2, axis=-1), 0.0)
    residual = np.sqrt(err2.sum(axis=1) / w.sum(axis=1))
    return np.unwrap(angle), origin, residual

