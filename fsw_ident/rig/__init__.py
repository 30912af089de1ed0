"""The identification rig: the F/T sensor's CAN wire protocol (ATI Net CAN style) and its
calibration files, bus timing, the host that reads the sensor, a simulated sensor board, the
load-test protocols and the virtual rig that runs them on a simulated robot into a recording.

May import :mod:`fsw_ident.errors`, :mod:`fsw_ident.files`, :mod:`fsw_ident.model` and
:mod:`fsw_ident.logs` (the virtual rig writes recordings); never the fit or anything above it.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "netcan": ["Frame", "ProtocolError"],
    "can_bus": ["BusClock", "PacedBus"],
    "ft_calibration": ["SensorCalibration", "read_calibration"],
    "ft_sensor": ["GaugeModel", "SensorFaults", "SimulatedSensor"],
    "ft_acquisition": ["SensorClient", "SensorNotAnswering", "stream_wrench"],
    "load_test": ["LoadProtocol", "MeasurementNoise", "simulate_static_test"],
    "virtual_rig": ["RigProtocol", "load_rig_protocol", "protocol_toml", "run_virtual_rig"],
})
