"""Running a sweep's tasks: in this process, a local process pool, or a Dask cluster.

Stopping a sweep (Ctrl-C, SIGTERM, SIGHUP) stops its workers (pool processes are killed, Dask
tasks cancelled) and keeps what is done: :func:`run_sweep` writes the finished runs and their
summary (its ``sweep`` table says ``"interrupted": "SIGTERM"``, ``runs`` and ``runs_planned``)
before it raises :class:`SweepInterrupted`. Rows reach ``runs.csv`` as runs finish, so even a
killed sweep leaves its finished rows.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from hbvs.config import SimConfig
from hbvs.core.errors import ConfigError
from hbvs.runtime.loop import StopReason
from hbvs.runtime.shutdown import (
    Signalled,
    deferred_signals,
    detach_worker,
    interrupt_signal,
    signal_name,
)
from hbvs.studies.rows import (
    CANNOT_START,
    ROW_FIELDS,
    RUN_ERROR,
    RowSink,
    Task,
    failed_row,
    task_row,
)
from hbvs.studies.sweep_report import write_outputs

__all__ = [
    "ROW_FIELDS",
    "SweepInterrupted",
    "Task",
    "execute",
    "run_sweep",
    "run_task",
]


def run_task(task: Task) -> dict[str, Any]:
    """Run one task (in a worker process or on a Dask worker); return its CSV row."""
    from hbvs.sim.run import simulate  # here, so that the module stays light to import

    config = SimConfig.model_validate(task.config)
    try:
        s = simulate(config, None, figures=False)
    except ConfigError as exc:  # a start this controller cannot begin from: a failed row
        return failed_row(task, CANNOT_START, str(exc))
    except Exception as exc:  # any other error of one run: recorded, the sweep goes on
        return failed_row(task, RUN_ERROR, f"{type(exc).__name__}: {exc}")
    raise_if_interrupted(s)
    return task_row(task, s)


def raise_if_interrupted(summary: Any) -> None:
    """A run a stop signal ended in this process stops the whole study (no row): raise it.

    The run itself ended cleanly (its robot stopped, its log kept); without this, a study run
    in one process would go on to its next run on every Ctrl-C.
    """
    if summary.stop_reason is StopReason.INTERRUPTED:
        raise Signalled(signal.Signals[summary.signal] if summary.signal else signal.SIGINT)


class SweepInterrupted(Signalled):
    """A sweep stopped by Ctrl-C or a stop signal; its workers are stopped.

    Attributes
    ----------
    rows : list of dict
        The runs that finished, in task order.
    planned : int
        The runs the sweep was to do.
    """

    def __init__(self, signum: int, rows: list[dict[str, Any]], planned: int) -> None:
        super().__init__(signum, f"{len(rows)} of {planned} runs done")
        self.rows = rows
        self.planned = planned


def execute(
    tasks: Sequence[Any],
    workers: int | None = None,
    scheduler: str | None = None,
    on_result: Callable[[dict[str, Any]], None] | None = None,
    fn: Callable[[Any], dict[str, Any]] | None = None,
) -> list[dict[str, Any]]:
    """Run tasks locally in ``workers`` processes (default: all cores) or on a Dask cluster.

    Each task is run by ``fn`` (a module-level function: it goes to the workers by name),
    :func:`run_task` for a sweep's. Results come back in task order; ``on_result`` sees each
    as it arrives.

    Raises
    ------
    SweepInterrupted
        Ctrl-C or a stop signal: the workers are stopped; it holds the rows done.
    """
    fn = fn or run_task  # looked up now: a test may stand another in
    done: dict[int, dict[str, Any]] = {}

    def keep(i: int, row: dict[str, Any]) -> None:
        done[i] = row
        if on_result:
            on_result(row)

    try:
        if scheduler is not None:
            _execute_dask(tasks, scheduler, keep, fn)
        elif (workers or os.cpu_count() or 1) == 1:
            for i, t in enumerate(tasks):
                keep(i, fn(t))
        else:
            _execute_pool(tasks, workers or os.cpu_count() or 1, keep, fn)
    except KeyboardInterrupt as exc:
        rows = [done[i] for i in sorted(done)]
        raise SweepInterrupted(interrupt_signal(exc), rows, len(tasks)) from None
    return [done[i] for i in sorted(done)]


def _execute_pool(
    tasks: Sequence[Any],
    n: int,
    keep: Callable[[int, dict[str, Any]], None],
    fn: Callable[[Any], dict[str, Any]],
) -> None:
    """The local process pool; on any way out but the end, its workers are killed."""
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(max_workers=n, initializer=detach_worker)
    try:
        futures = {pool.submit(fn, t): i for i, t in enumerate(tasks)}
        for fut in as_completed(futures):
            keep(futures[fut], fut.result())
    except BaseException:
        with deferred_signals():  # the workers go whole, even on a second signal
            workers = set(multiprocessing.active_children()) - before
            for proc in workers:
                proc.kill()
            pool.shutdown(wait=True, cancel_futures=True)  # the pool sees them gone
            for proc in workers:
                proc.join(timeout=10.0)
        raise
    pool.shutdown(wait=True)


#: The longest first message (the handshake) a Dask scheduler sends, bytes.
MAX_HANDSHAKE_BYTES = 1 << 20


def _check_reachable(address: str, timeout_s: float = 3.0, answer_s: float = 5.0) -> None:
    """Fail at once, with one line, when nothing listens at a ``tcp://HOST:PORT`` address, or
    what listens does not speak Dask's protocol.

    A Dask scheduler writes its handshake as soon as it accepts a connection: an 8-byte
    little-endian length, then that many bytes. A peer that sends nothing within ``answer_s``
    seconds, or a length no handshake has, is not one (Dask itself would wait for ever, or try
    to allocate what the garbage says).
    """
    import socket
    import struct
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host, port = None, None
    if parts.scheme != "tcp" or not host or not port:
        return  # another transport (tls, ucx, inproc): let Dask judge it
    try:
        conn = socket.create_connection((host, port), timeout=timeout_s)
    except OSError as exc:
        raise ConfigError(
            f"cannot reach the Dask scheduler at {address}: {exc.strerror or exc}; "
            "is `dask scheduler` running there?"
        ) from None
    with conn:
        conn.settimeout(answer_s)
        head = b""
        try:
            while len(head) < 8 and (chunk := conn.recv(8 - len(head))):
                head += chunk
        except OSError:  # a timeout, a reset
            pass
    not_dask = f"what listens at {address} is not a Dask scheduler"
    if len(head) < 8:
        raise ConfigError(
            f"{not_dask} (no handshake within {answer_s:g} s); is `dask scheduler` running there?"
        )
    (length,) = struct.unpack("<Q", head)
    if not 0 < length <= MAX_HANDSHAKE_BYTES:
        raise ConfigError(f"{not_dask} (its first bytes are not Dask's protocol): check the port")


def _execute_dask(
    tasks: Sequence[Any],
    address: str,
    keep: Callable[[int, dict[str, Any]], None],
    fn: Callable[[Any], dict[str, Any]],
) -> None:
    try:
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise ConfigError("--scheduler needs Dask: pip install 'hbvs[cluster]'") from None
    _check_reachable(address)
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    except ValueError as exc:  # Dask's own parse of the address (no port, unknown scheme)
        raise ConfigError(
            f"--scheduler {address}: {exc}; give an address such as tcp://host:8786"
        ) from None
    futures: list[Any] = []
    try:
        futures = client.map(fn, list(tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in dask_completed(futures):
            keep(index[fut.key], fut.result())
    except BaseException:
        with deferred_signals():
            client.cancel(futures)
        raise
    finally:
        client.close()


def run_sweep(
    tasks: Sequence[Task],
    out_dir: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    on_result: Callable[[dict[str, Any]], None] | None = None,
    meta: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run the tasks and write ``runs.csv``, ``summary.json`` and the maps; returns the summary.

    ``runs.csv`` gets each row as its run finishes (in finishing order), and is rewritten in
    task order at the end.

    Raises
    ------
    SweepInterrupted
        Ctrl-C or a stop signal; the runs done are written and summarised first (the summary's
        ``sweep`` table says ``interrupted``, ``runs`` and ``runs_planned``).
    """
    started = time.perf_counter()
    stopped: SweepInterrupted | None = None
    with RowSink(Path(out_dir) / "runs.csv") as sink:

        def arrived(row: dict[str, Any]) -> None:
            sink.write(row)
            if on_result:
                on_result(row)

        try:
            rows = execute(tasks, workers, scheduler, arrived)
        except SweepInterrupted as exc:
            rows, stopped = exc.rows, exc
    with deferred_signals():
        info = {
            **(meta or {}),
            "starts": len({(t.x_m, t.z_m, t.phi_deg) for t in tasks}),
            "runs": len(rows),
            "runs_planned": len(tasks),
            "interrupted": signal_name(stopped.signum) if stopped else None,
            "workers": workers or os.cpu_count(),
            "scheduler": scheduler,
            "wall_time_s": time.perf_counter() - started,
        }
        summary = write_outputs(Path(out_dir), rows, info)
    if stopped is not None:
        stopped.detail += f"; the finished runs and their summary are in {out_dir}"
        raise stopped
    return summary
