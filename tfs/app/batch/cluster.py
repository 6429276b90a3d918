"""Where batch jobs run: a plain loop, or a ``dask.distributed`` cluster (an embedded ``LocalCluster`` by default).

Every job is a pure function of its arguments (no shared state; a campaign's pushes are drawn from per-run
seeds before submission), so the outputs do not depend on which worker ran what: a cluster gives the serial
loop's bytes whatever the worker count. Results come back to the client as each task completes; the client
writes them (:mod:`tfs.app.batch.engine`), so a worker that dies loses only the task it was running, which the
scheduler runs again on another worker.

The compiled TFS stepper is built once per worker process: :class:`StepperPlugin` builds (or loads from the
on-disk cache, :mod:`tfs.codegen`) the step for the paper's primitive count when the worker starts, and
:func:`tfs.stepper.compiled.compiled_step` keeps it for every later task of that process.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence

__all__ = ["SerialRunner", "DaskRunner", "StepperPlugin", "require_distributed", "open_runner", "add_cluster_options",
           "worker_plugin", "CLUSTER_INSTALL"]

CLUSTER_INSTALL = 'pip install "tfs-imitation[cluster]"'
"""The command that installs the optional ``dask[distributed]`` dependency."""


def require_distributed():
    """The ``distributed`` module, or a clear error naming the pip command.

    Returns
    -------
    module
        ``distributed``.

    Raises
    ------
    RuntimeError
        When ``dask[distributed]`` is not installed.
    """
    try:
        import distributed
    except ImportError:
        raise RuntimeError("running on a Dask cluster needs dask[distributed], which is not installed: "
                           f"{CLUSTER_INSTALL} (or run with --serial)") from None
    return distributed


class SerialRunner:
    """The jobs one after the other in this process (``--serial``)."""

    workers = 1
    """Worker count (one: this process)."""

    def map_unordered(self, fn: Callable, argslist: Sequence[tuple]) -> Iterator[tuple[int, object]]:
        """``(k, fn(*argslist[k]))`` for every k, in order.

        Parameters
        ----------
        fn : callable
            The function.
        argslist : sequence of tuple
            Its arguments, one tuple per call.

        Returns
        -------
        iterator of (int, object)
            Index and result.
        """
        for k, a in enumerate(argslist):
            yield k, fn(*a)


class DaskRunner:
    """The jobs as tasks on a ``dask.distributed`` client, yielded as they complete.

    Parameters
    ----------
    client : distributed.Client
        The connected client.
    """

    def __init__(self, client) -> None:
        self.client = client

    @property
    def workers(self) -> int:
        """Workers the scheduler knows now."""
        try:
            info = self.client.scheduler_info(n_workers=-1)
        except TypeError:  # distributed before 2025: every worker is listed
            info = self.client.scheduler_info()
        return len(info["workers"])

    def map_unordered(self, fn: Callable, argslist: Sequence[tuple]) -> Iterator[tuple[int, object]]:
        """``(k, fn(*argslist[k]))`` as each task completes; a task lost with its workers more often than the
        scheduler allows comes back as ``("failed", message, {})``.

        Parameters
        ----------
        fn : callable
            The function (run through :func:`tfs.app.batch.engine.guarded` by the engine).
        argslist : sequence of tuple
            Its arguments, one tuple per task.

        Returns
        -------
        iterator of (int, object)
            Index and result.
        """
        distributed = require_distributed()
        futures = {}
        for k, a in enumerate(argslist):
            futures[self.client.submit(fn, *a, pure=False, key=f"tfs-task-{k}-{os.urandom(4).hex()}")] = k
        try:
            for fut in distributed.as_completed(list(futures)):
                k = futures.pop(fut)
                try:
                    result = fut.result()
                except Exception as exc:  # KilledWorker: the task took its workers down too often
                    result = ("failed", f"the task was lost with its worker ({type(exc).__name__}: {exc})", {})
                fut.release()
                yield k, result
        finally:
            for fut in futures:  # interrupted: the tasks not finished are cancelled
                fut.cancel()


class StepperPlugin:
    """A Dask worker plugin: the compiled TFS stepper, the fitting modules (and the robot modules) loaded once when
    a worker starts.

    Parameters
    ----------
    n_primitives : tuple of int
        Primitive counts whose compiled step is built.
    robots : bool
        Also import Pinocchio and the robot modules (campaigns).
    """

    name = "tfs-stepper"

    def __init__(self, n_primitives: tuple[int, ...] = (), robots: bool = False) -> None:
        self.n_primitives = tuple(int(n) for n in n_primitives)
        self.robots = robots

    def setup(self, worker=None) -> None:
        """Build the compiled steps in the worker's process.

        Parameters
        ----------
        worker : distributed.Worker, optional
            The worker (unused).
        """
        import tfs.datasets  # noqa: F401  (the modules every job imports, loaded before the first task)
        import tfs.model  # noqa: F401
        import tfs.replay  # noqa: F401
        from tfs.stepper.compiled import compiled_step

        for n in self.n_primitives:
            compiled_step(n)
        if self.robots:
            import robots.control  # noqa: F401

    def teardown(self, worker=None) -> None:
        """Nothing to release.

        Parameters
        ----------
        worker : distributed.Worker, optional
            The worker (unused).
        """


def add_cluster_options(parser) -> None:
    """Add ``--workers``, ``--scheduler`` and ``--serial`` to a command's parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The parser.
    """
    from ..checks import count

    g = parser.add_argument_group("where a batch runs (dask.distributed)")
    g.add_argument("--workers", type=count, default=None,
                   help="workers of the embedded LocalCluster (default: one per core)")
    g.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="an existing Dask scheduler to run on (its workers must see the same files)")
    g.add_argument("--serial", action="store_true", help="run the batch in a plain loop in this process")


@contextlib.contextmanager
def open_runner(*, workers: int | None = None, scheduler: str | None = None, serial: bool = False,
                plugin: StepperPlugin | None = None) -> Iterator[SerialRunner | DaskRunner]:
    """The runner a command's options ask for; a LocalCluster started here is closed when the block ends.

    Parameters
    ----------
    workers : int, optional
        Workers of the embedded LocalCluster (default ``os.cpu_count()``); one thread each, one process each.
    scheduler : str, optional
        Address of an existing scheduler (``tcp://HOST:PORT``).
    serial : bool
        A plain loop in this process.
    plugin : StepperPlugin, optional
        Registered on every worker (and run here for a serial batch).

    Yields
    ------
    SerialRunner or DaskRunner
    """
    from ..checks import UsageError

    if serial:
        if scheduler is not None or workers is not None:
            raise UsageError("--serial runs in this process: drop --workers / --scheduler")
        if plugin is not None:
            plugin.setup()
        yield SerialRunner()
        return
    if scheduler is not None and workers is not None:
        raise UsageError("--workers sizes the embedded cluster; an existing --scheduler has its own workers")
    distributed = require_distributed()
    with contextlib.ExitStack() as stack:
        if scheduler is not None:
            try:
                client = stack.enter_context(distributed.Client(scheduler, timeout="10s"))
            except (OSError, TimeoutError) as exc:
                raise UsageError(f"--scheduler {scheduler}: cannot connect ({exc}); start the scheduler or drop "
                                 "--scheduler for an embedded cluster") from None
        else:
            import logging

            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                dashboard_address=None, silence_logs=logging.ERROR))
            client = stack.enter_context(distributed.Client(cluster))
        if plugin is not None:
            client.register_plugin(worker_plugin(distributed, plugin), name=plugin.name)
        yield DaskRunner(client)


def worker_plugin(distributed, plugin: StepperPlugin):
    """``plugin`` as a ``distributed.WorkerPlugin`` instance.

    Parameters
    ----------
    distributed : module
        The ``distributed`` module.
    plugin : StepperPlugin
        What every worker runs when it starts.

    Returns
    -------
    distributed.WorkerPlugin
    """

    class _Plugin(distributed.WorkerPlugin):
        name = plugin.name

        def setup(self, worker):
            plugin.setup(worker)

    return _Plugin()
