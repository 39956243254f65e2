/* mavloop.c: the tick loop of mavigc.cosim.engine in C (issue 24).
 *
 * The engine loads the FMUs, instantiates and initialises them (fmpy), resolves every
 * call once (function pointers, value-reference arrays, where each input is read in the
 * shared output buffers) and then hands ticks [k0, k1) to mav_loop: per tick the due
 * components in order (Gauss-Seidel: set inputs, doStep, get outputs, each in turn;
 * Jacobi: every set, every doStep, every get), the row recorded, the stop conditions
 * (mavigc.cosim.result.StopChecker: the same comparisons, holds and order) and the
 * finiteness of every Real output checked. It is the Python loop of engine.py, call for
 * call and value for value (tests/test_master_engine.py holds the two equal); it only
 * copies values, so the rows are the FMUs' own bits.
 *
 * Time t_k = (double)(k * tick_ns) / 1e9: an exact int64 product, one IEEE division,
 * which is what Python's k * tick_ns / 10**9 gives for these magnitudes. FMI 2.0 and 3.0
 * components mix (fmi3: the nValues argument, Booleans as C bool, DoStep's four answers).
 *
 * Returns at the first of: k1 reached (MAV_DONE), a stop condition (MAV_STOP, L->hit), a
 * non-finite Real output (MAV_NONFINITE), a call that returned Discard, Error, Fatal, or
 * Warning with stop_on_warning (MAV_FAIL: L->fail_unit, fail_what, fail_status), an FMI
 * 3.0 terminateSimulation (MAV_TERMINATE); *k_out is the tick count reached (rows 0..k
 * are written). The engine calls it in chunks of ticks so a deferred Ctrl-C, the
 * progress bar and Python's signal handlers run between two chunks.
 *
 * Build: cc -O2 -std=c99 -fPIC -shared mavloop.c -o mavloop.so (mavigc.cosim.cloop). */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define MAV_LOOP_ABI 2

enum { MAV_DONE = 0, MAV_STOP = 1, MAV_NONFINITE = 2, MAV_FAIL = 3, MAV_TERMINATE = 4 };
enum { KIND_REAL = 0, KIND_INT = 1, KIND_BOOL = 2 };
enum { WHAT_SET = 0, WHAT_STEP = 1, WHAT_GET = 2 };

typedef int (*rw2_fn)(void *c, const unsigned int *vr, size_t n, void *val);
typedef int (*rw3_fn)(void *c, const unsigned int *vr, size_t n, void *val, size_t nval);
typedef int (*step2_fn)(void *c, double t, double h, int noset);
typedef int (*step3_fn)(void *c, double t, double h, bool noset, bool *event, bool *term,
                        bool *early, double *last);

typedef struct {
    void *fn;                /* fmi2Get/Set<Type> or fmi3Get/Set<Type> */
    const unsigned int *vr;  /* value references */
    int64_t n;               /* how many */
    int32_t kind;            /* KIND_REAL (double), KIND_INT, KIND_BOOL */
    int32_t off;             /* gets: first slot in rbuf (Real) or ibuf (Integer, Boolean) */
    const int32_t *src;      /* sets: per value, its slot in rbuf (Real) or ibuf */
    void *val;               /* the call's value array: double[n], int32[n], or bool[n] */
} MavCall;

typedef struct {
    void *comp;
    void *do_step;
    double h;                /* the component's step [s] */
    int32_t fmi3;
    int32_t n_sets, n_gets;
    int32_t worst;           /* worst status seen (Warning when it continues) */
    MavCall sets[3], gets[3];
} MavUnit;

typedef struct {
    int32_t n_units;
    int32_t jacobi;
    MavUnit *units;
    int32_t hyper;                 /* schedule rows: the lcm of the periods */
    const int32_t *sched_start;    /* hyper + 1 offsets into sched_idx */
    const int32_t *sched_idx;      /* the due units of each row, in order */
    int64_t tick_ns;
    double *rbuf;                  /* the latest Real outputs */
    int32_t *ibuf;                 /* the latest Integer and Boolean outputs */
    int32_t nr, ni;
    double *rows_r;                /* recorded rows: (n_rows, nr) and (n_rows, ni) */
    int32_t *rows_i;
    int32_t record;                /* 0: only row 0 is kept (the latest) */
    int32_t n_stops;
    const int32_t *stop_kind;      /* 0: rbuf, 1: ibuf */
    const int32_t *stop_idx;
    const int32_t *stop_op;        /* 0 <, 1 <=, 2 >, 3 >=, 4 != 0 ("true") */
    const double *stop_value;
    const int64_t *stop_hold;      /* fires when held > hold ticks */
    int64_t *stop_held;
    int32_t check_finite;
    int32_t stop_on_warning;
    int32_t hit;                   /* out: the stop condition that fired */
    int32_t fail_unit, fail_what, fail_status;   /* out: the failing call */
    int64_t row_base;              /* the tick of rows_r's row 0 (a spooled run's buffer) */
} MavLoop;

int mav_loop_abi(void) { return MAV_LOOP_ABI; }

static int call_get(MavUnit *u, MavCall *c, double *rbuf, int32_t *ibuf) {
    int st;
    int64_t i;
    if (c->kind == KIND_REAL) {
        double *dst = rbuf + c->off;
        st = u->fmi3 ? ((rw3_fn)c->fn)(u->comp, c->vr, (size_t)c->n, dst, (size_t)c->n)
                     : ((rw2_fn)c->fn)(u->comp, c->vr, (size_t)c->n, dst);
    } else if (u->fmi3 && c->kind == KIND_BOOL) {
        bool *tmp = (bool *)c->val;
        st = ((rw3_fn)c->fn)(u->comp, c->vr, (size_t)c->n, tmp, (size_t)c->n);
        for (i = 0; i < c->n; ++i) ibuf[c->off + i] = tmp[i];
    } else {
        int32_t *dst = ibuf + c->off;
        st = u->fmi3 ? ((rw3_fn)c->fn)(u->comp, c->vr, (size_t)c->n, dst, (size_t)c->n)
                     : ((rw2_fn)c->fn)(u->comp, c->vr, (size_t)c->n, dst);
    }
    return st;
}

static int call_set(MavUnit *u, MavCall *c, const double *rbuf, const int32_t *ibuf) {
    int64_t i;
    if (c->kind == KIND_REAL) {
        double *v = (double *)c->val;
        for (i = 0; i < c->n; ++i) v[i] = rbuf[c->src[i]];
    } else if (u->fmi3 && c->kind == KIND_BOOL) {
        bool *v = (bool *)c->val;
        for (i = 0; i < c->n; ++i) v[i] = ibuf[c->src[i]] != 0;
    } else {
        int32_t *v = (int32_t *)c->val;
        for (i = 0; i < c->n; ++i) v[i] = ibuf[c->src[i]];
    }
    return u->fmi3 ? ((rw3_fn)c->fn)(u->comp, c->vr, (size_t)c->n, c->val, (size_t)c->n)
                   : ((rw2_fn)c->fn)(u->comp, c->vr, (size_t)c->n, c->val);
}

/* a status other than OK: 0 to go on (a Warning, unless it stops), else MAV_FAIL */
static int status(MavLoop *L, int unit, int what, int st) {
    MavUnit *u = &L->units[unit];
    if (st > u->worst) u->worst = st;
    if (st == 1 && !L->stop_on_warning) return 0;
    L->fail_unit = unit;
    L->fail_what = what;
    L->fail_status = st;
    return MAV_FAIL;
}

static int do_step(MavLoop *L, int unit, double t) {
    MavUnit *u = &L->units[unit];
    int st;
    if (u->fmi3) {
        bool event = false, term = false, early = false;
        double last = 0.0;
        st = ((step3_fn)u->do_step)(u->comp, t, u->h, true, &event, &term, &early, &last);
        if (term && st <= 1) {
            if (st > u->worst) u->worst = st;
            L->fail_unit = unit;
            L->fail_what = WHAT_STEP;
            L->fail_status = st;
            return MAV_TERMINATE;
        }
    } else {
        st = ((step2_fn)u->do_step)(u->comp, t, u->h, 1);
    }
    return st ? status(L, unit, WHAT_STEP, st) : 0;
}

static int sets(MavLoop *L, int unit) {
    MavUnit *u = &L->units[unit];
    int j, st, rc;
    for (j = 0; j < u->n_sets; ++j)
        if ((st = call_set(u, &u->sets[j], L->rbuf, L->ibuf)) && (rc = status(L, unit, WHAT_SET, st)))
            return rc;
    return 0;
}

static int gets(MavLoop *L, int unit) {
    MavUnit *u = &L->units[unit];
    int j, st, rc;
    for (j = 0; j < u->n_gets; ++j)
        if ((st = call_get(u, &u->gets[j], L->rbuf, L->ibuf)) && (rc = status(L, unit, WHAT_GET, st)))
            return rc;
    return 0;
}

/* StopChecker.check: the first condition that fires after its hold, else -1 */
static int check_stops(MavLoop *L) {
    int j;
    for (j = 0; j < L->n_stops; ++j) {
        double x = L->stop_kind[j] ? (double)L->ibuf[L->stop_idx[j]] : L->rbuf[L->stop_idx[j]];
        double v = L->stop_value[j];
        int on;
        switch (L->stop_op[j]) {
        case 0: on = x < v; break;
        case 1: on = x <= v; break;
        case 2: on = x > v; break;
        case 3: on = x >= v; break;
        default: on = x != 0.0; break;
        }
        if (on) {
            if (++L->stop_held[j] > L->stop_hold[j]) return j;
        } else {
            L->stop_held[j] = 0;
        }
    }
    return -1;
}

static int all_finite(const MavLoop *L) {
    int32_t i;
    for (i = 0; i < L->nr; ++i)
        if (!isfinite(L->rbuf[i])) return 0;
    return 1;
}

int mav_loop(MavLoop *L, int64_t k0, int64_t k1, int64_t *k_out) {
    int64_t k = k0;
    int rc = MAV_DONE;
    while (k < k1) {
        double t = (double)(k * L->tick_ns) / 1e9;
        int32_t row = (int32_t)(k % L->hyper);
        int32_t a = L->sched_start[row], b = L->sched_start[row + 1], j;
        if (L->jacobi) {
            for (j = a; j < b; ++j) if ((rc = sets(L, L->sched_idx[j]))) goto out;
            for (j = a; j < b; ++j) if ((rc = do_step(L, L->sched_idx[j], t))) goto out;
            for (j = a; j < b; ++j) if ((rc = gets(L, L->sched_idx[j]))) goto out;
        } else {
            for (j = a; j < b; ++j) {
                int32_t u = L->sched_idx[j];
                if ((rc = sets(L, u)) || (rc = do_step(L, u, t)) || (rc = gets(L, u))) goto out;
            }
        }
        ++k;
        {
            int64_t r = L->record ? k - L->row_base : 0;
            memcpy(L->rows_r + r * L->nr, L->rbuf, (size_t)L->nr * sizeof(double));
            memcpy(L->rows_i + r * L->ni, L->ibuf, (size_t)L->ni * sizeof(int32_t));
        }
        if (L->n_stops && (L->hit = check_stops(L)) >= 0) { rc = MAV_STOP; break; }
        if (L->check_finite && !all_finite(L)) { rc = MAV_NONFINITE; break; }
    }
out:
    *k_out = k;
    return rc;
}
