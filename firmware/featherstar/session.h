// The board's end of the serial link: frames in (to the command dispatcher) and out, the
// session (a HELLO with our major version), the reply cache for repeated requests, and the
// error counters STATUS reports.
#ifndef FS_SESSION_H
#define FS_SESSION_H

#include <stdint.h>

#include "fs_codec.h"

extern bool session;             // a HELLO with our major version was received
extern uint8_t last_seq;         // seq of the last executed request (0 none)
extern uint8_t last_cmd;
extern uint8_t last_reply[FS_MAX_DATA];
extern uint8_t last_reply_len;   // 0 while pending (deferred TARE reply)
extern uint16_t bad_frames;
extern uint8_t last_error;

void session_init(void);
// Read at most one receive buffer's worth of bytes and dispatch the requests they complete.
void session_receive(void);
// Take the bytes the UART has received (into the dispatcher's queue), acting on an ESTOP among
// them at once. Called by every wait of the main loop (transmit buffer full, EEPROM busy).
void session_pump(void);
// Whether an ESTOP has been acted on by the pump but not yet reached by the dispatcher (so a
// request ahead of it in the queue, a CLEAR above all, comes from before the emergency stop).
bool session_estop_queued(void);

void send(const uint8_t *data, uint8_t n);
// Reply [seq][cmd|0x80][status][body], cached when it answers the last request.
void reply(uint8_t seq, uint8_t cmd, uint8_t status, const uint8_t *body, uint8_t n);
void reply_error(uint8_t seq, uint8_t cmd, uint8_t status, uint8_t detail);
void send_unsolicited(uint8_t type, uint8_t status, const uint8_t *body, uint8_t n);
void send_event(uint8_t code, uint8_t arg);

#endif
