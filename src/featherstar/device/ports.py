"""Finding the board: the host's serial ports (pyserial's ``serial.tools.list_ports``), with the
Arduino Uno's USB ids marked.

The ids are the USB vendor:product pairs of the Uno's own USB-serial chip (an ATmega16U2 with
Arduino's firmware) as Arduino registers them, and of the WCH CH340 that most Uno clones carry
instead. A CH340 is only a *likely* Uno clone: the same chip sits on many other USB-serial
adapters.
"""

from __future__ import annotations

import dataclasses

#: (vendor id, product id) -> what a port with them is. Sources: Arduino's boards.txt for the
#: avr core (uno.vid.N / uno.pid.N: 2341:0043, 2341:0001, 2A03:0043 (arduino.org), 2341:0243) and WCH's
#: CH340 id 1A86:7523.
UNO_USB_IDS: dict[tuple[int, int], str] = {
    (0x2341, 0x0043): "Arduino Uno",
    (0x2341, 0x0001): "Arduino Uno",
    (0x2A03, 0x0043): "Arduino Uno",
    (0x2341, 0x0243): "Arduino Uno",
    (0x1A86, 0x7523): "likely Uno clone (CH340)",
}


@dataclasses.dataclass(frozen=True)
class PortInfo:
    """One serial port: its device name, USB ids (None for a port without USB) and, for the
    ids of :data:`UNO_USB_IDS`, what board it likely is (``board``; None otherwise)."""

    device: str
    description: str
    hwid: str
    vid: int | None
    pid: int | None
    serial_number: str | None
    manufacturer: str | None
    board: str | None

    @property
    def usb_id(self) -> str | None:
        """``VVVV:PPPP`` in upper-case hex, or None."""
        if self.vid is None or self.pid is None:
            return None
        return f"{self.vid:04X}:{self.pid:04X}"

    @property
    def is_uno(self) -> bool:
        """The port has one of the Uno's (or a clone's) USB ids."""
        return self.board is not None

    def as_dict(self) -> dict:
        return {"device": self.device, "description": self.description, "hwid": self.hwid,
                "usb_id": self.usb_id, "serial_number": self.serial_number, "manufacturer": self.manufacturer,
                "board": self.board, "uno": self.is_uno}


def board_for(vid: int | None, pid: int | None) -> str | None:
    """What a port with USB ids ``vid``:``pid`` is, from :data:`UNO_USB_IDS`, or None."""
    if vid is None or pid is None:
        return None
    return UNO_USB_IDS.get((int(vid), int(pid)))


def list_ports() -> list[PortInfo]:
    """The host's serial ports, sorted by device name, each with its board mark."""
    from serial.tools import list_ports as lp

    out = []
    for p in lp.comports():
        vid, pid = getattr(p, "vid", None), getattr(p, "pid", None)
        out.append(PortInfo(device=str(p.device), description=str(p.description or ""), hwid=str(p.hwid or ""),
                            vid=vid, pid=pid, serial_number=getattr(p, "serial_number", None),
                            manufacturer=getattr(p, "manufacturer", None), board=board_for(vid, pid)))
    return sorted(out, key=lambda p: p.device)
