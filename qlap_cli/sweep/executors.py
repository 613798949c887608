"""Where a sweep's episodes run: processes on this machine (default) or tasks on a Ray cluster.

Either way the driver plans the grid, skips what is done, keeps a bounded number of episodes
in flight and is the only writer of results.csv (``execute.py``); an executor only runs
``run_job`` somewhere and hands its rows back as a ``concurrent.futures.Future``.

With Ray every episode is one task. Scheduling, retries after a lost worker or node and
placement are Ray's; the scenario files travel with the tasks, so workers need qlap (and any
plugin a scenario uses) installed, not the driver's files.
"""

from __future__ import annotations

import hashlib
import socket
import tempfile
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future
from dataclasses import replace
from pathlib import Path
from typing import Any

from qlap_cli.errors import QlapError
from qlap_cli.sweep import pool
from qlap_cli.sweep.execute import default_workers
from qlap_cli.sweep.plan import Job, SweepSettings

EXECUTORS = ("process", "ray")


def executor_factory(
    kind: str,
    jobs: Sequence[Job],
    *,
    workers: int | None,
    network: bool,
    max_concurrency: int | None,
    address: str | None,
) -> Callable[[int], Executor]:
    """What ``--executor kind`` names, as ``execute.sweep``'s ``make_executor``; a one-line
    error now for a bad choice or a missing Ray.

    Episodes waiting on a network backend run ``max_concurrency`` at a time, so their waits
    overlap; others one per core (``workers``, never more than there are jobs) on this
    machine, or one per CPU of the Ray cluster.
    """
    if kind not in EXECUTORS:
        raise QlapError(f"--executor {kind}: unknown; choose from {', '.join(EXECUTORS)}")
    if address is not None and kind != "ray":
        raise QlapError("--address names a Ray cluster; add --executor ray")
    if kind == "ray":
        _import_ray()
        return lambda n: RayExecutor(
            jobs,
            address=address,
            network=network,
            in_flight=max_concurrency if network else workers,
        )
    # One process per episode in flight, so their simulation spreads over the cores too;
    # forked children inherit the client library the network probe imported.
    slots = max_concurrency if network else workers or default_workers()
    return lambda n: pool.process_pool(min(slots, n), fork=network)


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise QlapError(
            "--executor ray needs Ray; install it with pip install 'qlap[cluster]'"
        ) from None
    return ray


class RayExecutor(Executor):
    """``run_job`` as Ray tasks, on the cluster at ``address`` or a local instance started here.

    ``address`` is what ``ray.init`` takes (``auto``, ``ray://host:10001``, ``host:6379``);
    without one a local Ray instance is started for the sweep and stopped after it. A task
    Ray gives up on (its worker or node lost, after Ray's own retries) comes back as the
    episode's failed rows, which a rerun runs again. ``in_flight`` (default: twice the
    cluster's CPUs) is how many episodes are handed to Ray at a time.
    """

    def __init__(
        self,
        jobs: Sequence[Job],
        *,
        address: str | None,
        network: bool,
        in_flight: int | None = None,
    ) -> None:
        ray = _import_ray()
        self._ray = ray
        if address is not None:
            check_reachable(address)
        self._owned = not ray.is_initialized()  # connected here, so disconnected here
        if self._owned:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # Ray's timeout warning repeats our error
                    ray.init(
                        address=address,
                        include_dashboard=False,
                        log_to_driver=False,
                        logging_level="ERROR",
                    )
            except (ConnectionError, ValueError, RuntimeError) as err:
                where = f"--address {address}" if address else "--executor ray"
                first = str(err).strip().splitlines()[0] if str(err).strip() else type(err)
                raise QlapError(
                    f"{where}: cannot connect to Ray ({first}); start a cluster with "
                    "'ray start --head' or leave out --address for a local one"
                ) from None
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        # How many episodes execute.sweep keeps handed to Ray: enough to keep every CPU busy.
        self.max_in_flight = in_flight or 2 * cpus
        paths = {j.scenario_path for j in jobs}
        self._sources = ray.put({p: Path(p).read_bytes() for p in paths})
        # An episode waiting on a model needs no core of its own.
        self._task = ray.remote(num_cpus=0 if network else 1)(_run_shipped)
        self._running: dict[Future, Any] = {}

    def submit(  # type: ignore[override]
        self, fn: Callable[..., list[dict[str, Any]]], job: Job, settings: SweepSettings
    ) -> Future:
        ref = self._task.remote(fn, job, settings, self._sources)
        done: Future = Future()
        done.set_running_or_notify_cancel()  # Ray has it now; shutdown() cancels it there
        self._running[done] = ref

        def finish(ray_future: Future) -> None:
            self._running.pop(done, None)
            error = ray_future.exception()
            if error is None:
                done.set_result(ray_future.result())
                return
            from qlap_cli.sweep.worker import failed_rows

            message = " ".join(f"lost by Ray: {type(error).__name__}: {error}".split())
            done.set_result(failed_rows(job, message[:500], 0.0))

        ref.future().add_done_callback(finish)
        return done

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        if cancel_futures:
            for ref in list(self._running.values()):
                self._ray.cancel(ref)
        if self._owned:
            self._ray.shutdown()


def check_reachable(address: str, timeout: float = 5.0) -> None:
    """A one-line error now if nothing listens at ``address``'s host and port.

    Ray itself retries an unreachable head for minutes, printing its own log lines; ``auto``
    (the cluster this machine is part of) and ``local`` (a new one) are left to Ray.
    """
    if address in ("auto", "local"):
        return
    hostport = address.removeprefix("ray://")
    host, _, port_text = hostport.rpartition(":")
    if not host or not port_text.isdigit():
        raise QlapError(
            f"--address {address}: give 'auto', HOST:PORT (the head's GCS, e.g. :6379) or "
            "ray://HOST:PORT (its client server, e.g. :10001)"
        )
    try:
        socket.create_connection((host.strip("[]"), int(port_text)), timeout=timeout).close()
    except OSError as err:
        reason = err.strerror or type(err).__name__
        raise QlapError(
            f"--address {address}: nothing answers at {host}:{port_text} ({reason}); start the "
            "cluster's head with 'ray start --head' or leave out --address for a local one"
        ) from None


def _run_shipped(
    fn: Callable[..., list[dict[str, Any]]],
    job: Job,
    settings: SweepSettings,
    sources: dict[str, bytes],
) -> list[dict[str, Any]]:
    """``fn(job, settings)`` on a Ray worker, from the driver's copy of the scenario file."""
    text = sources[job.scenario_path]
    path = Path(job.scenario_path)
    if not (path.is_file() and path.read_bytes() == text):
        # Keep the file name: a scenario without ``name`` is named after it.
        digest = hashlib.sha256(text).hexdigest()[:16]
        path = Path(tempfile.gettempdir()) / "qlap-scenarios" / digest / path.name
        if not path.is_file():
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, partial = tempfile.mkstemp(dir=path.parent, suffix=".partial")
            with open(fd, "wb") as handle:
                handle.write(text)
            Path(partial).replace(path)  # atomic: workers sharing a node may race here
        job = replace(job, scenario_path=str(path))
    return fn(job, settings)
