// Message codes of the featherstar serial protocol; layouts are in ../PROTOCOL.md and mirrored
// by src/featherstar/device/protocol.py.
#ifndef FS_PROTOCOL_H
#define FS_PROTOCOL_H

#include "fs_limits.h"  // FS_PROTO_MAJOR/MINOR, FS_REFIT_MAGIC and the commands' limits

// Requests (host -> board). A reply has type = request | 0x80.
#define FS_CMD_HELLO 0x01
#define FS_CMD_HEARTBEAT 0x02
#define FS_CMD_STATUS 0x03
#define FS_CMD_SET_STROKE 0x10
#define FS_CMD_SET_SERVO 0x11
#define FS_CMD_START 0x12
#define FS_CMD_STOP 0x13
#define FS_CMD_ARM 0x20
#define FS_CMD_FIRE 0x21
#define FS_CMD_SET_SAFETY 0x22
#define FS_CMD_REFIT 0x23
#define FS_CMD_TELEMETRY 0x30
#define FS_CMD_TARE 0x31
#define FS_REPLY_BIT 0x80

// Unsolicited board -> host messages (seq 0).
#define FS_MSG_SAMPLE 0x40
#define FS_MSG_EVENT 0x41
#define FS_MSG_ERROR 0xFF  // a frame that could not be decoded

// Status codes.
#define FS_OK 0
#define FS_ERR_CRC 1
#define FS_ERR_FRAMING 2
#define FS_ERR_UNKNOWN_COMMAND 3
#define FS_ERR_LENGTH 4
#define FS_ERR_RANGE 5
#define FS_ERR_NOT_ARMED 6
#define FS_ERR_BUSY 7
#define FS_ERR_STATE 8
#define FS_ERR_VERSION 9
#define FS_ERR_NO_SESSION 10
#define FS_ERR_UNSUPPORTED 11

// EVENT codes.
#define FS_EVENT_WATCHDOG 1
#define FS_EVENT_PULSE_DONE 2
#define FS_EVENT_BOOT 3

// STATUS flags.
#define FS_FLAG_RUNNING 0x01
#define FS_FLAG_ARMED 0x02
#define FS_FLAG_TELEMETRY 0x04
#define FS_FLAG_SOLENOID_ON 0x08
#define FS_FLAG_WATCHDOG_TRIPPED 0x10
#define FS_FLAG_TARE_BUSY 0x20
#define FS_FLAG_COOLING 0x40

#define FS_FEATURE_RIG 0x01

#endif
