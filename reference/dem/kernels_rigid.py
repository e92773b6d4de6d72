"""Compiled rigid-clump arithmetic (numba) for one body: the same operations as the array
statements of reference/dem/rigid.py (the time.implementation = "numpy" path), without numpy's per-call
overhead on 3-vectors, which dominated the step (measured: ~1 ms of numpy calls per step for a
257-sphere clump against ~0.1 ms here). tests/test_dem_bodies.py checks the two agree.
Quaternions q = (w, x, y, z); X = [x_cm, q] (7,), V = [v_cm, L, w] (9,).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def axes(q):
    """Rotation matrix (3, 3), columns e_x, e_y, e_z, of the unit quaternion q (4,)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    Q = np.empty((3, 3))
    Q[0, 0], Q[1, 0], Q[2, 0] = w * w + x * x - y * y - z * z, 2 * (x * y + w * z), 2 * (x * z - w * y)
    Q[0, 1], Q[1, 1], Q[2, 1] = 2 * (x * y - w * z), w * w - x * x + y * y - z * z, 2 * (y * z + w * x)
    Q[0, 2], Q[1, 2], Q[2, 2] = 2 * (x * z + w * y), 2 * (y * z - w * x), w * w - x * x - y * y + z * z
    return Q


@njit(cache=True)
def omega(L, q, I):
    """w = sum_k (L . e_k / I_k) e_k (3,); a zero moment carries no rotation."""
    Q = axes(q)
    w = np.zeros(3)
    for k in range(3):
        if I[k] > 0:
            c = (L[0] * Q[0, k] + L[1] * Q[1, k] + L[2] * Q[2, k]) / I[k]
            for a in range(3):
                w[a] += c * Q[a, k]
    return w


@njit(cache=True)
def _half(q, w, dt):
    """q + dt (0, w) q, normalised."""
    out = np.empty(4)
    out[0] = q[0] - dt * (w[0] * q[1] + w[1] * q[2] + w[2] * q[3])
    out[1] = q[1] + dt * (q[0] * w[0] + w[1] * q[3] - w[2] * q[2])
    out[2] = q[2] + dt * (q[0] * w[1] + w[2] * q[1] - w[0] * q[3])
    out[3] = q[3] + dt * (q[0] * w[2] + w[0] * q[2] - w[1] * q[1])
    return out / np.sqrt(out @ out)


@njit(cache=True)
def advance(X, V, A, I, h):
    """First half of the rigid-body velocity Verlet: (X(t+h) (7,), V at the half step (9,))
    with the quaternion advanced by one Richardson-extrapolated step."""
    vcm = V[:3] + 0.5 * h * A[:3]
    L = V[3:6] + 0.5 * h * A[3:6]
    q = X[3:7]
    w = omega(L, q, I)
    dtq = 0.5 * h
    qfull = _half(q, w, dtq)
    qhalf = _half(q, w, 0.5 * dtq)
    w = omega(L, qhalf, I)
    qhalf = _half(qhalf, w, 0.5 * dtq)
    q1 = 2.0 * qhalf - qfull
    q1 = q1 / np.sqrt(q1 @ q1)
    X1, Vh = np.empty(7), np.empty(9)
    X1[:3], X1[3:] = X[:3] + h * vcm, q1
    Vh[:3], Vh[3:6], Vh[6:] = vcm, L, w
    return X1, Vh


@njit(cache=True)
def finish(X1, Vh, A, I, h):
    """Second half kick: V(t+h) (9,), with w from the new orientation."""
    V1 = np.empty(9)
    V1[:3] = Vh[:3] + 0.5 * h * A[:3]
    V1[3:6] = Vh[3:6] + 0.5 * h * A[3:6]
    V1[6:] = omega(V1[3:6], X1[3:7], I)
    return V1


@njit(cache=True)
def atoms(X, V, d):
    """Sphere positions and velocities (N, 3) of a clump with body-frame offsets d (N, 3)."""
    Q = axes(X[3:7])
    n = d.shape[0]
    x, v = np.empty((n, 3)), np.empty((n, 3))
    w0, w1, w2 = V[6], V[7], V[8]
    for i in range(n):
        r0 = Q[0, 0] * d[i, 0] + Q[0, 1] * d[i, 1] + Q[0, 2] * d[i, 2]
        r1 = Q[1, 0] * d[i, 0] + Q[1, 1] * d[i, 1] + Q[1, 2] * d[i, 2]
        r2 = Q[2, 0] * d[i, 0] + Q[2, 1] * d[i, 1] + Q[2, 2] * d[i, 2]
        x[i, 0], x[i, 1], x[i, 2] = X[0] + r0, X[1] + r1, X[2] + r2
        v[i, 0] = V[0] + w1 * r2 - w2 * r1
        v[i, 1] = V[1] + w2 * r0 - w0 * r2
        v[i, 2] = V[2] + w0 * r1 - w1 * r0
    return x, v


@njit(cache=True)
def wrench(X, d, F, T):
    """Body force and torque about x_cm (6,) from sphere forces F and torques T (N, 3)."""
    Q = axes(X[3:7])
    out = np.zeros(6)
    for i in range(d.shape[0]):
        r0 = Q[0, 0] * d[i, 0] + Q[0, 1] * d[i, 1] + Q[0, 2] * d[i, 2]
        r1 = Q[1, 0] * d[i, 0] + Q[1, 1] * d[i, 1] + Q[1, 2] * d[i, 2]
        r2 = Q[2, 0] * d[i, 0] + Q[2, 1] * d[i, 1] + Q[2, 2] * d[i, 2]
        out[0] += F[i, 0]
        out[1] += F[i, 1]
        out[2] += F[i, 2]
        out[3] += r1 * F[i, 2] - r2 * F[i, 1] + T[i, 0]
        out[4] += r2 * F[i, 0] - r0 * F[i, 2] + T[i, 1]
        out[5] += r0 * F[i, 1] - r1 * F[i, 0] + T[i, 2]
    return out
