"""A daemon thread that hands whatever has queued up to one callback in
batches (the rerun mirror's worker: the node's tick only enqueues, the
logging runs beside it).  No rerun, no ROS."""

from __future__ import annotations

import queue
import threading
import time
from typing import Callable, List, Optional

#: how long the worker waits for more items once it has one [s]
GATHER_S = 0.1


class BatchWorker:
    """Calls ``handle(items)`` from a daemon thread with what has queued up
    (up to ``batch`` items, waiting at most :data:`GATHER_S` for more once
    it has one).  At most ``max_queue`` items wait; :meth:`offer` refuses
    more.  An exception of ``handle`` is reported once, as
    ``"Type: text"`` appended to ``errors`` (a list the caller may share),
    and the worker keeps draining."""

    def __init__(self, handle: Callable[[list], None], max_queue: int = 200,
                 batch: int = 20, name: str = "batch_worker",
                 errors: Optional[List[str]] = None):
        self.handle = handle
        self.batch = int(batch)
        self.errors = [] if errors is None else errors
        self._queue = queue.Queue(maxsize=max_queue)
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    def offer(self, item) -> bool:
        """Queue ``item`` (never None); False when the queue is full."""
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            return False
        return True

    def close(self, timeout: float = 30.0):
        """Handle everything queued, then end the thread (waiting at most
        ``timeout`` seconds)."""
        self._queue.put(None)
        self._thread.join(timeout=timeout)

    def _work(self):
        done = False
        while not done:
            item = self._queue.get()
            if item is None:
                return
            items = [item]
            # gather a batch: what is queued now, else wait a little for more
            deadline = time.monotonic() + GATHER_S
            while len(items) < self.batch:
                try:
                    nxt = self._queue.get(timeout=max(0.0, deadline - time.monotonic()))
                except queue.Empty:
                    break
                if nxt is None:
                    done = True
                    break
                items.append(nxt)
            try:
                self.handle(items)
            except Exception as exc:  # report once, keep draining
                if not self.errors:
                    self.errors.append(f"{type(exc).__name__}: {exc}")
