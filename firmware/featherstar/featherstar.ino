// featherstar firmware: servo strokes, feather detachment and (rig build) load-cell sampling
// for the feather-star robot, commanded by a PC over USB serial. Protocol: ../PROTOCOL.md.
// Pin map and defaults: config.h. Build: Arduino IDE / arduino-cli (board "Arduino Uno"), or
// `make -C firmware` with Debian's avr-g++.
#include <Arduino.h>
#include <avr/eeprom.h>
#include <avr/wdt.h>

#include <util/atomic.h>

#include "config.h"
#include "fs_codec.h"
#include "fs_protocol.h"
#include "hw.h"
#include "hx711.h"
#include "stroke.h"

static fs_rx_t rx;
static uint8_t tx_wire[FS_MAX_WIRE];

// ---- Board state ------------------------------------------------------------------------
static bool session;             // a HELLO with our major version was received
static uint8_t last_seq;         // seq of the last executed request (0 none)
static uint8_t last_cmd;
static uint8_t last_reply[FS_MAX_DATA];
static uint8_t last_reply_len;   // 0 while pending (deferred TARE reply)

static StrokeParams stroke[FS_N_LAYERS];
static ServoParams servo[FS_N_LAYERS];
static uint8_t running_mask;
static uint32_t start_frame;     // frame index at stroke time 0
static bool watchdog_tripped;    // latched until the next START
static uint8_t watchdog_trips;
static uint16_t bad_frames;
static uint8_t last_error;

static uint16_t detached;        // bit i: solenoid index i fired (feather gone)

// The detached set survives resets (a real Uno resets whenever the port is opened): EEPROM
// bytes 0..4 hold a marker, the mask and its complement.
#define EE_MARKER 0xD7
static void detached_load(void) {
  uint8_t marker = eeprom_read_byte((const uint8_t *)0);
  uint16_t mask = eeprom_read_word((const uint16_t *)1);
  uint16_t inv = eeprom_read_word((const uint16_t *)3);
  detached = (marker == EE_MARKER && (uint16_t)~inv == mask) ? mask : 0;
}
static void detached_store(void) {
  eeprom_update_byte((uint8_t *)0, EE_MARKER);
  eeprom_update_word((uint16_t *)1, detached);
  eeprom_update_word((uint16_t *)3, (uint16_t)~detached);
}
static int8_t armed_index = -1;
static uint16_t armed_token;
static uint32_t armed_at_ms;
static uint16_t token_counter = FS_TOKEN_SEED;

static uint16_t pulse_default_ms = FS_PULSE_DEFAULT_MS;
static uint16_t pulse_max_ms = FS_PULSE_HARD_MAX_MS;
static uint16_t cooldown_ms = FS_COOLDOWN_MS;
static uint16_t arm_window_ms = FS_ARM_WINDOW_MS;
static uint16_t watchdog_ms = FS_WATCHDOG_MS;

#if FEATHERSTAR_RIG
static bool telemetry;
static int32_t tare_offset;
static uint8_t tare_left, tare_n, tare_seq;
static int32_t tare_sum;
static uint16_t sample_no;
#endif

// ---- Little-endian helpers --------------------------------------------------------------
static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | ((uint16_t)p[1] << 8)); }
static void put_u16(uint8_t *p, uint16_t v) { p[0] = v & 0xFF; p[1] = v >> 8; }
static void put_u32(uint8_t *p, uint32_t v) {
  for (uint8_t i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}

static void send(const uint8_t *data, uint8_t n) {
  size_t k = fs_encode(data, n, tx_wire);
  if (k) Serial.write(tx_wire, k);
}

// Reply [seq][cmd|0x80][status][body] and cache it for duplicate requests: only the reply to
// the last request is cached (a deferred TARE reply after other requests is just sent).
static void reply(uint8_t seq, uint8_t cmd, uint8_t status, const uint8_t *body, uint8_t n) {
  uint8_t f[FS_MAX_DATA];
  bool cache = seq == last_seq && cmd == last_cmd;
  uint8_t *r = cache ? last_reply : f;
  r[0] = seq;
  r[1] = cmd | FS_REPLY_BIT;
  r[2] = status;
  for (uint8_t i = 0; i < n; i++) r[3 + i] = body[i];
  if (cache) last_reply_len = 3 + n;
  if (status != FS_OK) last_error = status;
  send(r, 3 + n);
}

static void reply_error(uint8_t seq, uint8_t cmd, uint8_t status, uint8_t detail) {
  reply(seq, cmd, status, &detail, 1);
}

static void send_unsolicited(uint8_t type, uint8_t status, const uint8_t *body, uint8_t n) {
  uint8_t f[FS_MAX_DATA];
  f[0] = 0;
  f[1] = type;
  f[2] = status;
  for (uint8_t i = 0; i < n; i++) f[3 + i] = body[i];
  send(f, 3 + n);
}

static void send_event(uint8_t code, uint8_t arg) {
  uint8_t b[2] = {code, arg};
  send_unsolicited(FS_MSG_EVENT, FS_OK, b, 2);
}

// ---- Stroke running -----------------------------------------------------------------------
// Frame counts are compared by their difference, so that the wrap of the 32-bit counter (after
// 2.7 years) cannot make a frame look earlier than the start. The stroke time itself wraps after
// 2^32 ms (49.7 days of one uninterrupted run), which no session reaches.
static bool before_start(uint32_t frame) { return (int32_t)(frame - start_frame) < 0; }

static uint32_t stroke_time_ms(uint32_t frame) {
  if (before_start(frame)) return 0;
  return (frame - start_frame) * (FS_SERVO_FRAME_US / 1000U);
}

static void set_layer_neutral(uint8_t i) {
  uint16_t n = servo_neutral_ticks(servo[i]);
  hw_set_neutral_ticks(i, n);
  servo_set_ticks(i, n);
}

static void stop_all(void) {
  running_mask = 0;
  hw_watchdog_arm(false, watchdog_ms);
  for (uint8_t i = 0; i < FS_N_LAYERS; i++) set_layer_neutral(i);
}

// Set the pulses of frame `frame` (the one that starts next).
static void update_pulses(uint32_t frame) {
  uint32_t t = stroke_time_ms(frame);
  for (uint8_t i = 0; i < FS_N_LAYERS; i++) {
    if (!(running_mask & (1 << i))) continue;
    float a = stroke_angle_deg(stroke[i], t);
    servo_set_ticks(i, servo_ticks_for(servo[i], stroke[i], a));
  }
}

static void disarm(void) { armed_index = -1; }

// ---- Commands ---------------------------------------------------------------------------
#define NEED_LEN(n)                                  \
  do {                                               \
    if (len != (n)) {                                \
      reply_error(seq, cmd, FS_ERR_LENGTH, (n));     \
      return;                                        \
    }                                                \
  } while (0)
#define RANGE(cond, field)                           \
  do {                                               \
    if (!(cond)) {                                   \
      reply_error(seq, cmd, FS_ERR_RANGE, (field));  \
      return;                                        \
    }                                                \
  } while (0)

static bool pulses_in_range(const ServoParams &v, const StrokeParams &s) {
  float lo = servo_us_unclamped(v, s, 0.0f);
  float hi = servo_us_unclamped(v, s, s.amplitude_cdeg * 0.01f);
  if (lo > hi) { float t = lo; lo = hi; hi = t; }
  return lo >= v.min_us - 0.01f && hi <= v.max_us + 0.01f;
}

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
#if FEATHERSTAR_RIG
  if (telemetry) flags |= FS_FLAG_TELEMETRY;
  if (tare_left) flags |= FS_FLAG_TARE_BUSY;
#endif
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
  if (running_mask) {
    reply_error(seq, cmd, FS_ERR_BUSY, 0);
    return;
  }
  for (uint8_t i = 0; i < FS_N_LAYERS; i++) {
    if ((mask & (1 << i)) && !stroke[i].valid) {
      reply_error(seq, cmd, FS_ERR_STATE, i + 1);
      return;
    }
  }
  // Stroke time 0 is the frame that starts next; its pulses are set now. The frame counter is
  // read and the pulses stored with interrupts off: a frame that began in between would
  // otherwise latch the old pulses and put this start a frame late (seen as a neutral first
  // frame on a layer with an offset). The angles at stroke time 0 need no frame number, so the
  // slow float work stays outside the atomic block.
  uint16_t ticks[FS_N_LAYERS];
  for (uint8_t i = 0; i < FS_N_LAYERS; i++) {
    ticks[i] = (mask & (1 << i)) ? servo_ticks_for(servo[i], stroke[i], stroke_angle_deg(stroke[i], 0))
                                 : servo_get_ticks(i);
  }
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    start_frame = servo_frames() + 1;
    for (uint8_t i = 0; i < FS_N_LAYERS; i++) servo_set_ticks(i, ticks[i]);
  }
  running_mask = mask;
  watchdog_tripped = false;
  hw_watchdog_arm(true, watchdog_ms);
  reply(seq, cmd, FS_OK, 0, 0);
}

static void cmd_arm(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(2);
  RANGE(b[0] >= 1 && b[0] <= FS_N_LAYERS, 0);
  RANGE(b[1] >= 1 && b[1] <= FS_N_SLOTS, 1);
  uint8_t index = (b[0] - 1) * FS_N_SLOTS + (b[1] - 1);
  disarm();
  if (detached & (1U << index)) {
    reply_error(seq, cmd, FS_ERR_STATE, 0);
    return;
  }
  if (solenoid_active()) {
    reply_error(seq, cmd, FS_ERR_BUSY, 0);
    return;
  }
  token_counter = (uint16_t)(token_counter * FS_TOKEN_MUL + FS_TOKEN_ADD) ^ (uint16_t)micros();
  if (token_counter == 0) token_counter = 1;
  armed_index = (int8_t)index;
  armed_token = token_counter;
  armed_at_ms = tick_ms();
  uint8_t r[4];
  put_u16(r, armed_token);
  put_u16(r + 2, arm_window_ms);
  reply(seq, cmd, FS_OK, r, 4);
}

static void cmd_fire(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(6);
  RANGE(b[0] >= 1 && b[0] <= FS_N_LAYERS, 0);
  RANGE(b[1] >= 1 && b[1] <= FS_N_SLOTS, 1);
  uint8_t index = (b[0] - 1) * FS_N_SLOTS + (b[1] - 1);
  uint16_t token = get_u16(b + 2);
  uint16_t ms = get_u16(b + 4);
  bool was_armed = armed_index == (int8_t)index && token == armed_token &&
                   (tick_ms() - armed_at_ms) <= arm_window_ms;
  disarm();  // one arm allows one attempt
  if (!was_armed) {
    reply_error(seq, cmd, FS_ERR_NOT_ARMED, 0);
    return;
  }
  if (ms == 0) ms = pulse_default_ms;
  RANGE(ms <= pulse_max_ms, 3);
  if (detached & (1U << index)) {
    reply_error(seq, cmd, FS_ERR_STATE, 0);
    return;
  }
  if (solenoid_active() || solenoid_cooling()) {
    reply_error(seq, cmd, FS_ERR_BUSY, 0);
    return;
  }
  // Record the detachment first (EEPROM, a few ms), then energise: a brown-out during the
  // pulse cannot leave the board believing the feather is still there.
  detached |= (1U << index);
  detached_store();
  if (!solenoid_fire(index, ms, cooldown_ms)) {
    reply_error(seq, cmd, FS_ERR_BUSY, 0);
    return;
  }
  uint8_t r[2];
  put_u16(r, ms);
  reply(seq, cmd, FS_OK, r, 2);
}

static void cmd_set_safety(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(10);
  uint16_t def = get_u16(b), mx = get_u16(b + 2), cool = get_u16(b + 4);
  uint16_t window = get_u16(b + 6), wd = get_u16(b + 8);
  RANGE(def >= 1 && def <= mx, 0);
  RANGE(mx <= FS_PULSE_HARD_MAX_MS, 1);
  RANGE(cool <= FS_COOLDOWN_MAX_MS, 2);
  RANGE(window >= FS_ARM_WINDOW_MIN_MS && window <= FS_ARM_WINDOW_MAX_MS, 3);
  RANGE(wd >= FS_WATCHDOG_MIN_MS && wd <= FS_WATCHDOG_MAX_MS, 4);
  if (solenoid_active()) {
    reply_error(seq, cmd, FS_ERR_BUSY, 0);
    return;
  }
  pulse_default_ms = def;
  pulse_max_ms = mx;
  cooldown_ms = cool;
  arm_window_ms = window;
  watchdog_ms = wd;
  if (running_mask) hw_watchdog_arm(true, watchdog_ms);
  reply(seq, cmd, FS_OK, 0, 0);
}

// The operator has put feathers back: clear their detached bits (needs the magic number).
static void cmd_refit(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(4);
  uint16_t mask = get_u16(b), magic = get_u16(b + 2);
  RANGE(mask != 0 && mask < (1U << FS_N_SOLENOIDS), 0);
  RANGE(magic == FS_REFIT_MAGIC, 1);
  if (solenoid_active()) {
    reply_error(seq, cmd, FS_ERR_BUSY, 0);
    return;
  }
  disarm();
  detached &= (uint16_t)~mask;
  detached_store();
  uint8_t r[2];
  put_u16(r, detached);
  reply(seq, cmd, FS_OK, r, 2);
}

static void cmd_telemetry(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(1);
  RANGE(b[0] <= 1, 0);
#if FEATHERSTAR_RIG
  telemetry = b[0];
  reply(seq, cmd, FS_OK, 0, 0);
#else
  reply_error(seq, cmd, FS_ERR_UNSUPPORTED, 0);
#endif
}

static void cmd_tare(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(1);
  RANGE(b[0] >= 1 && b[0] <= FS_TARE_MAX_SAMPLES, 0);
#if FEATHERSTAR_RIG
  if (tare_left) {
    reply_error(seq, cmd, FS_ERR_BUSY, 0);
    return;
  }
  tare_n = tare_left = b[0];
  tare_sum = 0;
  tare_seq = seq;
  last_reply_len = 0;  // the reply comes when the samples are in
#else
  reply_error(seq, cmd, FS_ERR_UNSUPPORTED, 0);
#endif
}

static void dispatch(const uint8_t *d, uint8_t n) {
  uint8_t seq = d[0], cmd = d[1];
  const uint8_t *b = d + 2;
  uint8_t len = n - 2;
  hw_feed_watchdog();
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
                 cmd == FS_CMD_TELEMETRY || cmd == FS_CMD_TARE;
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
    case FS_CMD_ARM: cmd_arm(seq, cmd, b, len); break;
    case FS_CMD_FIRE: cmd_fire(seq, cmd, b, len); break;
    case FS_CMD_SET_SAFETY: cmd_set_safety(seq, cmd, b, len); break;
    case FS_CMD_REFIT: cmd_refit(seq, cmd, b, len); break;
    case FS_CMD_TELEMETRY: cmd_telemetry(seq, cmd, b, len); break;
    case FS_CMD_TARE: cmd_tare(seq, cmd, b, len); break;
    default: reply_error(seq, cmd, FS_ERR_UNKNOWN_COMMAND, 0); break;
  }
}

#if FEATHERSTAR_RIG
static void poll_hx711(void) {
  if (!hx711_ready()) return;
  uint32_t t_us = micros();
  int32_t raw = hx711_read();
  sample_no++;
  if (tare_left) {
    tare_sum += raw;
    if (--tare_left == 0) {
      tare_offset = tare_sum / (int32_t)tare_n;
      uint8_t r[4];
      put_u32(r, (uint32_t)tare_offset);
      reply(tare_seq, FS_CMD_TARE, FS_OK, r, 4);
    }
  }
  if (!telemetry) return;
  uint8_t s[15];
  put_u16(s, sample_no);
  put_u32(s + 2, t_us);
  put_u32(s + 6, (uint32_t)(raw - tare_offset));
  uint16_t cycle = 0, phase = 0;
  if (running_mask & 1) {
    // Stroke time of this sample to the millisecond (the frame count plus the time into it).
    uint32_t frame;
    uint16_t ticks;
    servo_clock(&frame, &ticks);
    uint32_t t = before_start(frame) ? 0 : stroke_time_ms(frame) + ticks / (1000U * FS_TICKS_PER_US);
    uint32_t period = stroke_period_ms(stroke[0]);
    cycle = (uint16_t)(t / period);
    phase = (uint16_t)(t % period);
  }
  put_u16(s + 10, cycle);
  put_u16(s + 12, phase);
  s[14] = running_mask ? 1 : 0;
  send_unsolicited(FS_MSG_SAMPLE, FS_OK, s, sizeof s);
}
#endif

// Reset flags, read before anything else runs: after a watchdog reset the watchdog stays on
// (at 16 ms without a bootloader to turn it off), so it is switched off in .init3, before the C
// runtime and Arduino's init(), as avr-libc's <avr/wdt.h> recommends.
static uint8_t reset_flags __attribute__((section(".noinit")));
void fs_early_init(void) __attribute__((naked, used, section(".init3")));
void fs_early_init(void) {
  reset_flags = MCUSR;
  MCUSR = 0;
  wdt_disable();
}

void setup() {
  for (uint8_t i = 0; i < FS_N_LAYERS; i++) {
    servo[i].min_us = FS_SERVO_MIN_US;
    servo[i].max_us = FS_SERVO_MAX_US;
    servo[i].center_us = FS_SERVO_CENTER_US;
    servo[i].trim_us = FS_SERVO_TRIM_US;
    servo[i].scale_cus_per_deg = FS_SERVO_SCALE_CUS_PER_DEG;
    stroke[i].valid = 0;
  }
  hw_init();  // solenoids low first thing
  detached_load();
  pinMode(FS_PIN_LED, OUTPUT);
#if FEATHERSTAR_RIG
  hx711_init();
#endif
  fs_rx_init(&rx);
  Serial.begin(FS_BAUD);
  // A hung main loop resets the board within 250 ms (every pin is then an input and the gate
  // pull-downs switch the MOSFETs off). The loop's longest legitimate pause is an EEPROM update
  // during FIRE (4 bytes x 3.4 ms); a solenoid pulse is ended by the Timer2 interrupt, not the loop.
  wdt_enable(WDTO_250MS);
  send_event(FS_EVENT_BOOT, reset_flags);
}

void loop() {
  wdt_reset();
  // At most one receive buffer's worth of bytes per pass, so that a host flooding the link cannot
  // keep the loop from its servo, watchdog and solenoid work (or trip the hardware watchdog).
  for (uint8_t k = 0; k < SERIAL_RX_BUFFER_SIZE && Serial.available(); k++) {
    int r = fs_rx_feed(&rx, (uint8_t)Serial.read());
    if (r > 0) {
      dispatch(fs_rx_data(&rx), (uint8_t)r);
    } else if (r < 0) {
      bad_frames++;
      last_error = (r == FS_RX_ERR_CRC) ? FS_ERR_CRC : FS_ERR_FRAMING;
      send_unsolicited(FS_MSG_ERROR, last_error, 0, 0);
    }
  }
  if (hw_take_watchdog_trip()) {
    stop_all();
    disarm();
    watchdog_tripped = true;
    watchdog_trips++;
    send_event(FS_EVENT_WATCHDOG, 0);
  }
  if (servo_frame_started()) {
    // Frame k has just begun with the pulses set during frame k - 1; set those of frame k + 1.
    if (running_mask) update_pulses(servo_frames() + 1);
    digitalWrite(FS_PIN_LED, armed_index >= 0 || (running_mask && (servo_frames() / 25) % 2));
  }
  if (armed_index >= 0 && (tick_ms() - armed_at_ms) > arm_window_ms) disarm();
  int8_t done = solenoid_take_done();
  if (done >= 0) send_event(FS_EVENT_PULSE_DONE, (uint8_t)done);
#if FEATHERSTAR_RIG
  poll_hx711();
#endif
}
