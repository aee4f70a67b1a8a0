// Feather detachment: the detached set (kept in EEPROM), arm and fire, the safety settings
// (pulse, cool-down, arm window, host-silence watchdog) and their commands.
#ifndef FS_DETACH_H
#define FS_DETACH_H

#include <stdint.h>

extern uint16_t detached;        // bit i: solenoid index i fired (feather gone)
extern int8_t armed_index;       // -1 when nothing is armed
extern uint16_t watchdog_ms;     // host silence while running -> servos neutral, solenoids off

// The detached set from EEPROM (empty if the EEPROM holds none).
void detach_init(void);
void disarm(void);
// Drop an arming older than the arm window.
void detach_expire(void);

void cmd_arm(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len);
void cmd_fire(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len);
void cmd_set_safety(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len);
void cmd_refit(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len);

#endif
