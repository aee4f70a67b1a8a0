// Message codes of the featherstar serial protocol (requests, replies, unsolicited messages,
// status, event and flag codes) and its limits: all in fs_limits.h, generated from
// ../protocol_limits.toml. Layouts are in ../PROTOCOL.md.
#ifndef FS_PROTOCOL_H
#define FS_PROTOCOL_H

#include "fs_limits.h"

#endif
