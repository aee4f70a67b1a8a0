// featherstar firmware configuration: the build option and the pin map (the one place it is
// written; docs/hardware.md copies it). Edit here, then rebuild. The safety and servo defaults
// are in ../protocol_limits.toml (shared with the host).
#ifndef FS_CONFIG_H
#define FS_CONFIG_H

#include <stdint.h>

// ---- Build options ------------------------------------------------------------------------
// Thrust-rig build: reads an HX711 load-cell converter. `make rig` (or uncomment the line
// below in the Arduino IDE) sets it.
#ifndef FEATHERSTAR_RIG
// #define FEATHERSTAR_RIG 1
#define FEATHERSTAR_RIG 0
#endif

// Versions, baud rate, geometry, servo and safety defaults and limits: the numbers the host
// shares, generated from ../protocol_limits.toml.
#include "fs_limits.h"

#define FS_N_SOLENOIDS (FS_N_LAYERS * FS_N_SLOTS)

// ---- Pin map (Arduino Uno pin numbers; AVR port bits in comments) ---------------------------
// D0/D1 are the USB serial link. D13 (the LED, blinked by the bootloader at reset) drives no
// solenoid. Every solenoid MOSFET gate needs a 10 kOhm pull-down: pins float during reset.
// Servo signal, layer 1 and 2:
#define FS_PIN_SERVO_1 9   // PB1
#define FS_PIN_SERVO_2 10  // PB2
// Solenoid MOSFET gates, index (layer - 1) * 6 + (slot - 1):
//   layer 1 slots 1..6: D2 D3 D4 D5 D6 D7   (PD2..PD7)
//   layer 2 slots 1..6: D8 D11 D12 A0 A1 A2 (PB0 PB3 PB4 PC0 PC1 PC2)
#define FS_SOLENOID_PINS {2, 3, 4, 5, 6, 7, 8, 11, 12, 14, 15, 16}
// Status LED: on while armed, blinks while running.
#define FS_PIN_LED 13  // PB5
// HX711 (rig build): data out and clock.
#define FS_PIN_HX711_DOUT 17  // A3, PC3
#define FS_PIN_HX711_SCK 18   // A4, PC4

#endif
