// Stroke runner; see runner.h.
#include <Arduino.h>
#include <util/atomic.h>

#include "detach.h"
#include "hw.h"
#include "runner.h"

StrokeParams stroke[FS_N_LAYERS];
ServoParams servo[FS_N_LAYERS];
uint8_t running_mask;
static uint32_t start_frame;     // frame index at stroke time 0
bool watchdog_tripped;
uint8_t watchdog_trips;

void runner_init(void) {
  for (uint8_t i = 0; i < FS_N_LAYERS; i++) {
    servo[i].min_us = FS_SERVO_MIN_US;
    servo[i].max_us = FS_SERVO_MAX_US;
    servo[i].center_us = FS_SERVO_CENTER_US;
    servo[i].trim_us = FS_SERVO_TRIM_US;
    servo[i].scale_cus_per_deg = FS_SERVO_SCALE_CUS_PER_DEG;
    stroke[i].valid = 0;
  }
}

// Frame counts are compared by their difference, so that the wrap of the 32-bit counter (after
// 2.7 years) cannot make a frame look earlier than the start. The stroke time itself wraps after
// 2^32 ms (49.7 days of one uninterrupted run), which no session reaches.
bool before_start(uint32_t frame) { return (int32_t)(frame - start_frame) < 0; }

uint32_t stroke_time_ms(uint32_t frame) {
  if (before_start(frame)) return 0;
  return (frame - start_frame) * (FS_SERVO_FRAME_US / 1000U);
}

void set_layer_neutral(uint8_t i) {
  uint16_t n = servo_neutral_ticks(servo[i]);
  hw_set_neutral_ticks(i, n);
  servo_set_ticks(i, n);
}

void stop_all(void) {
  running_mask = 0;
  hw_watchdog_arm(false, watchdog_ms);
  for (uint8_t i = 0; i < FS_N_LAYERS; i++) set_layer_neutral(i);
}

void stop_layers(uint8_t mask) {
  for (uint8_t i = 0; i < FS_N_LAYERS; i++) {
    if (!(mask & (1 << i))) continue;
    // Off the running set first, so that the main loop's next update leaves the layer alone.
    running_mask &= (uint8_t)~(1 << i);
    set_layer_neutral(i);
  }
  if (!running_mask) hw_watchdog_arm(false, watchdog_ms);
}

void update_pulses(uint32_t frame) {
  uint32_t t = stroke_time_ms(frame);
  for (uint8_t i = 0; i < FS_N_LAYERS; i++) {
    if (!(running_mask & (1 << i))) continue;
    float a = stroke_angle_deg(stroke[i], t);
    servo_set_ticks(i, servo_ticks_for(servo[i], stroke[i], a));
  }
}

bool pulses_in_range(const ServoParams &v, const StrokeParams &s) {
  float lo = servo_us_unclamped(v, s, 0.0f);
  float hi = servo_us_unclamped(v, s, s.amplitude_cdeg * 0.01f);
  if (lo > hi) { float t = lo; lo = hi; hi = t; }
  return lo >= v.min_us - 0.01f && hi <= v.max_us + 0.01f;
}

// Layers of `mask` join the running stroke at its stroke time: their pulses for the frame that
// starts next are computed for that frame's time and stored only if no frame began meanwhile (the
// float work runs with interrupts on; a frame lasts 20 ms, so one retry at most).
static void runner_join(uint8_t mask) {
  for (;;) {
    uint32_t next = servo_frames() + 1;
    uint32_t t = stroke_time_ms(next);
    uint16_t ticks[FS_N_LAYERS];
    for (uint8_t i = 0; i < FS_N_LAYERS; i++) {
      if (mask & (1 << i)) ticks[i] = servo_ticks_for(servo[i], stroke[i], stroke_angle_deg(stroke[i], t));
    }
    bool done = false;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
      if (servo_frames() + 1 == next) {
        for (uint8_t i = 0; i < FS_N_LAYERS; i++) {
          if (mask & (1 << i)) servo_set_ticks(i, ticks[i]);
        }
        running_mask |= mask;
        done = true;
      }
    }
    if (done) return;
  }
}

void runner_start(uint8_t mask) {
  if (running_mask) {
    runner_join(mask);
    watchdog_tripped = false;
    return;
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
}
