"""Work in a forked copy of the process: JSBSim's state is copied with it, so a prediction or a
linearisation runs on a copy of the flight and the flight itself is left as it was; and JSBSim's
messages silenced."""

from __future__ import annotations

import contextlib
import os

__all__ = ["fork_finish", "fork_start", "quiet"]


@contextlib.contextmanager
def quiet():
    """Silence JSBSim's own messages on the standard output (it prints on some trim failures)."""
    import sys

    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real stdout (e.g. captured by pytest)
        yield
        return
    saved = os.dup(fd)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), fd)
        try:
            yield
        finally:
            os.dup2(saved, fd)
            os.close(saved)


def _read_all(fd, deadline=None):
    """Everything until the end of ``fd``; None when ``deadline`` (``time.monotonic``) passed."""
    import select
    import time

    chunks = []
    try:
        while True:
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([fd], [], [], left)[0]:
                    return None
            chunk = os.read(fd, 65536)
            if not chunk:
                return b"".join(chunks)
            chunks.append(chunk)
    finally:
        os.close(fd)


def fork_start(work):
    """Run ``work() -> bytes`` in a forked child; returns ``(pid, fd)`` for :func:`fork_finish`."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        code = 0
        try:
            os.close(r)
            data = work()
            view = memoryview(data)
            while view:
                view = view[os.write(w, view) :]
        except BaseException:  # noqa: BLE001 - the parent sees no data
            code = 1
        finally:
            os._exit(code)
    os.close(w)
    return pid, r


def fork_finish(handle, timeout=None):
    """The bytes the child of :func:`fork_start` sent (empty if it failed, or if it had not
    finished within ``timeout`` seconds: it is then killed)."""
    import signal
    import time

    pid, fd = handle
    data = _read_all(fd, None if timeout is None else time.monotonic() + timeout)
    if data is None:
        os.kill(pid, signal.SIGKILL)
        data = b""
    os.waitpid(pid, 0)
    return data
