// Frame codec of the featherstar serial protocol (see ../PROTOCOL.md, "Framing").
//
// Plain C-compatible C++ with no Arduino dependency, so the same file is compiled for the
// ATmega328P and, in the tests, for the host with gcc (tests/device/test_codec_c.py).
//
// Wire frame:  END START  stuff([len][data: len bytes][crc16 lo][crc16 hi])  END
//   (the leading END flushes a receiver left inside a broken frame; idle, it ignores it)
//   START 0x7E, END 0x7F, ESC 0x7D; a content byte equal to one of them is sent as
//   ESC, byte ^ 0x20. CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over [len][data].
//   2 <= len <= FS_MAX_DATA, so the length byte is never escaped.
// A START inside a frame, a bad escape, an overlong frame, a length that does not match or a
// bad CRC rejects the frame; after a START inside a frame the decoder drops bytes up to the
// next END. With these rules every single-byte corruption of a frame is rejected.
#ifndef FS_CODEC_H
#define FS_CODEC_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

// FS_START, FS_END, FS_ESC, FS_ESC_XOR, FS_MIN_DATA, FS_MAX_DATA (shared with the host).
#include "fs_limits.h"

// Decoded content: length byte + data + 2 CRC bytes.
#define FS_MAX_CONTENT (FS_MAX_DATA + 3)
// Worst case on the wire: every content byte escaped, plus END START ... END.
#define FS_MAX_WIRE (2 * FS_MAX_CONTENT + 3)

// Results of fs_rx_feed (> 0 is the length of a complete, valid data block).
#define FS_RX_NONE 0
#define FS_RX_ERR_FRAMING (-1)
#define FS_RX_ERR_CRC (-2)

uint16_t fs_crc16(const uint8_t *data, size_t n);
uint16_t fs_crc16_update(uint16_t crc, uint8_t byte);

// Encode `n` data bytes (FS_MIN_DATA..FS_MAX_DATA) into `out` (>= FS_MAX_WIRE bytes).
// Returns the number of wire bytes, or 0 if n is out of range.
size_t fs_encode(const uint8_t *data, size_t n, uint8_t *out);

typedef struct {
  uint8_t state;  // FS_ST_*
  uint8_t n;      // content bytes received
  uint8_t buf[FS_MAX_CONTENT];
} fs_rx_t;

void fs_rx_init(fs_rx_t *rx);
// Feed one received byte. Returns FS_RX_NONE, a negative error, or the data length (> 0):
// then the data block is in rx->buf + 1 (rx->buf[0] is the length byte) until the next call.
int fs_rx_feed(fs_rx_t *rx, uint8_t byte);
static inline const uint8_t *fs_rx_data(const fs_rx_t *rx) { return rx->buf + 1; }

// Host-test helper: decode a whole byte string; writes the lengths of valid blocks (up to
// max_frames) to `lengths` and their data back to back into `out` (cap bytes); counts errors.
// Returns the number of valid blocks.
int fs_decode_stream(const uint8_t *in, size_t n, uint8_t *out, size_t cap, int *lengths,
                     int max_frames, int *n_errors);

#ifdef __cplusplus
}
#endif

#endif
