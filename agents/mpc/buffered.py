"""Zero-copy evaluation of a CasADi Function through ``Function.buffer()``."""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from negotiation.agents.mpc.solution import FloatArray


class Buffered:
    """A CasADi Function bound to persistent numpy arrays.

    Converting numpy arrays to ``DM`` costs about as much per argument as a warm-started
    SQP iteration; the buffer binds persistent numpy arrays instead. Write inputs into
    ``args[i][:]``, call the object, read ``res[j]``.
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        buf: Any
        buf, self._eval = fn.buffer()
        self._buf = buf
        self.args: list[FloatArray] = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.res: list[FloatArray] = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        # the buffers keep pointers into these arrays: never rebind them
        for i, a in enumerate(self.args):
            buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self.res):
            buf.set_res(i, memoryview(r))

    def __call__(self) -> None:
        """Evaluate with the current contents of ``args`` into ``res``."""
        self._eval()

    def stats(self) -> dict[str, Any]:
        """Solver statistics of the last evaluation."""
        return dict(self._buf.stats())
