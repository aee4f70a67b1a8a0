// Serial link, replies and the repeat cache; see session.h.
#include <Arduino.h>

#include "commands.h"
#include "config.h"
#include "estop.h"
#include "fs_protocol.h"
#include "session.h"

static fs_rx_t rx;
static uint8_t tx_wire[FS_MAX_WIRE];

// Bytes taken from the UART's buffer wait here for the dispatcher. Every byte taken also goes
// through a second decoder that looks only for ESTOP, so an emergency stop acts as soon as its
// last byte is taken, not when the dispatcher reaches it behind earlier requests (whose replies
// may hold the loop while the 64-byte transmit buffer drains, 3 ms per STATUS reply).
#define RING_SIZE 128  // a power of two: the indices wrap by masking
static uint8_t ring[RING_SIZE];
static uint8_t ring_head, ring_tail;  // next byte in, next byte out
static fs_rx_t sniffer;
// A sniffed ESTOP whose bytes the dispatcher has not reached yet (it ends at ring index
// estop_end): a CLEAR queued before it must not end the latch it set.
static bool estop_queued;
static uint8_t estop_end;

bool session;
uint8_t last_seq;
uint8_t last_cmd;
uint8_t last_reply[FS_MAX_DATA];
uint8_t last_reply_len;
uint16_t bad_frames;
uint8_t last_error;

void session_init(void) {
  fs_rx_init(&rx);
  fs_rx_init(&sniffer);
  Serial.begin(FS_BAUD);
}

static bool ring_dropped;  // bytes were dropped since the last one queued

static void ring_put(uint8_t c) { ring[ring_head++ & (RING_SIZE - 1)] = c; }

// Every byte is taken and sniffed, even when the queue is full: a host that floods the link
// loses requests (the dispatcher sees a broken frame and answers ERROR), never its ESTOP. Where
// bytes were dropped, two START bytes are queued before the next one: whatever state the gap
// leaves the dispatcher's decoder in, they put it into discarding up to the next END, so the
// pieces on the two sides of the gap can never join into one frame.
void session_pump(void) {
  while (Serial.available()) {
    uint8_t c = (uint8_t)Serial.read();
    // Room for the byte and, always in reserve, the two START bytes a gap needs.
    if ((uint8_t)(ring_head - ring_tail) + 3 <= RING_SIZE) {
      if (ring_dropped) {
        ring_put(FS_START);
        ring_put(FS_START);
        ring_dropped = false;
      }
      ring_put(c);
    } else {
      ring_dropped = true;
    }
    if (fs_rx_feed(&sniffer, c) > 0 && fs_rx_data(&sniffer)[1] == FS_CMD_ESTOP) {
      estop_now();
      estop_queued = true;
      estop_end = ring_head;
    }
  }
}

bool session_estop_queued(void) { return estop_queued; }

void session_receive(void) {
  // At most one receive buffer's worth of bytes per pass, so that a host flooding the link cannot
  // keep the loop from its servo, watchdog and solenoid work (or trip the hardware watchdog).
  session_pump();
  for (uint8_t k = 0; k < SERIAL_RX_BUFFER_SIZE && ring_tail != ring_head; k++) {
    int r = fs_rx_feed(&rx, ring[ring_tail++ & (RING_SIZE - 1)]);
    if (estop_queued && ring_tail == estop_end) estop_queued = false;
    session_pump();
    if (r > 0) {
      dispatch(fs_rx_data(&rx), (uint8_t)r);
    } else if (r < 0) {
      bad_frames++;
      last_error = (r == FS_RX_ERR_CRC) ? FS_ERR_CRC : FS_ERR_FRAMING;
      send_unsolicited(FS_MSG_ERROR, last_error, 0, 0);
    }
  }
}

void send(const uint8_t *data, uint8_t n) {
  size_t k = fs_encode(data, n, tx_wire);
  for (size_t i = 0; i < k; i++) {
    while (!Serial.availableForWrite()) session_pump();  // the transmit buffer drains meanwhile
    Serial.write(tx_wire[i]);
  }
}

// Only the reply to the last request is cached (a deferred TARE reply after other requests is
// just sent).
void reply(uint8_t seq, uint8_t cmd, uint8_t status, const uint8_t *body, uint8_t n) {
  uint8_t f[FS_MAX_DATA];
  bool cache = seq == last_seq && cmd == last_cmd;
  uint8_t *r = cache ? last_reply : f;
  r[0] = seq;
  r[1] = cmd | FS_REPLY_BIT;
  r[2] = status;
  for (uint8_t i = 0; i < n; i++) r[3 + i] = body[i];
  if (cache) last_reply_len = 3 + n;
  if (status != FS_OK) last_error = status;
  send(r, 3 + n);
}

void reply_error(uint8_t seq, uint8_t cmd, uint8_t status, uint8_t detail) {
  reply(seq, cmd, status, &detail, 1);
}

void send_unsolicited(uint8_t type, uint8_t status, const uint8_t *body, uint8_t n) {
  uint8_t f[FS_MAX_DATA];
  f[0] = 0;
  f[1] = type;
  f[2] = status;
  for (uint8_t i = 0; i < n; i++) f[3 + i] = body[i];
  send(f, 3 + n);
}

void send_event(uint8_t code, uint8_t arg) {
  uint8_t b[2] = {code, arg};
  send_unsolicited(FS_MSG_EVENT, FS_OK, b, 2);
}
