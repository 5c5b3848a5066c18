"""Off-thread encoding of a run's outputs: PNG, H.264 and the MCAP messages (CDR payloads, chunk
compression) are written by one worker thread, in the order the run loop asked for them.

`Encoder` is a FIFO of calls: `submit(fn, ...)` queues a call (a full queue makes the caller wait:
nothing is dropped), the worker runs the calls one after the other, `drain()` waits for the queue
to empty. `Encoder.defer(writer, path)` wraps a writer (McapLog, FrameWriter) so that each of its
method calls is queued: a writer's calls keep their order, and so do the calls of all the writers
sharing one encoder, hence the outputs are byte-identical to calling the writers directly
(`threaded=False` does exactly that, inline). The arguments are read by the worker later: callers
hand over arrays they do not change afterwards (the run loop's samples and images are fresh).

Errors: the worker's first exception (an OSError is turned into OutputError naming the writer's
path) is raised in the calling thread by the next `submit` or `drain`; the worker then drops what
is queued and stops, and later calls run inline, so closing and salvaging work as without it.
The libraries doing the work (OpenCV's PNG, libx264 through PyAV, zstd) release the GIL.
"""
from __future__ import annotations

import queue
import threading
import time
from contextlib import suppress
from pathlib import Path

from uwscene.errors import OutputError, os_reason

QUEUE_SIZE = 32   # calls waiting at most: a few seconds of 10 Hz frames (each about 0.2 MB)


class Encoder:
    """A worker thread running submitted calls in FIFO order (threaded=False: inline)."""

    def __init__(self, threaded: bool = True, maxsize: int = QUEUE_SIZE):
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None
        self._discard = False
        if threaded:
            self._queue: queue.Queue = queue.Queue(maxsize=maxsize)
            self._thread = threading.Thread(target=self._work, name="uwscene-encoder", daemon=True)
            self._thread.start()

    @property
    def threaded(self) -> bool:
        return self._thread is not None

    def _work(self) -> None:
        while True:
            job = self._queue.get()
            try:
                if job is None:
                    return
                if self._error is None and not self._discard:
                    fn, args, kw = job
                    try:
                        fn(*args, **kw)
                    except BaseException as e:   # raised in the caller's thread: see _raise
                        self._error = e
            finally:
                self._queue.task_done()

    def _raise(self) -> None:
        """Raise the worker's error, once, after stopping the worker (later calls run inline)."""
        err = self._error
        if err is not None:
            self._error = None
            self.abort()
            raise err

    def submit(self, fn, *args, **kw) -> None:
        """Queue fn(*args, **kw) (waits while the queue is full); raises an earlier call's error."""
        self._raise()
        if self._thread is None:
            fn(*args, **kw)
        else:
            self._queue.put((fn, args, kw))

    def drain(self) -> float:
        """Wait until every queued call has run; raise the first error of one. Returns the
        seconds waited."""
        t0 = time.perf_counter()
        if self._thread is not None:
            self._queue.join()
        self._raise()
        return time.perf_counter() - t0

    def abort(self) -> None:
        """Drop the queued calls and stop the worker; later calls run inline. Safe twice."""
        self._discard = True
        self.close()
        self._discard = False

    def close(self) -> None:
        """Run what is queued (errors are kept for `drain`), then stop the worker. Safe twice."""
        t, self._thread = self._thread, None
        if t is not None:
            self._queue.put(None)
            t.join()

    def defer(self, writer, path: str | Path, on_error=None) -> "Deferred":
        """`writer` with its method calls queued here; see Deferred."""
        return Deferred(writer, self, path, on_error)


class Deferred:
    """A writer whose method calls are queued on an Encoder and run by its worker, in order.

    An OSError in a call becomes OutputError(path, the OS's reason), after `on_error()` (e.g.
    McapLog.salvage: the writer is cut back to what is complete in the thread that owns it).
    Reading a data attribute waits for the queue first."""

    def __init__(self, writer, encoder: Encoder, path: str | Path, on_error=None):
        self._writer, self._encoder, self._path, self._on_error = writer, encoder, path, on_error

    def __getattr__(self, name: str):
        attr = getattr(self._writer, name)
        if not callable(attr):
            self._encoder.drain()
            return getattr(self._writer, name)

        def call(*args, **kw) -> None:
            self._encoder.submit(self._call, attr, args, kw)
        call.__name__ = name
        return call

    def _call(self, fn, args, kw) -> None:
        try:
            fn(*args, **kw)
        except OSError as exc:
            if self._on_error is not None:
                with suppress(Exception):
                    self._on_error()
            raise OutputError(self._path, os_reason(exc)) from exc
