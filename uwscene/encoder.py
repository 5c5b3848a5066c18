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
The libraries doing the work (OpenCV's PNG, libx264 through PyAV, zstd, Mesa's llvmpipe)
release the GIL. `call` runs a function on the worker and waits for its result: the run loop's
renderer lives on the worker's thread (its GL context is current there), and `later` queues a
render whose image (a `Later`) the writers' calls queued after it receive.
"""
from __future__ import annotations

import queue
import threading
import time
from contextlib import suppress
from pathlib import Path

from uwscene.errors import OutputError, os_reason

QUEUE_SIZE = 32   # calls waiting at most: a few seconds of 10 Hz frames (each about 0.2 MB)


class Later:
    """A value an earlier call in the FIFO computes (e.g. the image a queued render makes):
    writers' calls queued after it get the value in its place (Deferred resolves it), and
    `value()` waits for it in any thread."""
    __slots__ = ("_done", "_value", "_error")

    def __init__(self) -> None:
        self._done = threading.Event()
        self._value = self._error = None

    def run(self, fn, args, kw) -> None:
        """Compute the value (in the worker); an exception is kept for `value()`."""
        try:
            self._value = fn(*args, **kw)
        except BaseException as e:
            self._error = e
        finally:
            self._done.set()

    def cancel(self, why: BaseException) -> None:
        if not self._done.is_set():
            self._error = why
            self._done.set()

    def value(self):
        self._done.wait()
        if self._error is not None:
            raise self._error
        return self._value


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
                fn, args, kw, always = job
                if always:          # a clean-up (a writer's salvage): runs even after an error
                    with suppress(Exception):
                        fn(*args, **kw)
                elif self._error is None and not self._discard:
                    try:
                        fn(*args, **kw)
                    except BaseException as e:   # raised in the caller's thread: see _raise
                        self._error = e
                elif isinstance(getattr(fn, "__self__", None), Later):   # dropped: nobody waits forever
                    fn.__self__.cancel(RuntimeError("the encoder stopped on an earlier error"))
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
            self._queue.put((fn, args, kw, False))

    def submit_cleanup(self, fn, *args) -> None:
        """Queue fn(*args) to run after what is queued even when those calls fail or are dropped
        (abort); its own errors are ignored. Raises nothing."""
        if self._thread is None:
            with suppress(Exception):
                fn(*args)
        else:
            self._queue.put((fn, args, {}, True))

    def later(self, fn, *args, **kw) -> Later:
        """Queue fn(*args, **kw); its result is the returned Later's value (computed now when
        not threaded)."""
        out = Later()
        self.submit(out.run, fn, args, kw)
        return out

    def call(self, fn, *args, **kw):
        """fn(*args, **kw) run by the worker, in FIFO order, and its result (or its exception),
        waited for: for objects that belong to the worker's thread (the renderer's GL context)."""
        out = self.later(fn, *args, **kw)
        try:
            return out.value()
        except RuntimeError:
            self._raise()          # dropped after an earlier error: that error is the news
            raise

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
    Reading a data attribute waits for the queue first. A Later among the arguments is replaced
    by its value when the call runs."""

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

    def cleanup(self, name: str) -> None:
        """Queue the writer's method `name` (e.g. "salvage") as a clean-up (Encoder.submit_cleanup):
        it runs in the thread that owns the writer, after the calls queued before it."""
        self._encoder.submit_cleanup(getattr(self._writer, name))

    def _call(self, fn, args, kw) -> None:
        args = tuple(a.value() if isinstance(a, Later) else a for a in args)
        try:
            fn(*args, **kw)
        except OSError as exc:
            if self._on_error is not None:
                with suppress(Exception):
                    self._on_error()
            raise OutputError(self._path, os_reason(exc)) from exc
