// The thrust rig's load cell (rig build): tare, the sample stream and their commands. On the
// robot build the commands answer UNSUPPORTED.
#ifndef FS_RIG_H
#define FS_RIG_H

#include <stdint.h>

#include "config.h"

#if FEATHERSTAR_RIG
void rig_init(void);
// Read a ready HX711 conversion: count it into a tare under way and send it as a SAMPLE.
void rig_poll(void);
#endif
// STATUS flag bits of the rig (telemetry on, tare busy); 0 on the robot build.
uint8_t rig_flags(void);

void cmd_telemetry(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len);
void cmd_tare(uint8_t seq, uint8_t cmd, const uint8_t *b, uint8_t len);

#endif
