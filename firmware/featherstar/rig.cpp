// Load-cell tare and samples; see rig.h.
#include <Arduino.h>

#include "fs_bytes.h"
#include "fs_command.h"
#include "hw.h"
#include "hx711.h"
#include "rig.h"
#include "runner.h"

#if FEATHERSTAR_RIG
static bool telemetry;
static int32_t tare_offset;
static uint8_t tare_left, tare_n, tare_seq;
static int32_t tare_sum;
static uint16_t sample_no;

void rig_init(void) { hx711_init(); }

void rig_poll(void) {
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

uint8_t rig_flags(void) {
  uint8_t flags = 0;
  if (telemetry) flags |= FS_FLAG_TELEMETRY;
  if (tare_left) flags |= FS_FLAG_TARE_BUSY;
  return flags;
}
#else
uint8_t rig_flags(void) { return 0; }
#endif

void cmd_telemetry(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
  NEED_LEN(1);
  RANGE(b[0] <= 1, 0);
#if FEATHERSTAR_RIG
  telemetry = b[0];
  reply(seq, cmd, FS_OK, 0, 0);
#else
  reply_error(seq, cmd, FS_ERR_UNSUPPORTED, 0);
#endif
}

void cmd_tare(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len) {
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
