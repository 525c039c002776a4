"""A computation run in a forked child process while the caller goes on with its own work.

:class:`Forked` forks the calling process: the child (a copy of the parent's memory at that
moment, shared page by page until either side writes) computes ``func(*args)`` and sends
the result, pickled, through a pipe; :meth:`Forked.result` waits for it in the parent and
returns it, or raises the child's exception. The two processes run on two cores at once
without sharing the GIL, at the cost of the child's own new arrays (the parent's are shared).

The child runs only the function: it never returns into the caller's code, runs no exit
handlers and flushes no inherited buffers (``os._exit``). Its CPU seconds and wall seconds
are in :attr:`Forked.cpu` and :attr:`Forked.wall` once the result is in. :meth:`Forked.cancel`
kills and reaps a child whose result is no longer wanted (an error or Ctrl-C in the
parent); a child whose parent died is not left behind (it gets SIGKILL on the parent's
death, Linux).

Used by :mod:`dem_static.scene.run` for the companion solves of the section error estimate
(docs/stresses.md).
"""

from __future__ import annotations

import os
import pickle
import signal
import time
import warnings

from ..errors import ResourceError


def available() -> bool:
    """True where a child can be forked and there is a second core to run it on."""
    from ..solvers.threads import cores
    return hasattr(os, "fork") and cores() >= 2


class Forked:
    """``func(*args)`` computed in a forked child (see the module doc)."""

    def __init__(self, func, *args):
        read, write = os.pipe()
        t0 = time.perf_counter()
        with warnings.catch_warnings():      # Python >= 3.12 warns of forking with threads
            warnings.simplefilter("ignore", DeprecationWarning)
            pid = os.fork()
        if pid == 0:                         # the child: compute, send, leave
            os.close(read)
            _child(write, func, args, t0)
        os.close(write)
        self.pid, self._read = pid, read
        self.cpu = self.wall = None

    def result(self):
        """The child's ``func(*args)`` (waits for it); its exception is raised here."""
        chunks = []
        try:
            while True:
                chunk = os.read(self._read, 1 << 20)
                if not chunk:
                    break
                chunks.append(chunk)
        finally:
            self._close()
        _, status = os.waitpid(self.pid, 0)
        self.pid = None
        if not chunks and os.WIFSIGNALED(status):      # e.g. the kernel's out-of-memory killer
            raise ResourceError(f"background process killed by signal {os.WTERMSIG(status)} "
                                f"(out of memory?)")
        if not chunks:
            raise RuntimeError(f"background process ended without a result (wait status "
                               f"{status})")
        ok, value, self.cpu, self.wall = pickle.loads(b"".join(chunks))
        if not ok:
            raise value
        return value

    def cancel(self) -> None:
        """Kill the child (if still there) and reap it."""
        if self.pid is not None:
            try:
                os.kill(self.pid, signal.SIGKILL)
                os.waitpid(self.pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
            self.pid = None
        self._close()

    def _close(self):
        if self._read is not None:
            os.close(self._read)
            self._read = None


def _child(fd, func, args, t0):
    """In the child: ``func(*args)`` and its CPU and wall seconds, pickled into ``fd``; then
    ``os._exit`` whatever happens."""
    try:
        _die_with_parent()
        c0 = time.process_time()
        try:
            out = (True, func(*args))
        except BaseException as error:          # handed to the parent
            out = (False, error)
        out += (time.process_time() - c0, time.perf_counter() - t0)
        try:
            payload = pickle.dumps(out)
        except Exception as error:              # an unpicklable result or exception
            payload = pickle.dumps((False, RuntimeError(f"background: {out[1]!r} ({error})"),
                                    *out[2:]))
        view = memoryview(payload)
        while view:
            view = view[os.write(fd, view):]
    finally:
        os._exit(0)


def _die_with_parent():
    """SIGKILL for this process when its parent dies (Linux prctl PR_SET_PDEATHSIG)."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)     # PR_SET_PDEATHSIG
    except (OSError, AttributeError):            # pragma: no cover (not Linux)
        pass
