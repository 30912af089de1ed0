"""A simulated six-axis F/T sensor board that answers the CAN protocol like the real one.

It turns the wrench applied to it (N, N*m in its own frame) into gauge readings through the
inverse of its calibration matrix, adds a bias that drifts with the board temperature and noise,
rounds to 16-bit ADC counts with saturation, and reports the status bits a real board sets
(ADC saturation, supply, bad calibration, temperature). Faults can be injected for tests: silence,
extra status bits, malformed or foreign frames, bus errors.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import can
import numpy as np

from fsw_ident.rig import netcan
from fsw_ident.rig.can_bus import to_frame, to_message
from fsw_ident.rig.ft_calibration import SensorCalibration


@dataclass(frozen=True)
class GaugeModel:
    """How the gauges read besides the load (ADC counts and degrees Celsius)."""

    noise_counts: float = 2.0
    bias_counts: tuple[float, ...] = (310.0, -120.0, 85.0, -40.0, 230.0, -175.0)
    drift_counts_per_kelvin: tuple[float, ...] = (3.0, -2.0, 4.0, 1.5, -2.5, 2.0)
    temperature_c: float = 25.0
    warming_c_per_hour: float = 1.5
    temperature_range_c: tuple[float, float] = (0.0, 60.0)


@dataclass(frozen=True)
class SensorFaults:
    """Faults to inject. ``silent_after``: stop answering after that many gauge reads;
    ``status_bits``: bits set in every status word; ``garbage_every``: after every n-th reply
    also send a frame of wrong length and one with an unknown opcode; ``bus_error_every``: every
    n-th send fails with a CAN error (the frame is lost); ``supply_volts``: out of 10..30 sets
    the supply bits."""

    silent_after: int | None = None
    status_bits: int = 0
    garbage_every: int = 0
    bus_error_every: int = 0
    supply_volts: float = 24.0


class SimulatedSensor:
    """A sensor board on a bus. ``load(t)`` gives the applied wrench (N, N*m, sensor frame) at
    bus time ``t``; ``clock`` is the bus's :class:`fsw_ident.rig.can_bus.BusClock`."""

    def __init__(self, bus, calibration: SensorCalibration, load: Callable[[float], np.ndarray],
                 clock, rng: np.random.Generator, base_id: int = 0x7F,
                 gauges: GaugeModel = GaugeModel(), faults: SensorFaults = SensorFaults(),
                 firmware: tuple[int, int, int] = (2, 3, 117), serial: str | None = None):
        self.bus, self.calibration, self.load, self.clock = bus, calibration, load, clock
        self.rng, self.base_id, self.gauges, self.faults = rng, base_id, gauges, faults
        self.firmware = firmware
        self.serial = (serial or calibration.serial or "FT000000")[:8]
        self._inverse = np.linalg.inv(calibration.matrix)
        self.active_calibration = 0
        self.reads = 0
        self.sent = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- the board ----------------------------------------------------------------------------

    def gauge_reading(self, t: float) -> tuple[int, np.ndarray]:
        """Status word and the six int16 gauge readings at bus time ``t``."""
        status, gauges = self.gauge_readings(np.array([t]), np.asarray(self.load(t))[None])
        return int(status[0]), gauges[0]

    def gauge_readings(self, t: np.ndarray, applied: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Status words ``(N,)`` and int16 gauge readings ``(N, 6)`` of readings at bus times
        ``t`` (N,) s under the wrenches ``applied`` (N, 6) N, N*m: the noise drawn reading after
        reading, so N readings at once are the N readings one at a time, bit for bit."""
        g = self.gauges
        temperature = g.temperature_c + g.warming_c_per_hour * t / 3600.0
        wrench = np.asarray(applied, dtype=float) / self.calibration.to_si
        # one matrix-vector product per reading (stacked), not a matrix product of all of them,
        # whose rows BLAS may sum in another order than a single reading's
        raw = ((self._inverse @ wrench[..., None])[..., 0] + np.asarray(g.bias_counts)
               + np.asarray(g.drift_counts_per_kelvin) * (temperature - g.temperature_c)[:, None]
               + self.rng.normal(scale=g.noise_counts, size=wrench.shape))
        status = np.full(len(t), self.faults.status_bits, dtype=np.int64)
        conditions = ((1 << 1, np.any(raw > 32767, axis=1)),
                      (1 << 2, np.any(raw < -32768, axis=1)),
                      (1 << 4, self.faults.supply_volts > 30),
                      (1 << 5, self.faults.supply_volts < 10),
                      (1 << 6, self.active_calibration != 0),
                      (1 << 11, temperature > g.temperature_range_c[1]),
                      (1 << 12, temperature < g.temperature_range_c[0]))
        for bit, condition in conditions:
            status |= np.where(condition, bit, 0)
        status |= np.where(status & ~netcan.ANY_ERROR, netcan.ANY_ERROR, 0)
        return status, np.clip(np.round(raw), -32768, 32767).astype(int)

    def handle(self, frame: netcan.Frame) -> list[netcan.Frame]:
        """The frames the board sends in answer to one received frame (none if not for it)."""
        if frame.base_id != self.base_id:
            return []
        try:
            opcode, argument = netcan.parse_request(frame)
        except netcan.ProtocolError:
            return []
        base = self.base_id
        if opcode == netcan.READ_GAUGES:
            self.reads += 1
        if self.faults.silent_after is not None and self.reads > self.faults.silent_after:
            return []
        if opcode == netcan.READ_GAUGES:
            return list(netcan.gauges_reply(base, *self.gauge_reading(self.clock.now())))
        if opcode == netcan.READ_MATRIX:
            matrix = self.calibration.bus_matrix() if self.active_calibration == 0 \
                else np.zeros((6, 6))
            return list(netcan.matrix_row_reply(base, matrix[argument]))
        if opcode == netcan.SERIAL_NUMBER:
            return [netcan.serial_reply(base, self.serial)]
        if opcode == netcan.SET_CALIBRATION:
            self.active_calibration = argument
            return [netcan.calibration_reply(base, argument)]
        if opcode == netcan.COUNTS_PER_UNIT:
            return [netcan.counts_reply(base, self.calibration.counts_per_force,
                                        self.calibration.counts_per_torque)]
        if opcode == netcan.UNITS:
            return [netcan.units_reply(base, self.calibration.force_unit,
                                       self.calibration.torque_unit)]
        return [netcan.firmware_reply(base, *self.firmware)]

    # -- on the bus ---------------------------------------------------------------------------

    def service(self) -> int:
        """Answer every frame waiting on the bus without blocking; returns how many."""
        handled = 0
        while (message := self.bus.recv(0.0)) is not None:
            self._answer(message)
            handled += 1
        return handled

    def _answer(self, message: can.Message) -> None:
        frame = to_frame(message)
        if frame is None:
            return
        replies = self.handle(frame)
        if replies and self.faults.garbage_every and self.reads % self.faults.garbage_every == 0:
            replies = replies + [netcan.Frame(replies[0].arbitration_id, b"\x01\x02\x03"),
                                 netcan.Frame(netcan.identifier(self.base_id, 0x9), b"\0")]
        for reply in replies:
            self.sent += 1
            if self.faults.bus_error_every and self.sent % self.faults.bus_error_every == 0:
                continue                     # lost on the wire: the host sees nothing
            self.bus.send(to_message(reply))

    def start(self) -> "SimulatedSensor":
        """Answer from a thread of its own (for realtime use, e.g. ``fsw-ident acquire``)."""
        def run():
            while not self._stop.is_set():
                message = self.bus.recv(0.01)
                if message is not None:
                    self._answer(message)
        self._thread = threading.Thread(target=run, name="simulated F/T sensor", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
