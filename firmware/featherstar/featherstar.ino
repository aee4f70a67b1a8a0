// featherstar firmware: servo strokes, feather detachment and (rig build) load-cell sampling
// for the feather-star robot, commanded by a PC over USB serial. Protocol: ../PROTOCOL.md.
// Pin map: config.h; shared numbers: fs_limits.h (from ../protocol_limits.toml). Build: Arduino
// IDE / arduino-cli (board "Arduino Uno"), or `make -C firmware` with Debian's avr-g++.
//
// One file per job: session (serial link, replies), commands (dispatch, stroke and board
// commands), runner (the running strokes), detach (arm, fire, safety settings, EEPROM), estop (the
// latched emergency stop), rig
// (tare and samples), with stroke (profile), hw (timer drivers), hx711 and fs_codec below them.
#include <Arduino.h>
#include <avr/wdt.h>

#include "config.h"
#include "detach.h"
#include "estop.h"
#include "fs_protocol.h"
#include "hw.h"
#include "rig.h"
#include "runner.h"
#include "session.h"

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
  runner_init();
  hw_init();  // solenoids low first thing
  detach_init();
  estop_init();
  pinMode(FS_PIN_LED, OUTPUT);
#if FEATHERSTAR_RIG
  rig_init();
#endif
  session_init();
  // A hung main loop resets the board within 250 ms (every pin is then an input and the gate
  // pull-downs switch the MOSFETs off). The loop's longest legitimate pause is an EEPROM update
  // during FIRE (4 bytes x 3.4 ms); a solenoid pulse is ended by the Timer2 interrupt, not the loop.
  wdt_enable(WDTO_250MS);
  send_event(FS_EVENT_BOOT, reset_flags);
}

void loop() {
  wdt_reset();
  session_receive();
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
  detach_expire();
  int8_t done = solenoid_take_done();
  if (done >= 0) send_event(FS_EVENT_PULSE_DONE, (uint8_t)done);
#if FEATHERSTAR_RIG
  rig_poll();
#endif
}
