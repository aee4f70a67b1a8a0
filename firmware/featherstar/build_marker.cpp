// The build marker: one NUL-terminated ASCII string in flash saying what this image is, e.g.
//   "FEATHERSTAR-FW kind=robot proto=1.0 fw=1.0.2"
// `featherstar device flash` reads it from the hex before avrdude runs and refuses a file without
// it, of the other build (kind=rig without --rig, kind=robot with it) or of another protocol major
// (src/featherstar/device/hexfile.py). The numbers are the table's (fs_limits.h, from
// ../protocol_limits.toml), the kind is the build option FEATHERSTAR_RIG (config.h, `make rig`).
// Nothing reads it on the board: the Makefile links with -Wl,--require-defined=fs_build_marker,
// which keeps it through --gc-sections (and fails the link should it ever go missing).
#include <avr/pgmspace.h>

#include "config.h"

#define FS_MARKER_STR_(x) #x
#define FS_MARKER_STR(x) FS_MARKER_STR_(x)

#if FEATHERSTAR_RIG
#define FS_MARKER_KIND "rig"
#else
#define FS_MARKER_KIND "robot"
#endif

extern "C" const char fs_build_marker[] PROGMEM __attribute__((used)) =
    "FEATHERSTAR-FW kind=" FS_MARKER_KIND
    " proto=" FS_MARKER_STR(FS_PROTO_MAJOR) "." FS_MARKER_STR(FS_PROTO_MINOR)
    " fw=" FS_MARKER_STR(FS_FW_MAJOR) "." FS_MARKER_STR(FS_FW_MINOR) "." FS_MARKER_STR(FS_FW_PATCH);
