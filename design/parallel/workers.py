"""The sweep's worker processes as a user meets them: progress per point from every worker,
Ctrl-C or SIGTERM that stop them all, and no worker left behind.

* Main process: :func:`interruptible` turns the first SIGINT or SIGTERM into
  :class:`Interrupted` (a KeyboardInterrupt, so joblib aborts its pool) and records it
  (:func:`stop_requested`); a second signal while stopping is ignored. A signal that
  arrives while IPOPT runs in this process (one worker: joblib runs the chains here) is
  swallowed by CasADi, so the solve loop asks :func:`stop_requested` after every attempt.
* :class:`Channel`: a local socket the workers report to (their pid once, then each point
  they finish), read by threads of the main process into the progress bar.
* Workers (:func:`worker_setup`): Ctrl-C is the main process's to handle, and a worker whose
  main process is gone (SIGKILL) ends by itself. :func:`parallel` runs any joblib tasks so.
* A long command (:func:`stoppable`): the first SIGINT or SIGTERM stops it, its pool's
  workers killed, as :class:`Stopped` (the command line prints one line and exits 128 + N);
  outputs are written whole (:mod:`design.atomic`), so what was not finished is not written.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time

__all__ = ["Interrupted", "Stopped", "interruptible", "stoppable", "stop_requested", "check_stop", "ignore_signals",
           "Channel", "worker_setup", "reporter", "parallel", "block_ctrl_c_in_new_workers"]

_STOP: dict[str, int] = {}


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM in the main process."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class Stopped(RuntimeError):
    """A long command stopped by signal ``signum`` (SIGINT or SIGTERM) before it finished."""

    def __init__(self, signum: int, message: str | None = None):
        name = signal.Signals(signum).name
        super().__init__(message or f"stopped by {name}: outputs not finished are not written")
        self.signum = signum


def stop_requested() -> bool:
    """Whether a signal asked this process to stop."""
    return "signum" in _STOP


def stop_signal() -> int | None:
    return _STOP.get("signum")


def check_stop() -> None:
    if stop_requested():
        raise Interrupted(_STOP["signum"])


def _handler(signum, frame):
    if stop_requested():
        return  # stopping already: a second Ctrl-C must not cut the clean-up short
    _STOP["signum"] = signum
    raise Interrupted(signum)


@contextlib.contextmanager
def interruptible():
    """SIGINT and SIGTERM raise :class:`Interrupted` in the main thread for the duration (an
    inherited SIG_IGN for SIGINT, a background job's, is left alone)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _STOP.clear()
    old = {}
    for s in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(s) is not signal.SIG_IGN:
            old[s] = signal.signal(s, _handler)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _kill_pool_workers() -> None:
    """Kill the workers of joblib's process pool, if one was started, and wait for them."""
    import sys

    loky = sys.modules.get("joblib.externals.loky.reusable_executor")
    executor = getattr(loky, "_executor", None)
    if executor is not None:
        with contextlib.suppress(Exception):  # a pool broken by the stop is still shut down
            executor.shutdown(wait=True, kill_workers=True)


@contextlib.contextmanager
def stoppable():
    """A long command: a SIGINT or SIGTERM while it runs stops it (whatever the signal broke on
    its way: joblib, CasADi, a worker), kills the pool's workers and raises :class:`Stopped`;
    a second signal while stopping is ignored."""
    with interruptible():
        try:
            yield
        except Stopped:
            raise  # stopped already, with its own account (the sweep's)
        except BaseException:
            if not stop_requested():
                raise
            ignore_signals()
            _kill_pool_workers()
            raise Stopped(stop_signal()) from None


def ignore_signals() -> None:
    """Ignore further SIGINT and SIGTERM until :func:`interruptible` ends (the clean-up)."""
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_IGN)


class Channel:
    """A local socket the worker processes report to: their pid once, then the number of
    points they finish, read into ``progress`` (anything with ``update(n)`` and ``done``).
    With it the main process can stop its workers itself. A dask cluster's workers, maybe
    on other machines, report per chain instead (``local=False``: no socket)."""

    def __init__(self, progress, local: bool):
        self.progress, self.address = progress, None
        self._pids: set[int] = set()
        self._lock, self._closed = threading.Lock(), False
        if not local:
            return
        from multiprocessing.connection import Listener

        self.key = os.urandom(16)
        self._listener = Listener(authkey=self.key)
        self.address = self._listener.address
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while True:
            try:
                conn = self._listener.accept()
            except OSError:  # the listener is closed
                return
            except Exception:  # a client that died in the handshake, or a stranger: next one
                continue
            threading.Thread(target=self._read, args=(conn,), daemon=True).start()

    def _read(self, conn):
        pid = None
        with contextlib.suppress(EOFError, OSError), conn:
            while True:
                message = conn.recv()
                with self._lock:
                    if isinstance(message, tuple):
                        pid = message[1]
                        if pid != os.getpid():  # one worker: joblib runs the chains here
                            self._pids.add(pid)
                    elif not self._closed:  # a report read after the sweep ended is not news
                        self.progress.update(message)
        with self._lock:
            self._pids.discard(pid)  # its process is gone: never signal a pid that may be reused

    @property
    def endpoint(self):
        """What a worker needs to connect: (address, key), or None."""
        return None if self.address is None else (self.address, self.key)

    def stop_workers(self, timeout: float = 10.0) -> None:
        """Kill the worker processes that reported and wait until they have exited."""
        with self._lock:
            pids = set(self._pids)
        for pid in pids:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        deadline = time.monotonic() + timeout
        while pids and time.monotonic() < deadline:
            for pid in list(pids):
                try:
                    if os.waitpid(pid, os.WNOHANG)[0]:
                        pids.discard(pid)
                except ChildProcessError:  # reaped already (joblib's abort waits for its workers)
                    pids.discard(pid)
            time.sleep(0.01)

    def close(self, done: int | None = None) -> None:
        """Stop listening; ``done``, if given, is the final count of points (reports still in
        flight are then counted here, once)."""
        with self._lock:
            self._closed = True
            if done is not None and done > self.progress.done:
                self.progress.update(done - self.progress.done)
        if self.address is not None:
            self._listener.close()


# --------------------------------------------------------------------------------------
# Worker side

_WORKER: dict = {"ready": False}


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(0.2)
    os._exit(1)  # the main process is gone (SIGKILL): do not solve for nobody


def worker_setup(main_pid: int) -> None:
    """Once per worker process started by the main process (joblib's local workers):
    ignore Ctrl-C, which the main process handles by stopping the pool, and end when the
    main process is gone. Nothing in the main process itself or in a dask worker."""
    if _WORKER["ready"] or os.getpid() == main_pid:
        return
    _WORKER["ready"] = True
    if os.getppid() != main_pid:  # a dask worker: its nanny and scheduler look after it
        return
    with contextlib.suppress(ValueError):  # not the main thread: nothing to do
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(main_pid,), daemon=True).start()


def reporter(endpoint):
    """``report(n)``: send n finished points to the main process's :class:`Channel`."""
    if endpoint is None:
        return lambda n: None
    from multiprocessing.connection import Client

    address, key = endpoint
    if _WORKER.get("address") != address:  # one connection per worker process and sweep
        conn = Client(address, authkey=key)
        conn.send(("pid", os.getpid()))
        _WORKER.update(address=address, conn=conn)
    return _WORKER["conn"].send


def _launch_without_ctrl_c(launch):
    def launch_blocked(*args, **kwargs):
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            return launch(*args, **kwargs)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)

    launch_blocked.ctrl_c_blocked = True
    return launch_blocked


def block_ctrl_c_in_new_workers() -> None:
    """Start joblib's local workers with SIGINT blocked: a Ctrl-C goes to the whole terminal
    group, and a worker still importing numpy when it comes would print a traceback of its
    own; the main process stops the pool. A blocked signal mask is inherited through fork and
    exec (loky launches its workers with ``restore_signal`` off), so the worker never sees
    SIGINT, from its first instruction on. Where loky launches otherwise, nothing changes."""
    if not hasattr(signal, "pthread_sigmask"):
        return
    try:
        from joblib.externals.loky.backend import fork_exec as module
    except ImportError:
        return
    launch = getattr(module, "fork_exec", None)
    if launch is not None and not getattr(launch, "ctrl_c_blocked", False):
        module.fork_exec = _launch_without_ctrl_c(launch)


def _in_worker(main_pid: int, fn, *args, **kwargs):
    worker_setup(main_pid)
    return fn(*args, **kwargs)


def parallel(tasks, **options):
    """``joblib.Parallel(**options)(tasks)`` with every task run as a worker should be
    (:func:`worker_setup`: Ctrl-C is the main process's, an orphan ends): ``tasks`` are
    ``joblib.delayed`` calls."""
    from joblib import Parallel

    block_ctrl_c_in_new_workers()
    main_pid = os.getpid()
    return Parallel(**options)((_in_worker, (main_pid, fn, *args), kwargs) for fn, args, kwargs in tasks)
