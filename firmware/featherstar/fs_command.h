// Helpers of the command handlers (commands.cpp, detach.cpp, rig.cpp): every handler has the
// signature of CommandFn and answers with exactly one reply (or defers it, TARE).
#ifndef FS_COMMAND_H
#define FS_COMMAND_H

#include <stdint.h>

#include "fs_protocol.h"
#include "session.h"

typedef void (*CommandFn)(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len);

// Reply LENGTH (detail: the expected length) and return unless the body has n bytes.
#define NEED_LEN(n)                                  \
  do {                                               \
    if (len != (n)) {                                \
      reply_error(seq, cmd, FS_ERR_LENGTH, (n));     \
      return;                                        \
    }                                                \
  } while (0)
// Reply RANGE (detail: the field's index) and return unless cond holds.
#define RANGE(cond, field)                           \
  do {                                               \
    if (!(cond)) {                                   \
      reply_error(seq, cmd, FS_ERR_RANGE, (field));  \
      return;                                        \
    }                                                \
  } while (0)

#endif
