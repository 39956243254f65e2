/*
 * mission_host: a co-simulation master in C (no Python in this program) that flies a
 * system of FMI 2.0 co-simulation FMUs the way mav-igc's master (master.engine.run_system)
 * does, from a plain-text system file written by tests/test_native_interop.py:
 *
 *   fmu     ROLE DIR MODEL_IDENTIFIER GUID     an extracted FMU (one line per component)
 *   start   ROLE inst|init R|I|B|S VR VALUE    a start value and the phase it is set in
 *                                              (S: the rest of the line, \n \t \\ escaped)
 *   conn    FROM_ROLE VR TO_ROLE VR R|I|B      output -> input
 *   order   ROLE ...                           the stepping order
 *   scheme  gauss-seidel|jacobi
 *   period  ROLE TICKS                         the component steps every TICKS ticks
 *   run     TICK_NS N_TICKS                    the base tick [ns] and how many
 *   out     ROLE R|I|B VR                      a recorded column, in order
 * (fields separated by one tab). Lifecycle as master.engine: instantiate (loggingOn),
 * setupExperiment(0), start values (instantiated), enterInitializationMode, start values
 * (initialization mode), outputs -> inputs passes, one per component (master.system
 * init_passes: a chain of every component settles), exitInitializationMode, then per tick
 * k (t = k * tick_ns / 1e9 from integers) the due components: set inputs, doStep, get
 * outputs (gauss-seidel; jacobi: all sets, all steps, all gets).
 *
 * Output: "t,col,..." rows (%.17g; Integer and Boolean as integers) after
 * initialisation and after every tick; FMU log lines on stderr. Exit 0, 1 on an FMI
 * error (named on stderr), 2 on a bad system file. Everything is freed at the end (so
 * valgrind's leak check means something).
 *
 * Build: cc -std=c99 -Wall -Wextra -O1 -I<fmpy>/c-code mission_host.c -o mission_host -ldl
 * Other platforms (tests/test_platforms.py): zig cc -target x86_64-windows-gnu (LoadLibrary,
 * binaries/win64/NAME.dll) or aarch64-linux-gnu.2.17 (binaries/aarch64-linux/NAME.so, the FMI 3.0
 * name: FMI 2.0 has none for aarch64).
 */
#define _POSIX_C_SOURCE 200809L
#if defined(_WIN32)
#include <windows.h>
#define dlopen(path, flags) ((void *)LoadLibraryA(path))
#define dlsym(lib, name) ((void *)GetProcAddress((HMODULE)(lib), (name)))
#define dlclose(lib) FreeLibrary((HMODULE)(lib))
#define dlerror() "LoadLibrary failed"
#define strtok_r strtok_s
#define HOST_BINARIES "win64"
#define HOST_EXT ".dll"
#else
#include <dlfcn.h>
#if defined(__aarch64__)
#define HOST_BINARIES "aarch64-linux"
#else
#define HOST_BINARIES "linux64"
#endif
#define HOST_EXT ".so"
#endif
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_FMUS 8
#define MAX_ITEMS 512

typedef struct {
    char role[64];
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_int;
    fmi2SetBooleanTYPE *set_bool;
    fmi2SetStringTYPE *set_string;
    fmi2GetRealTYPE *get_real;
    fmi2GetIntegerTYPE *get_int;
    fmi2GetBooleanTYPE *get_bool;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    long period;
    /* every Real / Integer+Boolean output this host reads, and its latest value */
    fmi2ValueReference rvr[MAX_ITEMS], ivr[MAX_ITEMS], bvr[MAX_ITEMS];
    fmi2Real rval[MAX_ITEMS];
    fmi2Integer ival[MAX_ITEMS];
    fmi2Boolean bval[MAX_ITEMS];
    size_t nr, ni, nb;
} Fmu;

typedef struct {
    int from, to;
    fmi2ValueReference from_vr, to_vr;
    char type;
} Conn;

typedef struct {
    int fmu;
    char phase[8];
    char type;
    fmi2ValueReference vr;
    char *value;
} Start;

typedef struct {
    int fmu;
    char type;
    fmi2ValueReference vr;
} Column;

static Fmu fmus[MAX_FMUS];
static int n_fmus;
static Conn conns[MAX_ITEMS];
static int n_conns;
static Start starts[MAX_ITEMS];
static int n_starts;
static Column cols[MAX_ITEMS];
static int n_cols;
static int order[MAX_FMUS], n_order;
static int jacobi;
static long long tick_ns, n_ticks;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    va_start(args, message);
    fprintf(stderr, "LOG %s %d %s: ", instance ? instance : "?", (int)status,
            category ? category : "");
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static int fail(const char *what, const char *role, fmi2Status st) {
    fprintf(stderr, "error: %s of '%s' returned status %d\n", what, role, (int)st);
    return 1;
}

static int find(const char *role) {
    int k;
    for (k = 0; k < n_fmus; ++k)
        if (strcmp(fmus[k].role, role) == 0) return k;
    fprintf(stderr, "error: unknown role '%s'\n", role);
    exit(2);
}

static void unescape(char *s) {
    char *o = s;
    for (; *s; ++s) {
        if (*s == '\\' && s[1]) {
            ++s;
            *o++ = *s == 'n' ? '\n' : *s == 't' ? '\t' : *s;
        } else {
            *o++ = *s;
        }
    }
    *o = '\0';
}

/* the output slot of (fmu, type, vr), added on first use */
static void *slot(Fmu *f, char type, fmi2ValueReference vr) {
    size_t k;
    switch (type) {
    case 'R':
        for (k = 0; k < f->nr; ++k) if (f->rvr[k] == vr) return &f->rval[k];
        f->rvr[f->nr] = vr;
        return &f->rval[f->nr++];
    case 'I':
        for (k = 0; k < f->ni; ++k) if (f->ivr[k] == vr) return &f->ival[k];
        f->ivr[f->ni] = vr;
        return &f->ival[f->ni++];
    default:
        for (k = 0; k < f->nb; ++k) if (f->bvr[k] == vr) return &f->bval[k];
        f->bvr[f->nb] = vr;
        return &f->bval[f->nb++];
    }
}

#define LOAD(field, type, name)                                                  \
    do {                                                                         \
        f->field = (type)dlsym(f->lib, name);                                    \
        if (!f->field) {                                                         \
            fprintf(stderr, "error: %s not in %s\n", name, path);                \
            return 1;                                                            \
        }                                                                        \
    } while (0)

static int load(Fmu *f, const char *dir, const char *model, const char *guid) {
    char path[4096], resources[4200];
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    snprintf(path, sizeof path, "%s/binaries/" HOST_BINARIES "/%s" HOST_EXT, dir, model);
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "error: cannot load %s: %s\n", path, dlerror());
        return 1;
    }
    LOAD(instantiate, fmi2InstantiateTYPE *, "fmi2Instantiate");
    LOAD(setup, fmi2SetupExperimentTYPE *, "fmi2SetupExperiment");
    LOAD(enter, fmi2EnterInitializationModeTYPE *, "fmi2EnterInitializationMode");
    LOAD(exit_init, fmi2ExitInitializationModeTYPE *, "fmi2ExitInitializationMode");
    LOAD(set_real, fmi2SetRealTYPE *, "fmi2SetReal");
    LOAD(set_int, fmi2SetIntegerTYPE *, "fmi2SetInteger");
    LOAD(set_bool, fmi2SetBooleanTYPE *, "fmi2SetBoolean");
    LOAD(set_string, fmi2SetStringTYPE *, "fmi2SetString");
    LOAD(get_real, fmi2GetRealTYPE *, "fmi2GetReal");
    LOAD(get_int, fmi2GetIntegerTYPE *, "fmi2GetInteger");
    LOAD(get_bool, fmi2GetBooleanTYPE *, "fmi2GetBoolean");
    LOAD(do_step, fmi2DoStepTYPE *, "fmi2DoStep");
    LOAD(terminate, fmi2TerminateTYPE *, "fmi2Terminate");
    LOAD(free_instance, fmi2FreeInstanceTYPE *, "fmi2FreeInstance");
    f->c = f->instantiate(f->role, fmi2CoSimulation, guid, resources, &cb, fmi2False, fmi2True);
    if (!f->c) {
        fprintf(stderr, "error: fmi2Instantiate of '%s' returned NULL\n", f->role);
        return 1;
    }
    return 0;
}

static int get_outputs(Fmu *f) {
    fmi2Status st;
    if (f->nr && (st = f->get_real(f->c, f->rvr, f->nr, f->rval)) > fmi2Warning)
        return fail("fmi2GetReal", f->role, st);
    if (f->ni && (st = f->get_int(f->c, f->ivr, f->ni, f->ival)) > fmi2Warning)
        return fail("fmi2GetInteger", f->role, st);
    if (f->nb && (st = f->get_bool(f->c, f->bvr, f->nb, f->bval)) > fmi2Warning)
        return fail("fmi2GetBoolean", f->role, st);
    return 0;
}

static int set_inputs(int to) {
    int k;
    fmi2Status st;
    for (k = 0; k < n_conns; ++k) {
        Conn *c = &conns[k];
        Fmu *src = &fmus[c->from], *dst = &fmus[c->to];
        if (c->to != to) continue;
        if (c->type == 'R') {
            fmi2Real v = *(fmi2Real *)slot(src, 'R', c->from_vr);
            st = dst->set_real(dst->c, &c->to_vr, 1, &v);
        } else if (c->type == 'I') {
            fmi2Integer v = *(fmi2Integer *)slot(src, 'I', c->from_vr);
            st = dst->set_int(dst->c, &c->to_vr, 1, &v);
        } else {
            fmi2Boolean v = *(fmi2Boolean *)slot(src, 'B', c->from_vr);
            st = dst->set_bool(dst->c, &c->to_vr, 1, &v);
        }
        if (st > fmi2Warning) return fail("set inputs", dst->role, st);
    }
    return 0;
}

static int apply_starts(const char *phase) {
    int k;
    fmi2Status st = fmi2OK;
    for (k = 0; k < n_starts; ++k) {
        Start *s = &starts[k];
        Fmu *f = &fmus[s->fmu];
        if (strcmp(s->phase, phase) != 0) continue;
        if (s->type == 'R') {
            fmi2Real v = strtod(s->value, NULL);
            st = f->set_real(f->c, &s->vr, 1, &v);
        } else if (s->type == 'I' || s->type == 'B') {
            fmi2Integer v = (fmi2Integer)strtol(s->value, NULL, 10);
            st = s->type == 'I' ? f->set_int(f->c, &s->vr, 1, &v) : f->set_bool(f->c, &s->vr, 1, &v);
        } else {
            fmi2String v = s->value;
            st = f->set_string(f->c, &s->vr, 1, &v);
        }
        if (st > fmi2Warning) return fail("start value", f->role, st);
    }
    return 0;
}

static void print_row(double t) {
    int k;
    printf("%.17g", t);
    for (k = 0; k < n_cols; ++k) {
        Fmu *f = &fmus[cols[k].fmu];
        void *p = slot(f, cols[k].type, cols[k].vr);
        if (cols[k].type == 'R') printf(",%.17g", *(fmi2Real *)p);
        else if (cols[k].type == 'I') printf(",%d", (int)*(fmi2Integer *)p);
        else printf(",%d", *(fmi2Boolean *)p ? 1 : 0);
    }
    putchar('\n');
}

static int read_system(const char *path) {
    FILE *in = fopen(path, "r");
    char line[65536];
    if (!in) return 2;
    while (fgets(line, sizeof line, in)) {
        char *f[8] = {0}, *save = NULL;
        int n = 0;
        line[strcspn(line, "\n")] = '\0';
        if (!line[0]) continue;
        /* at most 6 tab-separated fields; the last keeps the rest of the line */
        f[n++] = strtok_r(line, "\t", &save);
        while (n < 6 && (f[n] = strtok_r(NULL, n == 5 ? "" : "\t", &save))) ++n;
        if (strcmp(f[0], "fmu") == 0 && n >= 5) {
            Fmu *x = &fmus[n_fmus++];
            snprintf(x->role, sizeof x->role, "%s", f[1]);
            x->period = 1;
            if (load(x, f[2], f[3], f[4]) != 0) return 1;
        } else if (strcmp(f[0], "start") == 0 && n >= 5) {
            Start *s = &starts[n_starts++];
            s->fmu = find(f[1]);
            snprintf(s->phase, sizeof s->phase, "%s", f[2]);
            s->type = f[3][0];
            s->vr = (fmi2ValueReference)strtoul(f[4], NULL, 10);
            s->value = strdup(n > 5 && f[5] ? f[5] : "");
            unescape(s->value);
        } else if (strcmp(f[0], "conn") == 0 && n == 6) {
            Conn *c = &conns[n_conns++];
            c->from = find(f[1]);
            c->from_vr = (fmi2ValueReference)strtoul(f[2], NULL, 10);
            c->to = find(f[3]);
            c->to_vr = (fmi2ValueReference)strtoul(f[4], NULL, 10);
            c->type = f[5][0];
            slot(&fmus[c->from], c->type, c->from_vr);
        } else if (strcmp(f[0], "order") == 0) {
            int k;
            for (k = 1; k < n; ++k) {
                char *r, *s2 = NULL;
                for (r = strtok_r(f[k], "\t", &s2); r; r = strtok_r(NULL, "\t", &s2))
                    order[n_order++] = find(r);
            }
        } else if (strcmp(f[0], "scheme") == 0 && n == 2) {
            jacobi = strcmp(f[1], "jacobi") == 0;
        } else if (strcmp(f[0], "period") == 0 && n == 3) {
            fmus[find(f[1])].period = strtol(f[2], NULL, 10);
        } else if (strcmp(f[0], "run") == 0 && n == 3) {
            tick_ns = strtoll(f[1], NULL, 10);
            n_ticks = strtoll(f[2], NULL, 10);
        } else if (strcmp(f[0], "out") == 0 && n == 4) {
            Column *c = &cols[n_cols++];
            c->fmu = find(f[1]);
            c->type = f[2][0];
            c->vr = (fmi2ValueReference)strtoul(f[3], NULL, 10);
            slot(&fmus[c->fmu], c->type, c->vr);
        } else {
            fprintf(stderr, "error: bad line '%s'\n", f[0]);
            fclose(in);
            return 2;
        }
    }
    fclose(in);
    return 0;
}

static int fly(void) {
    int j, k;
    long long tick;
    fmi2Status st;
    for (k = 0; k < n_fmus; ++k)
        if ((st = fmus[k].setup(fmus[k].c, fmi2False, 0.0, 0.0, fmi2False, 0.0)) > fmi2Warning)
            return fail("fmi2SetupExperiment", fmus[k].role, st);
    if (apply_starts("inst")) return 1;
    for (k = 0; k < n_fmus; ++k)
        if ((st = fmus[k].enter(fmus[k].c)) > fmi2Warning)
            return fail("fmi2EnterInitializationMode", fmus[k].role, st);
    if (apply_starts("init")) return 1;
    for (k = 0; k < n_fmus; ++k) { /* init_passes: one pass per component */
        for (j = 0; j < n_order; ++j) if (get_outputs(&fmus[order[j]])) return 1;
        for (j = 0; j < n_order; ++j) if (set_inputs(order[j])) return 1;
    }
    for (k = 0; k < n_fmus; ++k)
        if ((st = fmus[k].exit_init(fmus[k].c)) > fmi2Warning)
            return fail("fmi2ExitInitializationMode", fmus[k].role, st);
    for (j = 0; j < n_order; ++j) if (get_outputs(&fmus[order[j]])) return 1;
    print_row(0.0);
    for (tick = 0; tick < n_ticks; ++tick) {
        double t = (double)(tick * tick_ns) / 1e9;
        for (j = 0; j < n_order; ++j) {
            Fmu *f = &fmus[order[j]];
            if (tick % f->period) continue;
            if (set_inputs(order[j])) return 1;
            if (!jacobi) {
                double h = (double)(f->period * tick_ns) / 1e9;
                if ((st = f->do_step(f->c, t, h, fmi2True)) > fmi2Warning)
                    return fail("fmi2DoStep", f->role, st);
                if (get_outputs(f)) return 1;
            }
        }
        if (jacobi) {
            for (j = 0; j < n_order; ++j) {
                Fmu *f = &fmus[order[j]];
                double h = (double)(f->period * tick_ns) / 1e9;
                if (tick % f->period) continue;
                if ((st = f->do_step(f->c, t, h, fmi2True)) > fmi2Warning)
                    return fail("fmi2DoStep", f->role, st);
            }
            for (j = 0; j < n_order; ++j)
                if (tick % fmus[order[j]].period == 0 && get_outputs(&fmus[order[j]])) return 1;
        }
        print_row((double)((tick + 1) * tick_ns) / 1e9);
    }
    for (k = 0; k < n_fmus; ++k)
        if ((st = fmus[k].terminate(fmus[k].c)) > fmi2Warning)
            return fail("fmi2Terminate", fmus[k].role, st);
    return 0;
}

int main(int argc, char **argv) {
    int rc, k;
    if (argc != 2) {
        fprintf(stderr, "usage: %s SYSTEM_FILE\n", argv[0]);
        return 2;
    }
    rc = read_system(argv[1]);
    if (rc == 0) rc = fly();
    for (k = 0; k < n_fmus; ++k) {
        if (fmus[k].c) fmus[k].free_instance(fmus[k].c);
        if (fmus[k].lib) dlclose(fmus[k].lib);
    }
    for (k = 0; k < n_starts; ++k) free(starts[k].value);
    fflush(stdout);
    return rc;
}
