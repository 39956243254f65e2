/*
 * shell_paths: the native shell's paths a mission does not take, called through the FMI
 * 2.0 API in C, for valgrind (tests/test_native_interop.py): FMU state get/set, a state
 * overwritten in place, serialization into another instance, damaged and foreign bytes,
 * refused calls and the Error state, reset, a bad param_file, debug logging, freeing an
 * instance in state Error. Prints "shell_paths: all checks passed" and exits 0, or names
 * the failed check and exits 1. Compiled with the native MavPlant's sources
 * (#include "MavPlant_fmu.c").
 */
#include "MavPlant_fmu.c"

static int n_messages, n_errors, n_warnings;

static void count_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                         fmi2String category, fmi2String message, ...) {
    (void)env; (void)name; (void)category; (void)message;
    ++n_messages;
    if (status == fmi2Error) ++n_errors;
    if (status == fmi2Warning) ++n_warnings;
}

#define CHECK(cond, what)                                                 \
    do {                                                                  \
        if (!(cond)) {                                                    \
            printf("shell_paths: FAILED: %s (line %d)\n", what, __LINE__); \
            return 1;                                                     \
        }                                                                 \
    } while (0)

static fmi2CallbackFunctions cb = {count_logger, calloc, free, NULL, NULL};

static fmi2Component ready(const char *name) {
    fmi2Component c = fmi2Instantiate(name, fmi2CoSimulation, MAV_GUID, "file:///nowhere",
                                      &cb, fmi2False, fmi2True);
    if (!c) return NULL;
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
        fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) != fmi2OK) {
        fmi2FreeInstance(c);
        return NULL;
    }
    return c;
}

static int steps(fmi2Component c, int from, int n) {
    int k;
    for (k = from; k < from + n; ++k)
        if (fmi2DoStep(c, k * MAV_FIXED_PERIOD, MAV_FIXED_PERIOD, fmi2True) != fmi2OK) return 0;
    return 1;
}

/* the value reference of a variable, by name (MAV_VARS: value reference = index) */
static fmi2ValueReference vr_of(const char *name) {
    int k;
    for (k = 0; k < MAV_N_VARS; ++k)
        if (strcmp(MAV_VARS[k].name, name) == 0) return (fmi2ValueReference)k;
    return (fmi2ValueReference)MAV_N_VARS; /* unknown: every call with it is refused */
}

/* every Real output (north .. sat_time_thrust); y holds MAV_N_VARS values */
static void outputs(fmi2Component c, double *y) {
    fmi2ValueReference vr[MAV_N_VARS];
    size_t n = 0;
    int k;
    for (k = 0; k < MAV_N_VARS; ++k)
        if (MAV_VARS[k].causality == MAV_OUTPUT && MAV_VARS[k].type == MAV_REAL)
            vr[n++] = (fmi2ValueReference)k;
    memset(y, 0, MAV_N_VARS * sizeof *y);
    fmi2GetReal(c, vr, n, y);
}

int main(void) {
    fmi2Component a = ready("a"), b;
    fmi2FMUstate s1 = NULL, s2 = NULL, s3 = NULL;
    double y1[MAV_N_VARS], y2[MAV_N_VARS];
    size_t size;
    unsigned char *bytes, *bad;
    fmi2ValueReference north = vr_of("north"), param_file = vr_of("param_file");
    fmi2Real one = 1.0;
    fmi2String nowhere = "/nonexistent/mav-igc/plant.toml";
    const char *cats[2] = {"logAll", "logNoSuchThing"};

    CHECK(a != NULL, "instantiate and initialise a");
    CHECK(steps(a, 0, 10), "10 steps");
    CHECK(fmi2GetFMUstate(a, &s1) == fmi2OK && s1 != NULL, "get state");
    CHECK(steps(a, 10, 10), "10 more");
    outputs(a, y1);
    CHECK(fmi2GetFMUstate(a, &s1) == fmi2OK, "get state into the same object (overwrite)");
    CHECK(fmi2SetFMUstate(a, s1) == fmi2OK, "set state");
    CHECK(fmi2SetFMUstate(a, s1) == fmi2OK, "set it again");
    outputs(a, y2);
    CHECK(memcmp(y1, y2, sizeof y1) == 0, "outputs restored");
    CHECK(fmi2SerializedFMUstateSize(a, s1, &size) == fmi2OK && size > 100, "state size");
    bytes = (unsigned char *)malloc(size);
    bad = (unsigned char *)malloc(size);
    CHECK(fmi2SerializeFMUstate(a, s1, (fmi2Byte *)bytes, size) == fmi2OK, "serialize");
    CHECK(fmi2SerializeFMUstate(a, s1, (fmi2Byte *)bytes, size - 1) == fmi2Error,
          "serialize into a short buffer is refused");
    /* a refused call put a in state Error: a get still answers, SetFMUstate recovers */
    CHECK(fmi2GetReal(a, &north, 1, y2) == fmi2OK, "get in state Error");
    CHECK(fmi2DoStep(a, 0.4, MAV_FIXED_PERIOD, fmi2True) == fmi2Error, "no step in state Error");
    CHECK(fmi2SetFMUstate(a, s1) == fmi2OK, "set state out of Error");
    CHECK(steps(a, 20, 5), "steps after recovering");

    b = ready("b");
    CHECK(b != NULL, "instantiate b");
    CHECK(fmi2DeSerializeFMUstate(b, (const fmi2Byte *)bytes, size, &s2) == fmi2OK,
          "deserialize");
    CHECK(fmi2SetFMUstate(b, s2) == fmi2OK, "set b to a's state");
    outputs(b, y2);
    CHECK(memcmp(y1, y2, sizeof y1) == 0, "b has a's outputs");
    CHECK(steps(b, 20, 5), "b steps from a's state");
    memcpy(bad, bytes, size);
    CHECK(fmi2DeSerializeFMUstate(b, (const fmi2Byte *)bad, size - 3, &s3) == fmi2Error &&
              s3 == NULL, "a truncated state is refused");
    CHECK(fmi2Reset(b) == fmi2OK, "reset b out of Error");
    bad[30] ^= 0x55; /* inside the GUID */
    CHECK(fmi2DeSerializeFMUstate(b, (const fmi2Byte *)bad, size, &s3) == fmi2Error &&
              s3 == NULL, "a state of another build is refused");
    CHECK(fmi2Reset(b) == fmi2OK, "reset b again");
    memcpy(bad, bytes, size);
    bad[size - 1] ^= 0x01; /* the last byte of the model data: still a valid layout */
    CHECK(fmi2DeSerializeFMUstate(b, (const fmi2Byte *)bad, size, &s3) == fmi2OK, "");
    CHECK(fmi2FreeFMUstate(b, &s3) == fmi2OK && s3 == NULL, "free a state");
    CHECK(fmi2FreeFMUstate(b, &s3) == fmi2OK, "free NULL is a no-op");

    /* refused calls and Error */
    CHECK(fmi2SetupExperiment(b, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK, "setup b");
    CHECK(fmi2EnterInitializationMode(b) == fmi2OK, "enter b");
    CHECK(fmi2ExitInitializationMode(b) == fmi2OK, "exit b");
    n_errors = 0;
    CHECK(fmi2SetReal(b, &north, 1, &one) == fmi2Error && n_errors == 1, "set an output");
    CHECK(fmi2SetDebugLogging(b, fmi2True, 0, NULL) == fmi2OK, "debug logging in Error");
    n_warnings = 0;
    CHECK(fmi2SetDebugLogging(b, fmi2True, 2, cats) == fmi2Warning && n_warnings == 1,
          "an unknown category is a warning");
    CHECK(fmi2Reset(b) == fmi2OK, "reset");
    CHECK(fmi2SetString(b, &param_file, 1, &nowhere) == fmi2OK, "set param_file");
    CHECK(fmi2SetupExperiment(b, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK, "setup");
    CHECK(fmi2EnterInitializationMode(b) == fmi2OK, "enter with a missing file");
    CHECK(fmi2ExitInitializationMode(b) == fmi2Error, "exit refuses the missing file");
    CHECK(fmi2CancelStep(b) == fmi2Error, "cancel step");

    CHECK(fmi2FreeFMUstate(a, &s1) == fmi2OK, "free s1");
    CHECK(fmi2FreeFMUstate(b, &s2) == fmi2OK, "free s2");
    fmi2FreeInstance(b); /* in state Error */
    fmi2FreeInstance(a);
    free(bytes);
    free(bad);
    printf("shell_paths: %d messages; all checks passed\n", n_messages);
    return 0;
}
