"""Parallel evaluation of designs: inline, local worker processes, or Dask distributed.

Every backend is a :class:`concurrent.futures.Executor`; :class:`EvaluationPool` adds what a
campaign needs on top: keyed submissions, completion in any order, the wall time of each
evaluation, one retry policy for infrastructure failures, and a per-trial wall-time limit.

* ``process``: ``workers`` single-process ``ProcessPoolExecutor`` s (``spawn`` start method:
  each worker is a fresh interpreter with its own Taichi runtime, kept warm across its
  trials). One executor per worker isolates them: a worker that crashes or is killed for
  exceeding the wall limit breaks only its own executor, which is rebuilt, and only its own
  trial is retried; the others run on. A worker ends itself when the campaign process that
  started it dies, so that killing a campaign does not leave its episodes running.
* ``dask``: ``Client(ADDRESS).get_executor()`` for a running scheduler, or a ``LocalCluster``
  of ``workers`` single-threaded worker processes started with the scheduler's
  ``allowed-failures`` at 0, so that a lost worker surfaces at once (``KilledWorker``) and only
  this pool's policy retries (Dask does not reschedule on top of it). With ``gpus`` each local
  worker sees one GPU (``CUDA_VISIBLE_DEVICES``), as each process-pool worker does.
* ``inline``: runs each evaluation in the calling process at submission (tests, debugging).

Statuses (docs/optimization.md §1): infrastructure outcomes, :data:`INFRASTRUCTURE_STATUSES`,
say nothing about the design: an objective that raised (``"error"``), a worker lost with its
process (``"worker_lost"``), an evaluation past the wall limit (``"hung"``). Each is retried up
to ``max_retries`` times and then reported with that status, the trial abandoned: studies
count it toward the budget but never show it to the GP. An objective that refuses its input
(``ParameterError``: ``"invalid"``) is abandoned at once. Everything else the objective
returns (scored, failed, pruned) is a result and is not retried.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import threading
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from rover_terrain_env.metrics import PRUNED_STATUS, SCORED_STATUSES
from rover_terrain_env.validation import (
    ParameterError,
    check_choice,
    check_int_range,
    check_range,
)

BACKENDS = ("process", "dask", "inline")
#: statuses of evaluations that say nothing about the design's J: retried (then abandoned)
#: infrastructure failures, and "invalid", an input the objective refused (ParameterError),
#: which a retry cannot change
RETRIED_STATUSES: tuple[str, ...] = ("error", "worker_lost", "hung")
INFRASTRUCTURE_STATUSES: tuple[str, ...] = (*RETRIED_STATUSES, "invalid")
#: result fields that record how a result was made, kept with each trial
PROVENANCE_KEYS: tuple[str, ...] = ("formula_set", "preset", "resolution_warning")


@dataclass(frozen=True)
class Outcome:
    """What one evaluation produced.

    status: "ok", "timeout", a failure name, "pruned" or an infrastructure status;
    objective: J, finite for the scored statuses "ok" and "timeout"
    (``rover_terrain_env.metrics.SCORED_STATUSES``), NaN otherwise (docs/scenarios.md §8.2);
    metrics: time_s, rms_error_m, mean_power_w, side_slip_rms_rad [s, m, W, rad];
    sim_wall_s: wall time of the evaluation in the worker, less the objective's
    ``reference_wall_s`` (the time it spent measuring the machine) [s]; reason: text explaining a
    failure; objective_bound: for "pruned", the lower bound J exceeded (docs/scenarios.md
    §8.3), else NaN; provenance: the result's :data:`PROVENANCE_KEYS` it reported;
    reference_s: the machine's speed the objective measured with the reference workload
    [s per pass] (docs/optimization.md §7), NaN when it measured none.
    """

    status: str
    objective: float
    metrics: dict
    sim_wall_s: float
    reason: str | None = None
    objective_bound: float = math.nan
    provenance: dict = field(default_factory=dict)
    reference_s: float = math.nan


def evaluate_design(objective: Callable[[Mapping[str, float]], dict], design: dict) -> Outcome:
    """Run ``objective(design)`` in a worker and time it; exceptions become status "error",
    and so does a scored status whose objective is not finite."""
    from rover_terrain_env.validation import ParameterError as InvalidInput

    start = time.perf_counter()
    try:
        result = dict(objective(design))
    except InvalidInput as error:  # e.g. a spacing too coarse for this wheel: never retried
        return Outcome("invalid", math.nan, {}, time.perf_counter() - start, str(error))
    except Exception as error:  # a bug or bad input must not stop the campaign
        reason = "".join(traceback.format_exception_only(error)).strip()
        return Outcome("error", math.nan, {}, time.perf_counter() - start, reason)
    wall = time.perf_counter() - start - float(result.get("reference_wall_s") or 0.0)
    status = str(result.get("status", "error"))
    value = result.get("objective")
    value = math.nan if value is None else float(value)  # to_dict() writes NaN as None
    scored = status in SCORED_STATUSES
    bound = math.nan
    if scored and not math.isfinite(value):
        status, scored, reason = "error", False, f"objective={value} with status {status}"
    else:
        reason = None if status == "ok" else str(result.get("reason") or status)
    if status == PRUNED_STATUS:
        bound = result.get("objective_bound")
        bound = math.nan if bound is None else float(bound)
        if not math.isfinite(bound):
            status, reason = "error", "pruned without a finite objective_bound"
    keys = ("time_s", "rms_error_m", "mean_power_w", "side_slip_rms_rad")
    metrics = {k: float(result[k]) for k in keys if result.get(k) is not None}
    provenance = {k: result[k] for k in PROVENANCE_KEYS if result.get(k) is not None}
    reference = result.get("reference_s")
    reference = math.nan if reference is None else float(reference)
    objective_value = value if scored else math.nan
    return Outcome(status, objective_value, metrics, wall, reason, bound, provenance, reference)


class InlineExecutor(cf.Executor):
    """Runs each call at submission in the calling process; returns finished futures."""

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        """Call ``fn(*args, **kwargs)`` now; a future holding its result or exception."""
        future: cf.Future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as error:
            future.set_exception(error)
        return future


def _lost_status(error: BaseException) -> str | None:
    """ "worker_lost" for an infrastructure exception (a dead process, a Dask ``KilledWorker``,
    a cancelled future), None for any other."""
    from concurrent.futures.process import BrokenProcessPool

    if isinstance(error, BrokenProcessPool | cf.CancelledError):
        return "worker_lost"
    if type(error).__name__ in {"KilledWorker", "CommClosedError", "FutureCancelledError"}:
        return "worker_lost"
    return None


def _shutdown(executor: cf.Executor) -> None:
    """Stop an executor without waiting; Dask's ClientExecutor lacks ``cancel_futures``."""
    try:
        executor.shutdown(wait=False, cancel_futures=True)
    except TypeError:
        executor.shutdown(wait=False)


def _kill_workers(executor: cf.Executor) -> None:
    """Kill the processes of a ``ProcessPoolExecutor`` (its running call cannot be cancelled
    otherwise); other executors are only shut down."""
    processes = getattr(executor, "_processes", None) or {}
    for process in list(processes.values()):
        process.kill()
    _shutdown(executor)


@dataclass
class _Task:
    """One submitted evaluation: its trial key, what it runs, where and since when."""

    key: int
    objective: Callable
    design: dict
    slot: int
    executor: cf.Executor
    started: float


class EvaluationPool:
    """Keyed asynchronous evaluations with one retry policy and an optional wall limit.

    Args:
        make_executor: builds the backing executor of a slot index (called again to replace a
            broken one); there is one slot when not ``isolated``.
        workers: number of evaluations to keep in flight.
        max_retries: resubmissions allowed per evaluation after infrastructure outcomes.
        on_close: extra clean-up (e.g. closing a Dask client and cluster).
        isolated: one single-worker executor per slot (the process backend), so that a
            broken or killed worker affects only its own evaluation; else one shared executor.
        trial_timeout_s: wall-time limit of one evaluation [s] (None: no limit), isolated
            slots only (a running call can only be stopped by killing its process). Past it
            the evaluation's process is killed and the evaluation retried, then abandoned as
            "hung".
    """

    def __init__(
        self,
        make_executor: Callable[[int], cf.Executor],
        workers: int,
        max_retries: int = 2,
        on_close: Callable[[], None] | None = None,
        *,
        isolated: bool = False,
        trial_timeout_s: float | None = None,
    ) -> None:
        self.workers = int(workers)
        self.max_retries = int(max_retries)
        self.trial_timeout_s = (
            None
            if trial_timeout_s is None
            else check_range("trial_timeout_s", trial_timeout_s, 0.0, None, lo_open=True, unit="s")
        )
        if self.trial_timeout_s is not None and not isolated:
            raise ParameterError(
                "trial_timeout_s needs isolated worker processes (the process executor): a "
                "running call of a shared executor cannot be stopped"
            )
        self._make_executor = make_executor
        self._isolated = isolated
        #: evaluations waiting for a free isolated slot (key, objective, design)
        self._backlog: list[tuple[int, Callable, dict]] = []
        self._executors = [make_executor(i) for i in range(self.workers if isolated else 1)]
        self._on_close = on_close
        self._tasks: dict[cf.Future, _Task] = {}
        self._attempts: dict[int, int] = {}
        self.retried = 0

    @property
    def in_flight(self) -> int:
        """Number of evaluations submitted and not yet returned by :meth:`wait` (running or
        waiting for a free worker)."""
        return len(self._tasks) + len(self._backlog)

    def submit(self, key: int, objective: Callable, design: dict) -> None:
        """Start evaluating ``design`` under ``key`` (a trial id); with every isolated worker
        busy, it waits for the next free one."""
        self._attempts.setdefault(key, 0)
        self._start(key, objective, design)

    def _start(self, key: int, objective: Callable, design: dict) -> None:
        slot = 0
        if self._isolated:
            busy = {task.slot for task in self._tasks.values()}
            free = [i for i in range(len(self._executors)) if i not in busy]
            if not free:
                self._backlog.append((key, objective, design))
                return
            slot = free[0]
        executor = self._executors[slot]
        future = executor.submit(evaluate_design, objective, design)
        self._tasks[future] = _Task(key, objective, design, slot, executor, time.monotonic())

    def wait(self, timeout: float | None = None) -> list[tuple[int, Outcome]]:
        """Block until at least one evaluation ends or passes the wall limit (or ``timeout``
        s); return those that ended, retries resubmitted."""
        from concurrent.futures.process import BrokenProcessPool

        if not self._tasks and not self._backlog:
            return []
        done, _ = cf.wait(
            list(self._tasks), timeout=self._wait_timeout(timeout), return_when=cf.FIRST_COMPLETED
        )
        finished: list[tuple[int, Outcome]] = []
        again: list[tuple[_Task, str, str]] = []  # (task, infrastructure status, reason)
        for future in done:
            task = self._tasks.pop(future)
            if future.cancelled():  # e.g. Dask cancels the future of a task it lost
                again.append((task, "worker_lost", "the evaluation was cancelled"))
                continue
            error = future.exception()
            if error is None:
                outcome = future.result()
                if outcome.status in RETRIED_STATUSES:
                    again.append((task, outcome.status, outcome.reason or outcome.status))
                else:
                    finished.append((task.key, outcome))
                continue
            reason = "".join(traceback.format_exception_only(error)).strip()
            if isinstance(error, BrokenProcessPool):
                self._replace(task)
            again.append((task, _lost_status(error) or "error", reason))
        again += self._hung_tasks()
        abandoned = self._retry(again)
        while self._backlog and len(self._tasks) < len(self._executors):
            self._start(*self._backlog.pop(0))
        return finished + abandoned

    def _wait_timeout(self, timeout: float | None) -> float | None:
        """The wait's timeout, shortened to the earliest wall-limit deadline."""
        if self.trial_timeout_s is None:
            return timeout
        if not self._tasks:
            return timeout
        now = time.monotonic()
        earliest = min(task.started for task in self._tasks.values()) + self.trial_timeout_s
        left = max(0.0, earliest - now)
        return left if timeout is None else min(timeout, left)

    def _hung_tasks(self) -> list[tuple[_Task, str, str]]:
        """Take the evaluations past the wall limit off their workers."""
        if self.trial_timeout_s is None:
            return []
        now = time.monotonic()
        hung = []
        for future, task in list(self._tasks.items()):
            if future.done() or now - task.started < self.trial_timeout_s:
                continue  # a result that came in meanwhile is collected by the next wait
            del self._tasks[future]
            _kill_workers(self._executors[task.slot])
            self._executors[task.slot] = self._make_executor(task.slot)
            hung.append((task, "hung", f"no result after {self.trial_timeout_s:g} s"))
        return hung

    def _replace(self, task: _Task) -> None:
        """Rebuild the broken process pool that ran ``task``, unless already rebuilt (a
        shared pool fails all its futures; each one reports it)."""
        if self._executors[task.slot] is task.executor:
            _shutdown(task.executor)
            self._executors[task.slot] = self._make_executor(task.slot)

    def _retry(self, again: Sequence[tuple[_Task, str, str]]) -> list[tuple[int, Outcome]]:
        """Resubmit each evaluation of ``again`` with attempts left; the others abandoned."""
        abandoned = []
        for task, status, reason in again:
            self._attempts[task.key] += 1
            if self._attempts[task.key] > self.max_retries:
                text = f"{status} {self._attempts[task.key]} times; last: {reason}"
                abandoned.append((task.key, Outcome(status, math.nan, {}, math.nan, text)))
                continue
            self.retried += 1
            self._start(task.key, task.objective, task.design)
        return abandoned

    def close(self) -> None:
        """Stop the workers (pending evaluations are abandoned; the store keeps them pending)."""
        for executor in self._executors:
            _shutdown(executor)
        if self._on_close is not None:
            self._on_close()

    def __enter__(self) -> EvaluationPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def visible_gpus() -> list[str]:
    """The GPUs this process may hand to workers: the entries of ``CUDA_VISIBLE_DEVICES``
    when set, else the indices ``nvidia-smi -L`` lists (none without a driver)."""
    import shutil
    import subprocess

    listed = os.environ.get("CUDA_VISIBLE_DEVICES")
    if listed is not None:
        return [entry.strip() for entry in listed.split(",") if entry.strip()]
    if shutil.which("nvidia-smi") is None:
        return []
    try:
        lines = subprocess.run(
            ["nvidia-smi", "-L"], capture_output=True, text=True, timeout=10, check=True
        ).stdout.splitlines()
    except (OSError, subprocess.SubprocessError):
        return []
    return [str(i) for i, line in enumerate(lines) if line.startswith("GPU ")]


#: how often a process worker checks that the campaign process that started it is alive [s]
PARENT_CHECK_S = 1.0


def _start_worker(device: str | None) -> None:
    """Process-worker initializer: exit as soon as the campaign process that started this
    worker is gone (the parent process id changes when the parent dies), and see only GPU
    ``device`` when one is given (before Taichi starts CUDA)."""
    if device is not None:
        os.environ["CUDA_VISIBLE_DEVICES"] = device
    parent = os.getppid()

    def exit_with_parent() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_CHECK_S)
        os._exit(1)

    threading.Thread(target=exit_with_parent, name="parent-watch", daemon=True).start()


def open_pool(
    backend: str = "process",
    workers: int = 1,
    *,
    scheduler: str | None = None,
    dask_processes: bool = True,
    max_retries: int = 2,
    trial_timeout_s: float | None = None,
    gpus: Sequence[str] | None = None,
) -> EvaluationPool:
    """Open an :class:`EvaluationPool`.

    Args:
        backend: "process", "dask" or "inline" (forced to "dask" when ``scheduler`` is given).
        workers: evaluations in flight (worker processes, or LocalCluster workers).
        scheduler: address of a running Dask scheduler (e.g. ``tcp://host:8786``).
        dask_processes: LocalCluster workers as processes (False: threads in this process,
            only for objectives that are thread-safe, e.g. analytic test objectives).
        max_retries: retries per evaluation after an infrastructure outcome.
        trial_timeout_s: wall-time limit of one evaluation [s] (None: none); process
            backend only.
        gpus: process backend: GPU ids handed out to the workers in turn, one per worker
            (default :func:`visible_gpus`, when there are at least two); for Dask, start the
            workers with one GPU each (``dask-cuda``) instead.
    """
    if scheduler:
        backend = "dask"
    check_choice("executor", backend, BACKENDS)
    workers = check_int_range("workers", workers, 1, 4096)
    if trial_timeout_s is not None and backend != "process":
        raise ParameterError(
            f"trial_timeout_s={trial_timeout_s!r} needs the process executor: a running "
            f"{backend} evaluation cannot be stopped"
        )
    limits = {"trial_timeout_s": trial_timeout_s}
    if backend == "inline":
        return EvaluationPool(lambda slot: InlineExecutor(), workers, max_retries, **limits)
    if backend == "process":
        import multiprocessing

        context = multiprocessing.get_context("spawn")
        devices = list(gpus) if gpus is not None else visible_gpus()
        devices = devices if gpus is not None or len(devices) > 1 else []

        def one_worker(slot: int) -> cf.Executor:
            device = devices[slot % len(devices)] if devices else None
            return cf.ProcessPoolExecutor(
                max_workers=1,
                mp_context=context,
                initializer=_start_worker,
                initargs=(device,),
            )

        return EvaluationPool(one_worker, workers, max_retries, isolated=True, **limits)
    import dask
    from distributed import Client, LocalCluster

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        # the pool's retries are the only ones: the scheduler gives up on a task at once
        with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=dask_processes,
                dashboard_address=None,
            )
        client = Client(cluster)

    def shutdown() -> None:
        client.close()
        if cluster is not None:
            cluster.close()

    return EvaluationPool(
        lambda slot: client.get_executor(pure=False), workers, max_retries, shutdown, **limits
    )
