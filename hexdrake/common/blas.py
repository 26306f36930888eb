"""One BLAS kernel and one BLAS thread for the linear algebra of a training, so that its numbers do not depend on
the machine.

An episode's per-tick arithmetic uses no BLAS (hexdrake.control.network_kernels, hexdrake.contract.frames). CMA-ES
does: nevergrad's CMA (pycma) samples and adapts its covariance through numpy's BLAS, whose kernels OpenBLAS picks
per CPU, each with its own blocking and FMA use, and splits over threads; its candidates then differ in their last
bits between machines from the third generation on, and the training with them. So the command entry points
(`python -m hexdrake.<command>`) pin OpenBLAS's portable SSE3 kernel, which every x86-64 CPU runs, before numpy
loads (`pin_blas_kernel`), and the trainer runs CMA-ES on one BLAS thread (`one_blas_thread`).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

from threadpoolctl import threadpool_limits

#: The OpenBLAS kernel every command runs (OPENBLAS_CORETYPE): SSE3 only, so any x86-64 CPU can run it.
PINNED_CORETYPE = "Prescott"


def pin_blas_kernel() -> None:
    """Sets OPENBLAS_CORETYPE to PINNED_CORETYPE, replacing the machine's choice. OpenBLAS reads it when numpy
    loads, so this must run first: the command shims call it before importing anything else."""
    os.environ["OPENBLAS_CORETYPE"] = PINNED_CORETYPE


def blas_kernel_pinned() -> bool:
    """Whether this process was started with the pinned kernel (a notebook that loaded numpy first was not)."""
    return os.environ.get("OPENBLAS_CORETYPE") == PINNED_CORETYPE


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Runs the block with BLAS on one thread: a product split over threads sums in an order that depends on how
    many there are."""
    with threadpool_limits(limits=1, user_api="blas"):
        yield
