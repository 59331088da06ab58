"""A two-ended CAN bus inside one process, for the lockstep simulated board.

python-can's ``virtual`` interface serves any number of buses on a channel, from any thread: every
``send`` deep-copies the message (``Message.__deepcopy__``, ~8 µs) and every ``recv`` goes
through a locked ``queue.Queue``. In a lockstep session the board and the host are one thread and
exactly two ends, so those costs were ~25 µs of every simulated millisecond (docs/PERFORMANCE.md).

:func:`lockstep_pair` gives the two ends as ``can.BusABC`` buses: ``send`` puts a fresh
``can.Message`` (its own copy of the data, as the virtual bus gives) on the other end's deque,
``recv`` pops its own. Frames arrive in order, never to their sender, and what a receiver does to
a message cannot reach the sender's. A shut-down end refuses to send, like the virtual bus.

``recv`` with a timeout on an empty bus waits for the other end in short sleeps: a lockstep loop
never needs that (it polls with 0), but a second thread may.

    board_end, host_end = lockstep_pair("palp-sim-1")
"""
from __future__ import annotations

import collections
import time

import can


class LockstepBus(can.BusABC):
    """One end of a :func:`lockstep_pair` (python-can ``BusABC``: ``send``, ``recv``, filters)."""

    _POLL_S = 0.0002

    def __init__(self, channel: str = "lockstep", **kwargs):
        super().__init__(channel=channel, **kwargs)
        self.channel = channel
        self.channel_info = f"lockstep bus {channel!r}"
        self._inbox: collections.deque = collections.deque()
        self._peer: LockstepBus | None = None
        self._open = True

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        peer = self._peer
        if not self._open or peer is None or not peer._open:
            raise can.CanOperationError(f"{self.channel_info}: the bus is shut down")
        peer._inbox.append(can.Message(
            timestamp=time.time(), arbitration_id=msg.arbitration_id, is_extended_id=msg.is_extended_id,
            is_remote_frame=msg.is_remote_frame, is_error_frame=msg.is_error_frame, channel=self.channel,
            dlc=msg.dlc, data=bytes(msg.data), is_fd=msg.is_fd, is_rx=True, bitrate_switch=msg.bitrate_switch,
            error_state_indicator=msg.error_state_indicator, check=False))

    def recv(self, timeout: float | None = None) -> can.Message | None:
        # BusABC.recv's clock arithmetic and filter loop, skipped when nothing needs them (the
        # lockstep loop polls with 0 and sets no filters).
        if not self._filters and self._open:
            if self._inbox:
                return self._inbox.popleft()
            if timeout == 0:
                return None
        return super().recv(timeout)

    def _recv_internal(self, timeout: float | None):
        if not self._open:
            raise can.CanOperationError(f"{self.channel_info}: the bus is shut down")
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            while self._inbox:  # frames the filters refuse are dropped, as a controller would
                msg = self._inbox.popleft()
                if self._matches_filters(msg):
                    return msg, True
            if deadline is not None and time.monotonic() >= deadline:
                return None, False
            time.sleep(self._POLL_S)

    def shutdown(self) -> None:
        self._open = False
        super().shutdown()


def lockstep_pair(channel: str = "lockstep") -> tuple[LockstepBus, LockstepBus]:
    """The two ends of a new lockstep bus: what one sends, the other receives."""
    a, b = LockstepBus(channel), LockstepBus(channel)
    a._peer, b._peer = b, a
    return a, b
