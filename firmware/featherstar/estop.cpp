// The emergency stop; see estop.h.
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

bool estop_latched;

// EEPROM byte 5 (after the detached set's bytes 0..4): EE_LATCHED while latched. A blank EEPROM
// (0xFF) reads as not latched.
#define EE_ESTOP ((uint8_t *)5)
#define EE_LATCHED 0xE5

void estop_init(void) { estop_latched = eeprom_read_byte(EE_ESTOP) == EE_LATCHED; }

void estop_now(void) {
  solenoids_all_off();  // first: the outputs go low within a few cycles of this call
  stop_all();
  disarm();
  estop_latched = true;
  eeprom_update_byte(EE_ESTOP, EE_LATCHED);  // 3.4 ms when it changes, after the cut
}

// Any ESTOP frame with a good checksum acts, whatever its body and with or without a session: a
// host in trouble must not be refused an emergency stop on a detail.
void cmd_estop(uint8_t seq, uint8_t cmd, uint8_t len) {
  (void)len;
  estop_now();
  reply(seq, cmd, FS_OK, 0, 0);
}

void cmd_clear(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(2);
  RANGE(get_u16(b) == FS_CLEAR_MAGIC, 0);
  if (session_estop_queued()) {  // this CLEAR was sent before an ESTOP already acted on
    reply_error(seq, cmd, FS_ERR_ESTOP, 0);
    return;
  }
  estop_latched = false;
  eeprom_update_byte(EE_ESTOP, 0);
  reply(seq, cmd, FS_OK, 0, 0);
}
