"""The networks' forward passes (Eq. 2.22-2.24) as compiled loops in one fixed order.

A layer is y_r = sum_k W_rk x_k + b_r (Eq. 2.22-2.23, Q = [W b] row-major in theta), ReLU (Eq. 2.24) between
hidden layers and none on the output. Each y_r is summed term by term in k's order, the bias added last, with no
fused multiply-add (numba contracts none without fastmath): the same bits on every x86-64 CPU. A matrix product
through numpy would go to BLAS, whose kernels OpenBLAS picks per CPU (`OPENBLAS_CORETYPE`), each with its own
blocking and FMA use, so a chaotic episode would walk differently from one machine to the next.

`shapes` is the (layers, 2) int64 array of each layer's (rows, cols) of Q, `layer_shape_array(sizes)`.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def layer_shape_array(sizes: list[int]) -> np.ndarray:
    """(layers, 2) int64: (rows, cols) of each layer's Q = [W b] for layer widths `sizes` (input first)."""
    return np.array([(sizes[k + 1], sizes[k] + 1) for k in range(len(sizes) - 1)], dtype=np.int64).reshape(-1, 2)


@njit(cache=True)
def _layer(theta, offset, rows, cols, x, relu):
    """One affine layer of Q = theta[offset : offset + rows * cols] (row-major) on x (cols - 1,)."""
    y = np.empty(rows)
    for r in range(rows):
        base = offset + r * cols
        acc = 0.0
        for k in range(cols - 1):
            acc += theta[base + k] * x[k]
        acc += theta[base + cols - 1]
        if relu and acc < 0.0:
            acc = 0.0
        y[r] = acc
    return y


@njit(cache=True)
def forward_vector(theta, shapes, x):
    """The network's output (sizes[-1],) for one input x (sizes[0],)."""
    y = np.empty(x.shape[0])
    for k in range(x.shape[0]):
        y[k] = x[k]
    offset = 0
    last = shapes.shape[0] - 1
    for layer in range(shapes.shape[0]):
        rows, cols = shapes[layer, 0], shapes[layer, 1]
        y = _layer(theta, offset, rows, cols, y, layer < last)
        offset += rows * cols
    return y


@njit(cache=True)
def forward_rows(theta, shapes, X):
    """The network's outputs (m, sizes[-1]) for m inputs X (m, sizes[0]), row by row."""
    out = np.empty((X.shape[0], shapes[shapes.shape[0] - 1, 0]))
    for row in range(X.shape[0]):
        out[row] = forward_vector(theta, shapes, X[row])
    return out


@njit(cache=True)
def gp_sequential_decisions(theta, shapes, obs, polygon_order, relative_order, phases_start):
    """GP's six swing decisions (1 swing, 0 stance), the legs deciding in `polygon_order`, each seeing the phases
    decided before it: obs (6, n) per leg, its six phase entries from `phases_start` in the leg's
    `relative_order`."""
    phase = np.empty(6)
    for leg in range(6):
        phase[leg] = obs[leg, phases_start]  # own phase: leg-relative entry 0
    o = np.empty(obs.shape[1])
    for n in range(polygon_order.shape[0]):
        leg = polygon_order[n]
        for k in range(obs.shape[1]):
            o[k] = obs[leg, k]
        for k in range(6):
            o[phases_start + k] = phase[relative_order[leg, k]]
        phase[leg] = 1.0 if forward_vector(theta, shapes, o)[0] > 0.0 else 0.0
    return phase
