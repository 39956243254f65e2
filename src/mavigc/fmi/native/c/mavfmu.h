/* mavfmu.h: the instance of a mav-igc native FMU and the interface between the generic
 * FMI 2.0 co-simulation shell (mavfmu_shell.c) and one component's model code.
 *
 * One translation unit per FMU (<Model>_fmu.c, generated) includes, in this order:
 *   <Model>_vars.h     generated from the component's mavigc.fmi Declaration: the variable
 *                      table (value reference = index), per-type start values, the
 *                      V_<name> accessors, the GUID and the step rules
 *   mavfmu.h           this file
 *   the model code     hooks model_* (below), all static
 *   mavfmu_shell.c     the FMI 2.0 functions (or mavfmu_shell3.c, the FMI 3.0 ones, which
 *                      includes the generic part of mavfmu_shell.c)
 * so every internal symbol is static: several FMUs link into one program without clashes
 * (define FMI2_FUNCTION_PREFIX for a static link, as FMI 2.0 section 2.1.1 describes).
 *
 * The model hooks mirror the component's Python stepper (mavigc.fmi.component.Stepper):
 *   int  model_configure(m)          parameters -> configuration and calculatedParameters;
 *                                    0, or -1 after mav_fail() said why
 *   void model_initial(m, t0)        the state at the start time t0 [s]
 *   void model_output(m, t)          the outputs V_<name> from the state
 *   int  model_step(m, t, dt)        advance over [t, t + dt) with the inputs held, then
 *                                    the outputs; 0, or -1 after mav_fail()
 *   void model_save(m, buf)          the model data into a state buffer
 *   int  model_load(m, reader)       and back (0, or -1: malformed)
 *   void model_release(m)            free what the model data owns (not the data itself)
 * MODEL_DATA_TYPE names the struct of the model data (configuration + state).
 */
#ifndef MAVFMU_H
#define MAVFMU_H

#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef MAV_N_REAL
#error "include the generated <Model>_vars.h before mavfmu.h"
#endif

/* log categories (modelDescription LogCategories, in this order) */
enum { MAV_LOG_WARNING = 0, MAV_LOG_DISCARD = 1, MAV_LOG_ERROR = 2, MAV_LOG_FATAL = 3,
       MAV_LOG_ALL = 4, MAV_LOG_CALLS = 5, MAV_LOG_EVENTS = 6, MAV_N_CATEGORIES = 7 };

typedef struct MavInstance {
    uint32_t magic;                  /* MAV_MAGIC while alive (a foreign pointer is refused) */
    char *name;                      /* instance name */
#if defined(MAV_FMI3)
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
#else
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
#endif
    int logging_on;                  /* fmi2Instantiate loggingOn / fmi2SetDebugLogging */
    unsigned categories;             /* enabled categories (bits of MAV_LOG_*) */
    char *resources;                 /* fmuResourceLocation as given (may be NULL) */
    /* the FMI state machine (as mavigc.fmi.base.MavFmuBase keeps it) */
    int state;                       /* MAV_INSTANTIATED ... */
    int setup_done;                  /* fmi2SetupExperiment was called */
    double t0;                       /* startTime [s] */
    double t_next;                   /* where the next fmi2DoStep must start [s] */
    int has_dt;                      /* a fixed-step run fixed its step */
    double dt;                       /* that step [s] */
    int configured;                  /* the model data holds a valid configuration */
    int stale;                       /* set in initialization mode since the outputs were
                                        made: the next fmi2Get* there recomputes them */
    char *failure;                   /* first line of what put the instance in Error/Fatal */
    /* the variables, by type; value reference -> MAV_VARS[vr].slot */
    double r[MAV_LEN(MAV_N_REAL)];
    mav_int i[MAV_LEN(MAV_N_INTEGER)];
    mav_bool b[MAV_LEN(MAV_N_BOOLEAN)];
    char *s[MAV_LEN(MAV_N_STRING)];
    void *md;                        /* the model's data (MODEL_DATA_TYPE) */
    /* the last model failure: exception-like type name and text (mav_fail) */
    const char *fail_type;
    char fail_text[1024];
} MavInstance;

/* a growing byte buffer (FMU state) and a bounds-checked reader */
typedef struct {
    unsigned char *data;
    size_t size, cap;
    int oom;                         /* an allocation failed */
} MavBuf;

typedef struct {
    const unsigned char *data;
    size_t size, pos;
    int bad;                         /* read past the end or a value out of range */
} MavReader;

/* shell services for the model code (defined in mavfmu_shell.c; a model need not use
 * every one) */
#if defined(__GNUC__)
#define MAV_SERVICE static __attribute__((unused))
#else
#define MAV_SERVICE static
#endif
MAV_SERVICE int mav_fail(MavInstance *m, const char *type, const char *fmt, ...);
MAV_SERVICE void mav_log(MavInstance *m, int category, const char *fmt, ...);
/* category logEvents: what a component decides */
#define mav_log_event(m, ...) mav_log((m), MAV_LOG_EVENTS, __VA_ARGS__)
MAV_SERVICE const char *mav_repr(double x, char buf[40]);
MAV_SERVICE char *mav_format(const char *fmt, ...);
MAV_SERVICE void mav_str_repr(const char *s, char *out, size_t cap);
MAV_SERVICE void mav_put(MavBuf *b, const void *p, size_t n);
MAV_SERVICE void mav_get(MavReader *r, void *p, size_t n);

/* model hooks (defined by the model code) */
static int model_configure(MavInstance *m);
static void model_initial(MavInstance *m, double t0);
static void model_output(MavInstance *m, double t);
static int model_step(MavInstance *m, double t, double dt);
static void model_save(const MavInstance *m, MavBuf *b);
static int model_load(MavInstance *m, MavReader *r);
static void model_release(MavInstance *m);

#endif
