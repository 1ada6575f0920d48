"""The closed loop's BLAS threads: one while it runs (threadpoolctl)."""

from __future__ import annotations

import functools

import numpy  # noqa: F401  (numpy's and scipy's BLAS must be loaded when the controller below looks for them)
import scipy.linalg  # noqa: F401
from threadpoolctl import ThreadpoolController

_BLAS = ThreadpoolController()


def one_blas_thread(method):
    """Run a ClosedLoop method with one BLAS thread in the process (restored after). The loop's matrices are
    small (at most ~60 x 60): BLAS's other threads gain nothing there, but after a threaded call (in
    set_impedance, each env step) they spin and take a core from the other envs' processes: 1.3x the env
    steps per second at 2 envs on 2 cores (NOTES.md, session 12)."""

    @functools.wraps(method)
    def wrapped(*args, **kwargs):
        with _BLAS.limit(limits=1, user_api="blas"):
            return method(*args, **kwargs)

    return wrapped
