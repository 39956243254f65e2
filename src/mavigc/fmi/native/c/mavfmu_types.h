/* mavfmu_types.h: the types of the mav-igc native co-simulation shells.
 *
 * Part of the C sources every native mav-igc FMU ships in sources/ (src/mavigc/fmi/native/c in the
 * repository). The generated <Model>_vars.h describes one component's variables with
 * these types; mavfmu_shell.c implements the FMI 2.0 API on top of them, and
 * mavfmu_shell3.c the FMI 3.0 API (the translation unit defines MAV_FMI3 first).
 */
#ifndef MAVFMU_TYPES_H
#define MAVFMU_TYPES_H

#if defined(MAV_FMI3)
#include "fmi3Functions.h"
typedef fmi3Status MavStatus;
typedef fmi3ValueReference MavValueReference;
#define MAV_OK fmi3OK
#define MAV_WARNING fmi3Warning
#define MAV_DISCARD fmi3Discard
#define MAV_ERR fmi3Error
#define MAV_FATAL_STATUS fmi3Fatal
#else
#include "fmi2Functions.h"
typedef fmi2Status MavStatus;
typedef fmi2ValueReference MavValueReference;
#define MAV_OK fmi2OK
#define MAV_WARNING fmi2Warning
#define MAV_DISCARD fmi2Discard
#define MAV_ERR fmi2Error
#define MAV_FATAL_STATUS fmi2Fatal
#endif

/* the storage of Integer (FMI 3.0: Int32) and Boolean variables, whatever the API */
typedef int mav_int;
typedef int mav_bool;
#define MAV_TRUE 1
#define MAV_FALSE 0

/* variable types: one value-reference space, per-type storage slots */
enum { MAV_REAL = 0, MAV_INTEGER = 1, MAV_BOOLEAN = 2, MAV_STRING = 3 };

enum { MAV_PARAMETER = 0, MAV_CALCULATED = 1, MAV_INPUT = 2, MAV_OUTPUT = 3, MAV_LOCAL = 4 };

enum { MAV_CONSTANT = 0, MAV_FIXED = 1, MAV_TUNABLE = 2, MAV_DISCRETE = 3,
       MAV_CONTINUOUS = 4 };

/* co-simulation states (FMI 2.0.4 section 4.2.4); STEP is stepComplete (FMI 3.0: Step
 * Mode); ERROR is FMI 2.0's Error (FMI 3.0: Terminated after an fmi3Error) */
enum { MAV_INSTANTIATED = 0, MAV_INITIALIZATION = 1, MAV_STEP = 2, MAV_TERMINATED = 3,
       MAV_ERROR = 4, MAV_FATAL = 5, MAV_N_STATES = 6 };
#define MAV_BIT(s) (1u << (s))

/* arrays of length 0 are not C: pad every per-type array to at least one element */
#define MAV_LEN(n) ((n) > 0 ? (n) : 1)

typedef struct {
    const char *name;
    int type;         /* MAV_REAL ... */
    int causality;    /* MAV_PARAMETER ... */
    int variability;  /* MAV_CONSTANT ... */
    int slot;         /* index into the storage array of its type */
    unsigned settable; /* MAV_BIT(state) for each state in which fmi2Set* may set it */
    const char *kind; /* "an output", "a fixed parameter", ... (for messages) */
} MavVar;

#endif
