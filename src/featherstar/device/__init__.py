"""The device: the Arduino board driving servos and solenoids (and the rig's load cell).

``Device(url)`` opens any pyserial URL: a real port, a simulated board's pty, or the pure-Python
twin at ``sim://`` (registered here through ``serial.protocol_handler_packages``). Protocol:
firmware/PROTOCOL.md.
"""

from typing import TYPE_CHECKING

import serial

from featherstar.lazy import lazy_package

if TYPE_CHECKING:
    from featherstar.device.config import SafetyConfig, ServoConfig
    from featherstar.device.driver import Device, parse_target
    from featherstar.device.errors import (BadState, Busy, DeviceError, DeviceRejected, DeviceTimeout, NotArmed,
                                           OutOfRange, ProtocolError, Unsupported)
    from featherstar.device.protocol import BoardStatus, HelloInfo, Sample

lazy_package(__name__, {
    "featherstar.device.config": ("SafetyConfig", "ServoConfig"),
    "featherstar.device.driver": ("Device", "parse_target"),
    "featherstar.device.errors": ("BadState", "Busy", "DeviceError", "DeviceRejected", "DeviceTimeout", "NotArmed",
                                  "OutOfRange", "ProtocolError", "Unsupported"),
    "featherstar.device.protocol": ("BoardStatus", "HelloInfo", "Sample"),
})

if "featherstar.device.urlhandler" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("featherstar.device.urlhandler")

__all__ = ["BadState", "BoardStatus", "Busy", "Device", "DeviceError", "DeviceRejected", "DeviceTimeout",
           "HelloInfo", "NotArmed", "OutOfRange", "ProtocolError", "Sample", "SafetyConfig", "ServoConfig",
           "Unsupported", "parse_target"]
