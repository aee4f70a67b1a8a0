// Request dispatch and the stroke and board commands; see commands.h.
#include <Arduino.h>

#include "commands.h"
#include "config.h"
#include "detach.h"
#include "estop.h"
#include "fs_bytes.h"
#include "fs_command.h"
#include "hw.h"
#include "rig.h"
#include "runner.h"

static void cmd_hello(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(2);
  if (b[0] != FS_PROTO_MAJOR) {
    session = false;
    reply_error(seq, cmd, FS_ERR_VERSION, FS_PROTO_MAJOR);
    return;
  }
  session = true;
  uint8_t r[12] = {FS_PROTO_MAJOR, FS_PROTO_MINOR, FS_FW_MAJOR, FS_FW_MINOR, FS_FW_PATCH,
                   FEATHERSTAR_RIG ? FS_FEATURE_RIG : 0, FS_N_LAYERS, FS_N_SLOTS, 0, 0, 0, 0};
  put_u16(r + 8, FS_SERVO_FRAME_US);
  put_u16(r + 10, FS_PULSE_HARD_MAX_MS);
  reply(seq, cmd, FS_OK, r, sizeof r);
}

static void cmd_status(uint8_t seq, uint8_t cmd, uint8_t len) {
  NEED_LEN(0);
  uint8_t r[28];
  uint8_t flags = 0;
  if (running_mask) flags |= FS_FLAG_RUNNING;
  if (armed_index >= 0) flags |= FS_FLAG_ARMED;
  if (solenoid_active()) flags |= FS_FLAG_SOLENOID_ON;
  if (solenoid_cooling()) flags |= FS_FLAG_COOLING;
  if (watchdog_tripped) flags |= FS_FLAG_WATCHDOG_TRIPPED;
  if (estop_latched) flags |= FS_FLAG_ESTOP;
  flags |= rig_flags();
  r[0] = flags;
  r[1] = running_mask;
  put_u16(r + 2, detached);
  uint32_t frame = servo_frames();
  uint32_t t = running_mask ? stroke_time_ms(frame) : 0;
  put_u32(r + 4, t);
  for (uint8_t i = 0; i < FS_N_LAYERS; i++) {
    uint8_t *p = r + 8 + 8 * i;
    uint32_t period = stroke_period_ms(stroke[i]);
    bool on = (running_mask & (1 << i)) && period;
    put_u16(p, on ? (uint16_t)(t / period) : 0);
    put_u16(p + 2, on ? (uint16_t)(t % period) : 0);
    float a = on ? stroke_angle_deg(stroke[i], t) : 0.0f;
    put_u16(p + 4, (uint16_t)(int16_t)lroundf(a * 100.0f));
    put_u16(p + 6, (uint16_t)((servo_current_ticks(i) + 1) / FS_TICKS_PER_US));
  }
  put_u16(r + 24, bad_frames);
  r[26] = last_error;
  r[27] = watchdog_trips;
  reply(seq, cmd, FS_OK, r, sizeof r);
}

static void cmd_set_stroke(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(13);
  uint8_t layer = b[0];
  RANGE(layer >= 1 && layer <= FS_N_LAYERS, 0);
  StrokeParams s;
  s.rise_ms = get_u16(b + 1);
  s.fall_ms = get_u16(b + 3);
  s.hold_ms = get_u16(b + 5);
  s.amplitude_cdeg = get_u16(b + 7);
  s.shape = b[9];
  s.offset_cdeg = (int16_t)get_u16(b + 10);
  s.direction = (int8_t)b[12];
  s.valid = 1;
  RANGE(s.rise_ms >= FS_RISE_MIN_MS, 1);
  RANGE(s.fall_ms >= FS_FALL_MIN_MS, 2);
  RANGE(stroke_period_ms(s) <= FS_PERIOD_MAX_MS, 3);
  RANGE(s.amplitude_cdeg <= FS_AMPLITUDE_MAX_CDEG, 4);
  RANGE(s.shape <= 1, 5);
  RANGE(s.offset_cdeg >= -FS_OFFSET_MAX_CDEG && s.offset_cdeg <= FS_OFFSET_MAX_CDEG, 6);
  RANGE(s.direction == 1 || s.direction == -1, 7);
  RANGE(pulses_in_range(servo[layer - 1], s), 4);
  if (running_mask & (1 << (layer - 1))) {
    reply_error(seq, cmd, FS_ERR_BUSY, 0);
    return;
  }
  stroke[layer - 1] = s;
  reply(seq, cmd, FS_OK, 0, 0);
}

static void cmd_set_servo(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(11);
  uint8_t layer = b[0];
  RANGE(layer >= 1 && layer <= FS_N_LAYERS, 0);
  ServoParams v;
  v.min_us = get_u16(b + 1);
  v.max_us = get_u16(b + 3);
  v.center_us = get_u16(b + 5);
  v.trim_us = (int16_t)get_u16(b + 7);
  v.scale_cus_per_deg = get_u16(b + 9);
  RANGE(v.min_us >= FS_SERVO_LIMIT_MIN_US && v.min_us < v.max_us, 1);
  RANGE(v.max_us <= FS_SERVO_LIMIT_MAX_US, 2);
  RANGE(v.trim_us >= -FS_SERVO_LIMIT_TRIM_US && v.trim_us <= FS_SERVO_LIMIT_TRIM_US, 4);
  int16_t neutral = (int16_t)v.center_us + v.trim_us;
  RANGE(neutral >= (int16_t)v.min_us && neutral <= (int16_t)v.max_us, 3);
  RANGE(v.scale_cus_per_deg >= FS_SERVO_SCALE_MIN_CUS_PER_DEG && v.scale_cus_per_deg <= FS_SERVO_SCALE_MAX_CUS_PER_DEG, 5);
  if (running_mask & (1 << (layer - 1))) {
    reply_error(seq, cmd, FS_ERR_BUSY, 0);
    return;
  }
  if (stroke[layer - 1].valid && !pulses_in_range(v, stroke[layer - 1])) {
    reply_error(seq, cmd, FS_ERR_RANGE, 5);
    return;
  }
  servo[layer - 1] = v;
  set_layer_neutral(layer - 1);
  reply(seq, cmd, FS_OK, 0, 0);
}

static void cmd_start(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(1);
  uint8_t mask = b[0];
  RANGE(mask >= 1 && mask < (1 << FS_N_LAYERS), 0);
  if (estop_latched) {
    reply_error(seq, cmd, FS_ERR_ESTOP, 0);
    return;
  }
  if (running_mask & mask) {
    reply_error(seq, cmd, FS_ERR_BUSY, 0);
    return;
  }
  for (uint8_t i = 0; i < FS_N_LAYERS; i++) {
    if ((mask & (1 << i)) && !stroke[i].valid) {
      reply_error(seq, cmd, FS_ERR_STATE, i + 1);
      return;
    }
  }
  runner_start(mask);
  reply(seq, cmd, FS_OK, 0, 0);
}

static void cmd_stop_layers(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(1);
  uint8_t mask = b[0];
  RANGE(mask >= 1 && mask < (1 << FS_N_LAYERS), 0);
  stop_layers(mask);
  reply(seq, cmd, FS_OK, 0, 0);
}

void dispatch(const uint8_t *d, uint8_t n) {
  uint8_t seq = d[0], cmd = d[1];
  const uint8_t *b = d + 2;
  uint8_t len = n - 2;
  hw_feed_watchdog();
  if (cmd == FS_CMD_ESTOP) {
    // Acted on before anything else: not held back by the repeat cache or a missing session.
    last_seq = seq;
    last_cmd = cmd;
    cmd_estop(seq, cmd, len);
    return;
  }
  if (cmd != FS_CMD_HELLO && seq != 0 && seq == last_seq && cmd == last_cmd) {
    // A repeat (the host did not see our reply): resend it, do not execute twice.
    if (last_reply_len) send(last_reply, last_reply_len);
    return;
  }
  last_seq = seq;
  last_cmd = cmd;
  if (cmd != FS_CMD_HELLO && !session) {
    bool known = cmd == FS_CMD_HEARTBEAT || cmd == FS_CMD_STATUS || cmd == FS_CMD_SET_STROKE ||
                 cmd == FS_CMD_SET_SERVO || cmd == FS_CMD_START || cmd == FS_CMD_STOP ||
                 cmd == FS_CMD_ARM || cmd == FS_CMD_FIRE || cmd == FS_CMD_SET_SAFETY || cmd == FS_CMD_REFIT ||
                 cmd == FS_CMD_TELEMETRY || cmd == FS_CMD_TARE || cmd == FS_CMD_CLEAR ||
                 cmd == FS_CMD_STOP_LAYERS;
    reply_error(seq, cmd, known ? FS_ERR_NO_SESSION : FS_ERR_UNKNOWN_COMMAND, 0);
    return;
  }
  switch (cmd) {
    case FS_CMD_HELLO: cmd_hello(seq, cmd, b, len); break;
    case FS_CMD_HEARTBEAT: {
      NEED_LEN(0);
      uint8_t r[4];
      put_u32(r, tick_ms());
      reply(seq, cmd, FS_OK, r, 4);
      break;
    }
    case FS_CMD_STATUS: cmd_status(seq, cmd, len); break;
    case FS_CMD_SET_STROKE: cmd_set_stroke(seq, cmd, b, len); break;
    case FS_CMD_SET_SERVO: cmd_set_servo(seq, cmd, b, len); break;
    case FS_CMD_START: cmd_start(seq, cmd, b, len); break;
    case FS_CMD_STOP:
      NEED_LEN(0);
      stop_all();
      reply(seq, cmd, FS_OK, 0, 0);
      break;
    case FS_CMD_STOP_LAYERS: cmd_stop_layers(seq, cmd, b, len); break;
    case FS_CMD_CLEAR: cmd_clear(seq, cmd, b, len); break;
    case FS_CMD_ARM: cmd_arm(seq, cmd, b, len); break;
    case FS_CMD_FIRE: cmd_fire(seq, cmd, b, len); break;
    case FS_CMD_SET_SAFETY: cmd_set_safety(seq, cmd, b, len); break;
    case FS_CMD_REFIT: cmd_refit(seq, cmd, b, len); break;
    case FS_CMD_TELEMETRY: cmd_telemetry(seq, cmd, b, len); break;
    case FS_CMD_TARE: cmd_tare(seq, cmd, b, len); break;
    default: reply_error(seq, cmd, FS_ERR_UNKNOWN_COMMAND, 0); break;
  }
}
