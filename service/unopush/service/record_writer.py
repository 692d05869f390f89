"""The writer thread of one run record: ``run.mcap`` written incrementally while the goal runs.

The goal's tick loop only puts ``(topic, log time, message)`` on a queue (a microsecond, on the
event loop); this thread turns them into the Foxglove channels (``record_channels``) of its own
``foxglove.Context``, whose one sink is the MCAP file (foxglove-sdk's ``open_mcap``, zstd chunks).
It flushes at least every ``FLUSH_S``: each flush ends a chunk, so a service killed mid-goal leaves
a file readable up to its last second (without the summary at the end, and without ``/result``:
recognisably incomplete). :meth:`RecordWriter.finish` logs the result, writes the ``result``
metadata and closes the file (the summary, which makes it indexed); :meth:`RecordWriter.abandon`
closes it without a result.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from pathlib import Path
from typing import Any

# imported with the service (not by the first goal's writer thread, which would hold the GIL for it mid-goal)
import foxglove
from foxglove.mcap import MCAPWriteOptions

from unopush.service.record_channels import RunChannels

log = logging.getLogger(__name__)

FLUSH_S = 1.0      # the longest a message waits in memory before it is on disk
_STOP = object()   # the queue's end marker

# record topic (RunRecord.log) -> RunChannels method
HANDLERS = {"/goal": "goal", "/workspace": "workspace", "/reference": "reference", "/object_pose": "pose",
            "/ee_state": "ee_state", "/command": "command", "/feedback": "feedback", "/result": "result"}


class RecordWriter(threading.Thread):
    """One record's MCAP file; every method but :meth:`finish` returns at once."""

    def __init__(self, path: Path, flush_s: float = FLUSH_S):
        super().__init__(name=f"record-{path.parent.name}", daemon=True)
        self.path = path
        self.flush_s = flush_s
        self.error: BaseException | None = None
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._failed_topics: set[str] = set()

    def put(self, topic: str, t_ns: int, data: Any) -> None:
        self._queue.put((topic, t_ns, data))

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self._queue.put(("metadata", name, values))

    def abandon(self) -> None:
        """Close the file without a result (the goal ended without one); does not wait."""
        self._queue.put(_STOP)

    def finish(self, result: dict[str, Any], t_ns: int, timeout_s: float = 30.0) -> None:
        """Log the result, close the file and wait for it (blocking: call it off the event loop); raise
        the error that kept the file from being written, if any."""
        self.put("/result", t_ns, result)
        self.metadata("result", {"status": str(result.get("status")), "complete": "true"})
        self._queue.put(_STOP)
        self.join(timeout_s)
        if self.is_alive():
            raise TimeoutError(f"the run record {self.path} was not closed within {timeout_s:.0f} s")
        if self.error is not None:
            raise self.error

    # -- the thread -------------------------------------------------------------------------------
    def run(self) -> None:
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            context = foxglove.Context()
            # compression_threads=0: compress in this thread (the machine's cores belong to the control loop)
            writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=context,
                                        writer_options=MCAPWriteOptions(compression_threads=0, profile=""))
            channels = RunChannels(context)
        except BaseException as exc:  # noqa: BLE001 - an unwritable folder: reported by finish()
            self.error = exc
            self._drain()
            return
        try:
            self._loop(writer, channels)
        except BaseException as exc:  # noqa: BLE001 - a disk error mid-goal: the goal goes on without a record
            self.error = exc
            self._drain()
        finally:
            try:
                channels.close()
            except Exception:  # noqa: BLE001 - the file must still be closed
                log.exception("run record %s: closing its channels failed", self.path)
            try:
                writer.close()
            except Exception as exc:  # noqa: BLE001
                self.error = self.error or exc

    def _loop(self, writer, channels) -> None:
        next_flush = time.monotonic() + self.flush_s
        while True:
            try:
                item = self._queue.get(timeout=max(0.0, next_flush - time.monotonic()))
            except queue.Empty:
                item = None
            if item is _STOP:
                return
            if item is not None:
                self._handle(writer, channels, item)
            now = time.monotonic()
            if now >= next_flush:
                channels.object_path(time.time_ns())
                writer.flush()
                next_flush = now + self.flush_s

    def _handle(self, writer, channels, item: tuple) -> None:
        topic, t_or_name, data = item
        if topic == "metadata":
            writer.write_metadata(t_or_name, data)
            return
        try:
            # contract messages are queued as they are (immutable): their to_dict() runs here, not on the event loop
            getattr(channels, HANDLERS[topic])(data.to_dict() if hasattr(data, "to_dict") else data, t_or_name)
        except (KeyError, TypeError, ValueError) as exc:  # a malformed message loses itself, not the record
            if topic not in self._failed_topics:
                self._failed_topics.add(topic)
                log.warning("run record %s: a %s message could not be recorded: %r", self.path, topic, exc)

    def _drain(self) -> None:
        """After a failure: take the queue's messages until the end marker, so none stay in memory."""
        while self._queue.get() is not _STOP:
            pass
