"""Bus time for simulated CAN participants: frames take the time their bits take at the bitrate.

:class:`BusClock` is the shared medium: one frame at a time, each occupying the bus for
``netcan.frame_bits(dlc) / bitrate`` seconds. In ``realtime`` mode a sender waits until its frame
has been transmitted (a virtual bus then behaves like a real one at that bitrate); otherwise time
is simulated and only advances by transmissions and explicit waits, so a simulation runs as fast
as the computer allows with the timing of the real bus.

:class:`PacedBus` wraps any python-can bus so that its ``send`` takes bus time.
"""

from __future__ import annotations

import threading
import time

import can

from fsw_ident import netcan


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

    def now(self) -> float:
        if self.realtime:
            return time.perf_counter() - self._origin
        return self._virtual_now

    def transmit(self, data_length: int) -> float:
        """Occupy the bus with one frame; returns the time its transmission ends."""
        bits = netcan.frame_bits(data_length)
        with self._lock:
            start = max(self.now(), self._free_at)
            end = start + bits / self.bitrate
            self._free_at = end
            self.bits_sent += bits
            if not self.realtime:
                self._virtual_now = end
        if self.realtime:
            self._sleep_until(end)
        return end

    def wait_until(self, moment: float) -> None:
        """Let bus time reach ``moment`` (sleeping in realtime mode)."""
        if self.realtime:
            self._sleep_until(moment)
        else:
            with self._lock:
                self._virtual_now = max(self._virtual_now, moment)

    def _sleep_until(self, moment: float) -> None:
        while True:
            remaining = moment - self.now()
            if remaining <= 0:
                return
            # sleep most of the way (releasing the GIL), then yield until the moment
            time.sleep(remaining - 2e-4 if remaining > 3e-4 else 0)


class PacedBus:
    """A python-can bus whose frames take bus time on a shared :class:`BusClock`."""

    def __init__(self, bus: can.BusABC, clock: BusClock):
        self.bus, self.clock = bus, clock

    def send(self, message: can.Message, timeout: float | None = None) -> None:
        message.timestamp = self.clock.transmit(len(message.data))
        self.bus.send(message, timeout)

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
