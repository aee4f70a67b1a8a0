// Detachment and safety settings; see detach.h.
#include <Arduino.h>
#include <avr/eeprom.h>

#include "config.h"
#include "detach.h"
#include "estop.h"
#include "fs_bytes.h"
#include "fs_command.h"
#include "hw.h"
#include "runner.h"
#include "session.h"

uint16_t detached;
int8_t armed_index = -1;
static uint16_t armed_token;
static uint32_t armed_at_ms;
static uint16_t token_counter = FS_TOKEN_SEED;

static uint16_t pulse_default_ms = FS_PULSE_DEFAULT_MS;
static uint16_t pulse_max_ms = FS_PULSE_HARD_MAX_MS;
static uint16_t cooldown_ms = FS_COOLDOWN_MS;
static uint16_t arm_window_ms = FS_ARM_WINDOW_MS;
uint16_t watchdog_ms = FS_WATCHDOG_MS;

// The detached set survives resets (a real Uno resets whenever the port is opened): EEPROM
// bytes 0..4 hold a marker, the mask and its complement.
#define EE_MARKER 0xD7
void detach_init(void) {
  uint8_t marker = eeprom_read_byte((const uint8_t *)0);
  uint16_t mask = eeprom_read_word((const uint16_t *)1);
  uint16_t inv = eeprom_read_word((const uint16_t *)3);
  detached = (marker == EE_MARKER && (uint16_t)~inv == mask) ? mask : 0;
}
// Each EEPROM byte write takes 3.4 ms; the waits take the serial bytes in, so that an ESTOP
// meanwhile acts at once (session_pump).
static void ee_wait(void) {
  while (!eeprom_is_ready()) session_pump();
}
static void detached_store(void) {
  ee_wait();
  eeprom_update_byte((uint8_t *)0, EE_MARKER);
  for (uint8_t i = 0; i < 2; i++) {
    ee_wait();
    eeprom_update_byte((uint8_t *)(1 + i), (uint8_t)(detached >> (8 * i)));
  }
  for (uint8_t i = 0; i < 2; i++) {
    ee_wait();
    eeprom_update_byte((uint8_t *)(3 + i), (uint8_t)(~detached >> (8 * i)));
  }
}

void disarm(void) { armed_index = -1; }

void detach_expire(void) {
  if (armed_index >= 0 && (tick_ms() - armed_at_ms) > arm_window_ms) disarm();
}

void cmd_arm(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(2);
  RANGE(b[0] >= 1 && b[0] <= FS_N_LAYERS, 0);
  RANGE(b[1] >= 1 && b[1] <= FS_N_SLOTS, 1);
  uint8_t index = (b[0] - 1) * FS_N_SLOTS + (b[1] - 1);
  disarm();
  if (estop_latched) {
    reply_error(seq, cmd, FS_ERR_ESTOP, 0);
    return;
  }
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

void cmd_fire(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(6);
  RANGE(b[0] >= 1 && b[0] <= FS_N_LAYERS, 0);
  RANGE(b[1] >= 1 && b[1] <= FS_N_SLOTS, 1);
  uint8_t index = (b[0] - 1) * FS_N_SLOTS + (b[1] - 1);
  uint16_t token = get_u16(b + 2);
  uint16_t ms = get_u16(b + 4);
  bool was_armed = armed_index == (int8_t)index && token == armed_token &&
                   (tick_ms() - armed_at_ms) <= arm_window_ms;
  disarm();  // one arm allows one attempt
  if (estop_latched) {
    reply_error(seq, cmd, FS_ERR_ESTOP, 0);
    return;
  }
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
  if (estop_latched) {  // an ESTOP arrived during the EEPROM write: nothing is energised
    detached &= (uint16_t)~(1U << index);
    detached_store();
    reply_error(seq, cmd, FS_ERR_ESTOP, 0);
    return;
  }
  if (!solenoid_fire(index, ms, cooldown_ms)) {
    reply_error(seq, cmd, FS_ERR_BUSY, 0);
    return;
  }
  uint8_t r[2];
  put_u16(r, ms);
  reply(seq, cmd, FS_OK, r, 2);
}

void cmd_set_safety(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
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
void cmd_refit(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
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
