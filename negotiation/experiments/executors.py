"""Where batch work runs: this machine's process pool, or a Ray cluster.

Every batch command (``evaluate`` now; ``stress`` and ``sweep`` may reuse it) submits
picklable, module-level functions of picklable arguments to a
``concurrent.futures.Executor``, so the same code runs on either backend:

- ``process_pool(jobs, preload)``: ``jobs`` worker processes started from a forkserver
  that has imported the ``preload`` modules once (see ``negotiation.experiments.evaluation``);
- ``RayExecutor(address)``: each ``submit`` is one Ray task on the cluster at ``address``
  (``"local"`` starts a single-node cluster inside this process). Ray is the optional extra
  ``negotiation[ray]``; it is imported only here and only when asked for.

``open_executor(jobs, ray=...)`` picks one. Results do not depend on the backend: the work
is cut into the same tasks and each task is a pure function of its arguments.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any, TypeVar

T = TypeVar("T")

START_METHOD = "forkserver"
"""How local worker processes start: a clean fork without the parent's solver threads."""

LOCAL_RAY = "local"
"""The ``--ray`` value that starts a Ray cluster inside this process."""


@contextmanager
def process_pool(jobs: int, preload: Sequence[str] = ()) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``jobs`` worker processes from a forkserver that imported ``preload``."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    context = multiprocessing.get_context(START_METHOD)
    if preload:
        context.set_forkserver_preload(list(preload))
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        yield pool


def _call(fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
    """Run ``fn(*args, **kwargs)``: the body of every Ray task."""
    return fn(*args, **kwargs)


class RayExecutor(Executor):
    """A ``concurrent.futures.Executor`` whose tasks run on a Ray cluster.

    Args:
        address: a running cluster (``"auto"``, ``"ray://host:10001"`` or ``"host:6379"``,
            anything ``ray.init`` takes), or ``"local"`` to start one in this process.
        num_cpus: CPUs of the in-process cluster (``"local"`` only; ``None``: all).

    The executor connects in its constructor and disconnects in ``shutdown`` (or at the end
    of a ``with`` block) if it made the connection; a session that was already connected is
    left as it was. Each task asks for one CPU, so a cluster runs as many at once as it has
    CPUs.
    """

    def __init__(self, address: str, num_cpus: int | None = None) -> None:
        if not isinstance(address, str) or not address:
            raise ValueError(f"a Ray address is a non-empty string or 'local', got {address!r}")
        if num_cpus is not None and (not isinstance(num_cpus, int) or num_cpus < 1):
            raise ValueError(f"num_cpus must be an integer >= 1 or None, got {num_cpus!r}")
        try:
            import ray
        except ImportError:
            raise ValueError(
                "--ray needs the optional extra: pip install 'negotiation[ray]'"
            ) from None
        self._ray = ray
        self._owns_connection = not ray.is_initialized()
        if self._owns_connection:
            if address == LOCAL_RAY:
                ray.init(address="local", num_cpus=num_cpus, include_dashboard=False,
                         log_to_driver=False)
            else:
                ray.init(address=address, log_to_driver=False)
        self._task = ray.remote(num_cpus=1)(_call)

    @property
    def cpus(self) -> int:
        """CPUs the cluster has now (the number of tasks it runs at once)."""
        return int(self._ray.cluster_resources().get("CPU", 0))

    def submit(self, fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> Future[T]:
        """Run ``fn(*args, **kwargs)`` as one Ray task."""
        reference = self._task.remote(fn, args, kwargs)
        future: Future[T] = reference.future()
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Disconnect from the cluster (and stop an in-process one) if this executor connected."""
        if self._owns_connection and self._ray.is_initialized():
            self._ray.shutdown()
        self._owns_connection = False


@contextmanager
def open_executor(
    jobs: int, ray: str | None = None, preload: Sequence[str] = ()
) -> Iterator[Executor]:
    """The executor for a batch: a Ray cluster if ``ray`` names one, else a process pool.

    Args:
        jobs: local worker processes (ignored with ``ray``: the cluster's CPUs decide).
        ray: a Ray address or ``"local"``; ``None``: this machine's process pool.
        preload: modules the local pool's forkserver imports once.
    """
    if ray is None:
        with process_pool(jobs, preload) as pool:
            yield pool
        return
    executor = RayExecutor(ray, num_cpus=jobs if ray == LOCAL_RAY else None)
    try:
        yield executor
    finally:
        executor.shutdown()


@contextmanager
def ray_executor(address: str | None, jobs: int) -> Iterator[Executor | None]:
    """A ``RayExecutor`` for ``address``, or ``None`` (the caller's own pool) without one.

    ``jobs`` sizes the in-process cluster of ``address="local"``.
    """
    if address is None:
        yield None
        return
    with open_executor(jobs, ray=address) as executor:
        yield executor
