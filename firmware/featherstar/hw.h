// Timer-interrupt hardware drivers: servo pulses (Timer1), the 1 kHz safety tick with the
// solenoid pulse timer and host-silence watchdog (Timer2), and the solenoid outputs.
#ifndef FS_HW_H
#define FS_HW_H

#include <stdint.h>
#include "config.h"

// Servo pulse widths are in timer ticks of 0.5 us (FS_TICKS_PER_US, 16 MHz / 8).

void hw_init(void);

// Pulse width of `layer` (0-based) from the next frame on, in ticks.
void servo_set_ticks(uint8_t layer, uint16_t ticks);
uint16_t servo_get_ticks(uint8_t layer);
// Pulse width of the frame under way, in ticks.
uint16_t servo_current_ticks(uint8_t layer);
// Frames begun since boot, and whether a new one began since the last call (clears the flag).
uint32_t servo_frames(void);
bool servo_frame_started(void);
// Frames begun and the ticks (0.5 us) since the current one began, read together.
void servo_clock(uint32_t *frame, uint16_t *ticks);

// Solenoid `index` (0..FS_N_SOLENOIDS-1) on for `ms` milliseconds (all others off first); the
// Timer2 tick switches it off and then counts the cool-down. Returns false if busy.
bool solenoid_fire(uint8_t index, uint16_t ms, uint16_t cooldown_ms);
void solenoids_all_off(void);
bool solenoid_active(void);
bool solenoid_cooling(void);
// Index of the last finished pulse, or -1; clears it.
int8_t solenoid_take_done(void);

// Milliseconds since boot from the 1 kHz tick.
uint32_t tick_ms(void);

// Host-silence watchdog: `hw_feed_watchdog` on every valid frame. While armed (running), a
// silence of `timeout_ms` calls the trip: every servo to its neutral pulse, solenoids off.
void hw_feed_watchdog(void);
void hw_watchdog_arm(bool on, uint16_t timeout_ms);
void hw_set_neutral_ticks(uint8_t layer, uint16_t ticks);
// True once after the watchdog tripped (clears it).
bool hw_take_watchdog_trip(void);

#endif
