"""The twin's request handlers, one per command (firmware: featherstar/commands.cpp and the rest).

Each handler takes the board, the request's seq and its unpacked fields; it returns the OK reply
body, or None when the reply comes later (TARE), or raises Reject (an error reply with a detail).
"""

from __future__ import annotations

import struct
from typing import TYPE_CHECKING, Callable

from featherstar.device import limits as L
from featherstar.device import protocol as P
from featherstar.device.twin.eeprom import store_eeprom
from featherstar.device.twin.pinlog import SOLENOID_PINS
from featherstar.device.twin.settings import BoardServo, BoardStroke

if TYPE_CHECKING:
    from featherstar.device.twin.board import TwinBoard


#: The firmware release whose behaviour the twin mirrors (HELLO's fw_major, fw_minor, fw_patch).
FIRMWARE_VERSION = (L.FW_MAJOR, L.FW_MINOR, L.FW_PATCH)


class Reject(Exception):
    """An error reply: ``status`` and its detail byte (for RANGE the index of the field)."""

    def __init__(self, status: P.Status, detail: int = 0):
        self.status, self.detail = status, detail


def _range(cond: bool, field: int) -> None:
    if not cond:
        raise Reject(P.Status.RANGE, field)


def hello(b: TwinBoard, seq, major, minor):
    if major != L.PROTO_MAJOR:
        b.session = False
        raise Reject(P.Status.VERSION, L.PROTO_MAJOR)
    b.session = True
    return struct.pack(P.REPLY[P.Cmd.HELLO], L.PROTO_MAJOR, L.PROTO_MINOR, *FIRMWARE_VERSION,
                       P.FEATURE_RIG if b.rig else 0, L.N_LAYERS, L.N_SLOTS, L.SERVO_FRAME_US,
                       L.PULSE_HARD_MAX_MS)


def heartbeat(b: TwinBoard, seq):
    return struct.pack("<I", int(b.now * 1000) & 0xFFFFFFFF)


def status(b: TwinBoard, seq):
    t = b.stroke_time_ms(b.frames) if b.running_mask else 0
    layers = []
    for i in range(L.N_LAYERS):
        s = b.strokes[i]
        on = bool(b.running_mask & (1 << i)) and s.period_ms > 0
        a = s.angle_deg(t) if on else 0.0
        layers += [(t // s.period_ms) & 0xFFFF if on else 0, t % s.period_ms if on else 0,
                   int(round(a * 100)), (b.current_ticks[i] + 1) // L.TICKS_PER_US]
    return struct.pack(P.REPLY[P.Cmd.STATUS], b.flags(), b.running_mask, b.detached, t, *layers,
                       b.wire.bad_frames, b.wire.last_error, b.watchdog_trips)


def set_stroke(b: TwinBoard, seq, layer, rise, fall, hold, amp, shape, offset, direction):
    _range(1 <= layer <= L.N_LAYERS, 0)
    s = BoardStroke(rise, fall, hold, amp, shape, offset, direction, True)
    _range(rise >= L.RISE_MIN_MS, 1)
    _range(fall >= L.FALL_MIN_MS, 2)
    _range(s.period_ms <= L.PERIOD_MAX_MS, 3)
    _range(amp <= L.AMPLITUDE_MAX_CDEG, 4)
    _range(shape <= 1, 5)
    _range(-L.OFFSET_MAX_CDEG <= offset <= L.OFFSET_MAX_CDEG, 6)
    _range(direction in (1, -1), 7)
    _range(b.servos[layer - 1].in_range(s), 4)
    if b.running_mask & (1 << (layer - 1)):
        raise Reject(P.Status.BUSY)
    b.strokes[layer - 1] = s
    if b.rig and layer == 1:  # the load cell feels layer 1's feather
        b.prepare_thrust(s)
    return b""


def set_servo(b: TwinBoard, seq, layer, min_us, max_us, center_us, trim_us, scale):
    _range(1 <= layer <= L.N_LAYERS, 0)
    _range(L.SERVO_LIMIT_MIN_US <= min_us < max_us, 1)
    _range(max_us <= L.SERVO_LIMIT_MAX_US, 2)
    _range(-L.SERVO_LIMIT_TRIM_US <= trim_us <= L.SERVO_LIMIT_TRIM_US, 4)
    _range(min_us <= center_us + trim_us <= max_us, 3)
    _range(L.SERVO_SCALE_MIN_CUS_PER_DEG <= scale <= L.SERVO_SCALE_MAX_CUS_PER_DEG, 5)
    if b.running_mask & (1 << (layer - 1)):
        raise Reject(P.Status.BUSY)
    v = BoardServo(min_us, max_us, center_us, trim_us, scale)
    if b.strokes[layer - 1].valid and not v.in_range(b.strokes[layer - 1]):
        raise Reject(P.Status.RANGE, 5)
    b.servos[layer - 1] = v
    b.next_ticks[layer - 1] = v.neutral_ticks()
    return b""


def start(b: TwinBoard, seq, mask):
    _range(1 <= mask < (1 << L.N_LAYERS), 0)
    if b.estop:
        raise Reject(P.Status.ESTOP)
    if b.running_mask & mask:
        raise Reject(P.Status.BUSY)
    for i in range(L.N_LAYERS):
        if mask & (1 << i) and not b.strokes[i].valid:
            raise Reject(P.Status.STATE, i + 1)
    b.watchdog_tripped = False
    if b.running_mask:  # join the running stroke at its stroke time, from the next frame
        b.running_mask |= mask
        b.update_pulses(b.frames + 1)
        return b""
    b.start_frame = b.frames + 1
    b.running_mask = mask
    b.update_pulses(b.start_frame)
    b.wd_armed = True
    return b""


def stop(b: TwinBoard, seq):
    b.stop_all()
    return b""


def stop_layers(b: TwinBoard, seq, mask):
    _range(1 <= mask < (1 << L.N_LAYERS), 0)
    b.stop_layers(mask)
    return b""


def clear(b: TwinBoard, seq, magic):
    _range(magic == L.CLEAR_MAGIC, 0)
    b.estop = False
    store_eeprom(b.eeprom, b.detached, b.estop)
    return b""


def arm(b: TwinBoard, seq, layer, slot):
    _range(1 <= layer <= L.N_LAYERS, 0)
    _range(1 <= slot <= L.N_SLOTS, 1)
    index = P.solenoid_index(layer, slot)
    b.armed_index = -1
    if b.estop:
        raise Reject(P.Status.ESTOP)
    if b.detached & (1 << index):
        raise Reject(P.Status.STATE)
    if b.sol_index >= 0:
        raise Reject(P.Status.BUSY)
    token = ((b.token_counter * L.TOKEN_MUL + L.TOKEN_ADD) & 0xFFFF) ^ (int(b.now * 1e6) & 0xFFFF)
    b.token_counter = token or 1
    b.armed_index, b.armed_token, b.armed_at = index, b.token_counter, b.now
    return struct.pack(P.REPLY[P.Cmd.ARM], b.armed_token, b.arm_window_ms)


def fire(b: TwinBoard, seq, layer, slot, token, ms):
    _range(1 <= layer <= L.N_LAYERS, 0)
    _range(1 <= slot <= L.N_SLOTS, 1)
    index = P.solenoid_index(layer, slot)
    was_armed = (b.armed_index == index and token == b.armed_token
                 and (b.now - b.armed_at) * 1000 <= b.arm_window_ms)
    b.armed_index = -1
    if b.estop:
        raise Reject(P.Status.ESTOP)
    if not was_armed:
        raise Reject(P.Status.NOT_ARMED)
    ms = ms or b.pulse_default_ms
    _range(ms <= b.pulse_max_ms, 3)
    if b.detached & (1 << index):
        raise Reject(P.Status.STATE)
    if b.sol_index >= 0 or b.now < b.cool_end:
        raise Reject(P.Status.BUSY)
    b.sol_index, b.sol_end, b.cooldown_next = index, b.now + ms / 1000, b.cooldown_ms / 1000
    b.detached |= 1 << index
    store_eeprom(b.eeprom, b.detached, b.estop)
    b.pins.set(SOLENOID_PINS[index], 1, b.now)
    return struct.pack(P.REPLY[P.Cmd.FIRE], ms)


def set_safety(b: TwinBoard, seq, default, mx, cool, window, wd):
    _range(1 <= default <= mx, 0)
    _range(mx <= L.PULSE_HARD_MAX_MS, 1)
    _range(cool <= L.COOLDOWN_MAX_MS, 2)
    _range(L.ARM_WINDOW_MIN_MS <= window <= L.ARM_WINDOW_MAX_MS, 3)
    _range(L.WATCHDOG_MIN_MS <= wd <= L.WATCHDOG_MAX_MS, 4)
    if b.sol_index >= 0:
        raise Reject(P.Status.BUSY)
    b.pulse_default_ms, b.pulse_max_ms, b.cooldown_ms = default, mx, cool
    b.arm_window_ms, b.watchdog_ms = window, wd
    return b""


def refit(b: TwinBoard, seq, mask, magic):
    _range(0 < mask < (1 << (L.N_LAYERS * L.N_SLOTS)), 0)
    _range(magic == L.REFIT_MAGIC, 1)
    if b.sol_index >= 0:
        raise Reject(P.Status.BUSY)
    b.armed_index = -1
    b.detached &= ~mask
    store_eeprom(b.eeprom, b.detached, b.estop)
    return struct.pack(P.REPLY[P.Cmd.REFIT], b.detached)


def telemetry(b: TwinBoard, seq, on):
    _range(on <= 1, 0)
    if not b.rig:
        raise Reject(P.Status.UNSUPPORTED)
    b.telemetry = bool(on)
    return b""


def tare(b: TwinBoard, seq, n):
    _range(1 <= n <= L.TARE_MAX_SAMPLES, 0)
    if not b.rig:
        raise Reject(P.Status.UNSUPPORTED)
    if b.tare.left:
        raise Reject(P.Status.BUSY)
    b.tare.start(n, seq)
    b.wire.last_reply = b""
    return None  # the reply comes when the samples are in


HANDLERS: dict[P.Cmd, Callable[..., bytes | None]] = {
    P.Cmd.HELLO: hello, P.Cmd.HEARTBEAT: heartbeat, P.Cmd.STATUS: status, P.Cmd.SET_STROKE: set_stroke,
    P.Cmd.SET_SERVO: set_servo, P.Cmd.START: start, P.Cmd.STOP: stop, P.Cmd.ARM: arm, P.Cmd.FIRE: fire,
    P.Cmd.SET_SAFETY: set_safety, P.Cmd.REFIT: refit, P.Cmd.TELEMETRY: telemetry, P.Cmd.TARE: tare,
    P.Cmd.STOP_LAYERS: stop_layers, P.Cmd.CLEAR: clear,
}
