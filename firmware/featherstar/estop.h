// The emergency stop: ESTOP cuts every actuator at once and latches; CLEAR (with its magic number)
// ends the latch. The latch is kept in EEPROM, so a reset (a watchdog reset, or a host reopening
// the port of a real Uno) does not end it either.
#ifndef FS_ESTOP_H
#define FS_ESTOP_H

#include <stdint.h>

extern bool estop_latched;

// Read the latch from EEPROM (at boot).
void estop_init(void);
// Every solenoid output low, every servo to neutral from the next frame, arming dropped, the
// host-silence watchdog off; then the latch is set and stored. Safe to call at any time.
void estop_now(void);
void cmd_estop(uint8_t seq, uint8_t cmd, uint8_t len);
void cmd_clear(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len);

#endif
