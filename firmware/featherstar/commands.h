// The request dispatcher and the stroke and board commands (HELLO, HEARTBEAT, STATUS,
// SET_STROKE, SET_SERVO, START, STOP); detach.cpp and rig.cpp hold the others.
#ifndef FS_COMMANDS_H
#define FS_COMMANDS_H

#include <stdint.h>

// Execute (or, for a repeat, answer from the cache) the request in data block d of n bytes.
void dispatch(const uint8_t *d, uint8_t n);

#endif
