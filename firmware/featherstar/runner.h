// The stroke runner: each layer's stroke and servo settings, which layers run, and the pulses of
// the next servo frame (the profile itself is stroke.cpp; the pulse timer hw.cpp).
#ifndef FS_RUNNER_H
#define FS_RUNNER_H

#include <stdint.h>

#include "config.h"
#include "stroke.h"

extern StrokeParams stroke[FS_N_LAYERS];
extern ServoParams servo[FS_N_LAYERS];
extern uint8_t running_mask;
extern bool watchdog_tripped;    // latched until the next START
extern uint8_t watchdog_trips;

// Servo settings to their defaults, no stroke set.
void runner_init(void);
// Whether frame `frame` comes before stroke time 0, and the stroke time at its start [ms].
bool before_start(uint32_t frame);
uint32_t stroke_time_ms(uint32_t frame);
void set_layer_neutral(uint8_t i);
// Every layer stopped at neutral, the host-silence watchdog off.
void stop_all(void);
// Stop the layers of `mask` (servos to neutral from the next frame); the others run on. The
// host-silence watchdog is switched off when no layer runs.
void stop_layers(uint8_t mask);
// Set the pulses of frame `frame` (the one that starts next) for the running layers.
void update_pulses(uint32_t frame);
// Whether the pulses at angle 0 and at the amplitude lie within the servo's range.
bool pulses_in_range(const ServoParams &v, const StrokeParams &s);
// Start the layers of `mask` at the next frame (stroke time 0) and arm the watchdog; while other
// layers run, the layers of `mask` join them at the running stroke time instead.
void runner_start(uint8_t mask);

#endif
