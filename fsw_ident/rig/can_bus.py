"""Bus time for simulated CAN participants: frames take the time their bits take at the bitrate.

:class:`BusClock` is the shared medium: one frame at a time, each occupying the bus for
``netcan.frame_bits(dlc) / bitrate`` seconds, in the order they were sent (a controller's
transmit queue). In ``realtime`` mode bus time is wall time and a frame reaches its receivers when
its transmission ends (a virtual bus then behaves like a real one at that bitrate); otherwise time
is simulated and only advances by transmissions and explicit waits, so a simulation runs as fast
as the computer allows with the timing of the real bus.

:class:`PacedBus` wraps any python-can bus so that its frames take bus time.
"""

from __future__ import annotations

import heapq
import itertools
import threading
import time

import can

from fsw_ident.rig import netcan


class BusClock:
    """The time of a CAN bus shared by its participants (s since the clock started)."""

    def __init__(self, bitrate: int = 1_000_000, realtime: bool = False):
        if bitrate <= 0:
            raise ValueError("the bitrate must be positive")
        self.bitrate = bitrate
        self.realtime = realtime
        self._origin = time.perf_counter()
        self._virtual_now = 0.0
        self._free_at = 0.0
        self._lock = threading.Lock()
        self.bits_sent = 0
        self._deliveries: list = []               # heap of (end time, order, bus, message)
        self._order = itertools.count()
        self._wake = threading.Condition()
        self._courier: threading.Thread | None = None

    def now(self) -> float:
        if self.realtime:
            return time.perf_counter() - self._origin
        return self._virtual_now

    def transmit(self, data_length: int) -> float:
        """Queue one frame on the bus; returns the time its transmission ends (in simulated
        time, the clock moves there)."""
        bits = netcan.frame_bits(data_length)
        with self._lock:
            start = max(self.now(), self._free_at)
            end = start + bits / self.bitrate
            self._free_at = end
            self.bits_sent += bits
            if not self.realtime:
                self._virtual_now = end
        return end

    def account(self, bits: int, end: float) -> None:
        """Book ``bits`` of frames whose timing was computed in closed form (simulated time
        only), the last transmission ending at ``end``: the clock moves there."""
        if self.realtime:
            raise ValueError("frames take wall time on a realtime bus; they cannot be booked")
        with self._lock:
            self._free_at = self._virtual_now = max(self._virtual_now, end)
            self.bits_sent += bits

    def wait_until(self, moment: float) -> None:
        """Let bus time reach ``moment`` (sleeping in realtime mode)."""
        if self.realtime:
            self._sleep_until(moment)
        else:
            with self._lock:
                self._virtual_now = max(self._virtual_now, moment)

    def deliver(self, bus: can.BusABC, message: can.Message, moment: float) -> None:
        """Hand ``message`` to ``bus`` when bus time reaches ``moment`` (now, in simulated
        time; from a courier thread in realtime mode, so that the sender goes on)."""
        if not self.realtime:
            bus.send(message)
            return
        with self._wake:
            heapq.heappush(self._deliveries, (moment, next(self._order), bus, message))
            if self._courier is None:
                self._courier = threading.Thread(target=self._courier_loop, daemon=True,
                                                 name="CAN bus timing")
                self._courier.start()
            self._wake.notify()

    def _courier_loop(self) -> None:
        while True:
            with self._wake:
                while not self._deliveries:
                    self._wake.wait()
                moment, _, bus, message = self._deliveries[0]
                if moment - self.now() > 3e-4:
                    self._wake.wait(moment - self.now() - 2e-4)
                    continue
            self._sleep_until(moment)
            with self._wake:
                heapq.heappop(self._deliveries)
            bus.send(message)

    def _sleep_until(self, moment: float) -> None:
        while True:
            remaining = moment - self.now()
            if remaining <= 0:
                return
            # sleep most of the way (releasing the GIL), then yield until the moment
            time.sleep(remaining - 2e-4 if remaining > 3e-4 else 0)


class PacedBus:
    """A python-can bus whose frames take bus time on a shared :class:`BusClock`: ``send``
    queues the frame and returns at once, as a controller's transmit buffer does; the frame
    reaches the other participants when its transmission has ended."""

    def __init__(self, bus: can.BusABC, clock: BusClock):
        self.bus, self.clock = bus, clock

    def send(self, message: can.Message, timeout: float | None = None) -> None:
        self.clock.deliver(self.bus, message, self.clock.transmit(len(message.data)))

    def recv(self, timeout: float | None = None) -> can.Message | None:
        return self.bus.recv(timeout)

    def shutdown(self) -> None:
        self.bus.shutdown()


def to_message(frame: netcan.Frame) -> can.Message:
    return can.Message(arbitration_id=frame.arbitration_id, data=frame.data, is_extended_id=False)


def to_frame(message: can.Message) -> netcan.Frame | None:
    """The protocol frame of a received message; None for extended, remote or error frames."""
    if message.is_extended_id or message.is_remote_frame or message.is_error_frame:
        return None
    return netcan.Frame(message.arbitration_id, bytes(message.data[:message.dlc]))
