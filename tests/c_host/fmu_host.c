/*
 * fmu_host: a minimal FMI 2.0 co-simulation host in C (no Python in this program).
 *
 * It loads an extracted FMU's binary with dlopen (LoadLibrary on Windows), instantiates
 * it, sets Real start values, initialises, steps it N times and prints the chosen Real
 * outputs after every step, one line per communication point, %.17g (round-trip exact):
 *
 *   fmu_host DIR MODEL_IDENTIFIER GUID N_STEPS STEP_SIZE OUT_VRS [VR=VALUE ...]
 *
 *   DIR       the folder the .fmu was unzipped into (holds modelDescription.xml)
 *   OUT_VRS   comma-separated value references of Real variables to print
 *   VR=VALUE  Real start values, set in initialization mode
 *
 * Output: "t,y1,y2,..." lines on stdout; FMU log messages on stderr as
 * "LOG <instance> <status> <category>: <message>". Exit code 0 on success, 1 on a
 * failed FMI call (its name and status on stderr), 2 on bad arguments. Every exit
 * after fmi2Instantiate goes through _Exit (see the end of main).
 *
 * Build (tests/test_interop_c_host.py does this):
 *   cc -std=c99 -Wall -Wextra -O1 -I<fmpy>/c-code fmu_host.c -o fmu_host -ldl
 * The FMI 2 headers come from fmpy's package folder (fmpy/c-code), so nothing is downloaded.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifdef _WIN32
#include <windows.h>
#define LIB_HANDLE HMODULE
#define LIB_OPEN(p) LoadLibraryA(p)
#define LIB_SYM(h, s) ((void *)GetProcAddress((h), (s)))
#define LIB_CLOSE(h) FreeLibrary(h)
#define PLATFORM "win64"
#define LIB_EXT ".dll"
#else
#include <dlfcn.h>
#define LIB_HANDLE void *
#define LIB_OPEN(p) dlopen((p), RTLD_NOW | RTLD_LOCAL)
#define LIB_SYM(h, s) dlsym((h), (s))
#define LIB_CLOSE(h) dlclose(h)
#define PLATFORM "linux64"
#define LIB_EXT ".so"
#endif

#define MAX_VRS 64

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "LOG %s %d %s: ", instance ? instance : "?", (int)status,
            category ? category : "");
    vfprintf(stderr, message, args); /* the message is a printf format (FMI 2.0, 2.1.5) */
    fputc('\n', stderr);
    va_end(args);
}

#define LOAD(type, name)                                                    \
    type name = (type)LIB_SYM(lib, #name);                                  \
    if (!name) {                                                            \
        fprintf(stderr, "error: symbol %s not found in %s\n", #name, path); \
        return 1;                                                           \
    }

#define CHECK(call, what)                                                   \
    do {                                                                    \
        fmi2Status st_ = (call);                                            \
        if (st_ > fmi2Warning) {                                            \
            fprintf(stderr, "error: %s returned status %d\n", what, (int)st_); \
            fflush(stdout);                                                 \
            fflush(stderr);                                                 \
            _Exit(1);                                                       \
        }                                                                   \
    } while (0)

int main(int argc, char **argv) {
    if (argc < 7) {
        fprintf(stderr, "usage: %s DIR MODEL_IDENTIFIER GUID N_STEPS STEP_SIZE OUT_VRS "
                        "[VR=VALUE ...]\n", argv[0]);
        return 2;
    }
    const char *dir = argv[1], *model = argv[2], *guid = argv[3];
    long n_steps = strtol(argv[4], NULL, 10);
    double dt = strtod(argv[5], NULL);
    fmi2ValueReference out[MAX_VRS];
    size_t n_out = 0;
    char *vrs = strdup(argv[6]);
    for (char *tok = strtok(vrs, ","); tok && n_out < MAX_VRS; tok = strtok(NULL, ","))
        out[n_out++] = (fmi2ValueReference)strtoul(tok, NULL, 10);
    free(vrs);

    char path[4096], resources[4200];
    snprintf(path, sizeof path, "%s/binaries/%s/%s%s", dir, PLATFORM, model, LIB_EXT);
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    LIB_HANDLE lib = LIB_OPEN(path);
    if (!lib) {
#ifdef _WIN32
        fprintf(stderr, "error: cannot load %s (error %lu)\n", path, GetLastError());
#else
        fprintf(stderr, "error: cannot load %s: %s\n", path, dlerror());
#endif
        return 1;
    }
    LOAD(fmi2InstantiateTYPE *, fmi2Instantiate)
    LOAD(fmi2SetupExperimentTYPE *, fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode)
    LOAD(fmi2SetRealTYPE *, fmi2SetReal)
    LOAD(fmi2GetRealTYPE *, fmi2GetReal)
    LOAD(fmi2DoStepTYPE *, fmi2DoStep)
    LOAD(fmi2TerminateTYPE *, fmi2Terminate)
    LOAD(fmi2FreeInstanceTYPE *, fmi2FreeInstance)

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("c_host", fmi2CoSimulation, guid, resources, &callbacks,
                                      fmi2False, fmi2True);
    if (!c) {
        fprintf(stderr, "error: fmi2Instantiate returned NULL\n");
        return 1;
    }
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    CHECK(fmi2EnterInitializationMode(c), "fmi2EnterInitializationMode");
    for (int i = 7; i < argc; ++i) {
        char *eq = strchr(argv[i], '=');
        if (!eq) {
            fprintf(stderr, "error: start value %s is not VR=VALUE\n", argv[i]);
            _Exit(2);
        }
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
        fmi2Real value = strtod(eq + 1, NULL);
        CHECK(fmi2SetReal(c, &vr, 1, &value), "fmi2SetReal");
    }
    CHECK(fmi2ExitInitializationMode(c), "fmi2ExitInitializationMode");

    fmi2Real y[MAX_VRS];
    for (long k = 0; k <= n_steps; ++k) {
        double t = (double)k * dt; /* integer step count: no accumulated rounding */
        if (k > 0)
            CHECK(fmi2DoStep(c, (double)(k - 1) * dt, dt, fmi2True), "fmi2DoStep");
        CHECK(fmi2GetReal(c, out, n_out, y), "fmi2GetReal");
        printf("%.17g", t);
        for (size_t j = 0; j < n_out; ++j) printf(",%.17g", y[j]);
        putchar('\n');
    }
    CHECK(fmi2Terminate(c), "fmi2Terminate");
    fmi2FreeInstance(c);
    /* End with _Exit, not return/exit: pythonfmu 0.7.0's binary has a library destructor
     * (finalizePythonInterpreter) that reads its PyState object after a C++ static
     * destructor has already deleted it (valgrind: "Invalid read ... block free'd" in
     * __run_exit_handlers), which corrupts the heap and aborts ("free(): corrupted
     * unsorted chunks") in about half of the runs. _Exit skips both; nothing is lost,
     * the instance is freed and stdout is flushed. No dlclose for the same reason. */
    fflush(stdout);
    fflush(stderr);
    _Exit(0);
}
