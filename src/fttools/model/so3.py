"""Rotations: SO(3)'s exponential and logarithm, batched (the spatial pose task's orientation).

A spatial arm's orientation error is the rotation vector of ``R_d Rᵀ``,
``e_ω = log(R_d Rᵀ)`` (:mod:`fttools.model.spatial`): the axis times the angle of the
rotation that takes the current orientation to the desired one, in the base frame.
It is the standard error of resolved-rate control because the angular velocity
``ω = k e_ω`` turns the end effector about that fixed axis (``R_d Rᵀ`` commutes with
``[e_ω]``), so the error shrinks along a straight line, as the paper's eq. (6)
asks of the position. A pose is stored as ``(p, log R)``, six numbers.

Every function takes leading batch axes: ``(..., 3)`` vectors, ``(..., 3, 3)`` matrices.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hat", "so3_exp", "so3_log", "so3_right_jacobian_inverse"]

#: Below this angle (radians) the series of ``sin θ/θ`` and ``(1 − cos θ)/θ²`` replace the
#: quotients, whose cancellation would cost digits: at ``θ = 1e-4`` the series' next
#: terms are ``θ⁴/120 ≈ 1e-18``, below round-off.
SMALL_ANGLE = 1e-4
#: Within this of ``π`` the logarithm takes the axis from the symmetric part of ``R``:
#: ``sin θ`` (the skew part's length) is then too small to give the axis to full
#: precision. At ``π − θ = 1e-3`` the skew part still carries 13 digits of ``θ``.
NEAR_PI = 1e-3


def hat(w) -> np.ndarray:
    """The skew matrix ``[w]`` with ``[w] v = w × v``, shape ``(..., 3, 3)``."""
    w = np.asarray(w, dtype=np.float64)
    zero = np.zeros(w.shape[:-1])
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    return np.stack(
        [
            np.stack([zero, -z, y], -1),
            np.stack([z, zero, -x], -1),
            np.stack([-y, x, zero], -1),
        ],
        -2,
    )


def so3_exp(w) -> np.ndarray:
    """The rotation ``exp([w])`` of rotation vectors ``w`` (Rodrigues' formula), ``(..., 3, 3)``.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools.model.so3 import so3_exp
    >>> so3_exp([0.0, 0.0, np.pi / 2]).round(12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    w = np.asarray(w, dtype=np.float64)
    theta2 = np.sum(w * w, axis=-1)
    theta = np.sqrt(theta2)
    small = theta < SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    K = hat(w)
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + a[..., None, None] * K + b[..., None, None] * (K @ K)


def so3_log(R) -> np.ndarray:
    """The rotation vector ``w`` with ``exp([w]) = R``, ``‖w‖ ≤ π``, shape ``(..., 3)``.

    The angle is ``atan2(‖v‖, (tr R − 1)/2)`` with ``v`` the skew part's vector
    (``sin θ`` times the axis), accurate at every angle; the axis is ``v/‖v‖``
    except within :data:`NEAR_PI` of a half turn, where it is read from the symmetric
    part ``(R + Rᵀ)/2 − cos θ I = (1 − cos θ) a aᵀ`` (its largest column), signed by
    ``v``. At exactly ``π`` both ``w`` and ``−w`` are logarithms; one is returned.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools.model.so3 import so3_exp, so3_log
    >>> w = np.array([0.3, -1.2, 2.0])
    >>> bool(np.allclose(so3_log(so3_exp(w)), w, rtol=0, atol=1e-14))
    True
    """
    R = np.asarray(R, dtype=np.float64)
    v = 0.5 * np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        -1,
    )
    s = np.linalg.norm(v, axis=-1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    theta = np.arctan2(s, c)
    small = theta < SMALL_ANGLE
    safe = np.where(small, 1.0, s)
    factor = np.where(small, 1.0 + theta * theta / 6.0, theta / safe)
    w = factor[..., None] * v
    near = theta > np.pi - NEAR_PI
    if np.any(near):
        Rn, cn, vn, tn = R[near], c[near], v[near], theta[near]
        B = 0.5 * (Rn + np.swapaxes(Rn, -1, -2)) - cn[:, None, None] * np.eye(3)
        k = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
        col = np.take_along_axis(B, k[:, None, None], axis=-1)[..., 0]
        axis = col / np.linalg.norm(col, axis=-1, keepdims=True)
        sign = np.where(np.sum(axis * vn, axis=-1) < 0, -1.0, 1.0)
        w[near] = (sign * tn)[:, None] * axis
    return w


def so3_right_jacobian_inverse(w) -> np.ndarray:
    """``J_r(w)⁻¹ = I + ½[w] + (1/θ² − (1 + cos θ)/(2θ sin θ)) [w]²``, shape ``(..., 3, 3)``.

    The derivative of the logarithm: where ``E = exp([w])`` moves by ``Ė = −E [ω]``
    (``E = R_d Rᵀ`` while the tool turns at ``ω``, ``Ṙ = [ω] R``), its rotation vector
    moves by ``ẇ = −J_r(w)⁻¹ ω``. So the pose error's derivative is
    ``∂e_ω/∂q = −J_r(e_ω)⁻¹ J_ω`` (:meth:`fttools.model.spatial.SpatialArm.error_derivative`),
    ``−J_ω`` only at ``e_ω = 0``. Below :data:`SMALL_ANGLE` the coefficient is its series
    ``1/12 + θ²/720``.
    """
    w = np.asarray(w, dtype=np.float64)
    theta2 = np.sum(w * w, axis=-1)
    theta = np.sqrt(theta2)
    small = theta < SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        exact = 1.0 / (safe * safe) - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(safe))
    c = np.where(small, 1.0 / 12.0 + theta2 / 720.0, exact)
    K = hat(w)
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + 0.5 * K + c[..., None, None] * (K @ K)
