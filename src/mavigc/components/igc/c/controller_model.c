/* controller_model.c: the IgcController's sampled, stateful law in C (the model hooks of
 * mavfmu.h).
 *
 * Reference, held to it by tests/test_native_controller.py:
 *   controller/stepper.py  configure (the law options' checks), _initial, _step
 *                          (law.step at every SampleClock instant on the 0.02 s grid)
 *   controller/law.py      initial, step (bumpless transfer), _shaped_altitude,
 *                          scaled_miss_distance, _raw: U = U_trim [+ u_ff dphi]
 *                          (range_scaling, rollhold_feedforward: the paper's forms off)
 *                          [+ u_c h_rate] + F (Y - Y_trim - R), saturated
 * The gains are the packaged gain files, loaded and validated by igc.gains at build
 * time and compiled in (IgcController_gen.c, igc.native: the arrays of each
 * GainFile with its climb feed-forward, the reference range r0, the law's input and state
 * slot numbers, the period); gain_file / rollhold_gain_file other than "" are refused at
 * initialisation (the pythonfmu IgcController reads them).
 *
 * Arithmetic: the Python law runs on Python floats, every operation IEEE double in the
 * order written (Python's min/max and numpy's minimum/maximum with their NaN and
 * signed-zero rules, CPython's float ** on the C library's pow, F (Y - Y_trim) summed over
 * j in order from zero); this file does the same operations in the same order, compiled
 * without contraction, so the commands are the Python law's bit for bit
 * (tests/test_native_controller.py).
 */

typedef struct {
    /* configuration (igc.law.LawParams' options) */
    double climb_rate_max; /* [m/s] */
    double h_error_max;    /* [m] */
    double transfer_time;  /* [s] */
    int range_scaling;        /* y_d = d (r0/max(r_a, r0))^2 (0: y_d = d) */
    int rollhold_feedforward; /* roll-hold through the steady turn (0: phi_ref on phi) */
    /* state (igc.law.LawState slots) */
    double x[CTL_NS];
} CtlData;

#define MODEL_DATA_TYPE CtlData
#define CD(m) ((CtlData *)(m)->md)

/* Python's max(a, b) and min(a, b): the first unless the second compares greater (less) */
static double ctl_py_max(double a, double b) { return b > a ? b : a; }
static double ctl_py_min(double a, double b) { return b < a ? b : a; }

/* numpy's maximum(a, b) and minimum(a, b) on doubles: NaN propagates; otherwise b unless
 * a is strictly greater (less) */
static double ctl_np_maximum(double a, double b) { return (a > b || isnan(a)) ? a : b; }
static double ctl_np_minimum(double a, double b) { return (a < b || isnan(a)) ? a : b; }

/* igc.stepper.configure: the gain files (compiled in), the law options */
static int model_configure(MavInstance *m) {
    static const char *const names[3] = {"climb_rate_max", "h_error_max", "transfer_time"};
    double values[3];
    char b[40];
    int k;
    if (V_gain_file[0] || V_rollhold_gain_file[0]) {
        const char *name = V_gain_file[0] ? "gain_file" : "rollhold_gain_file";
        const char *value = V_gain_file[0] ? V_gain_file : V_rollhold_gain_file;
        char rep[600];
        mav_str_repr(value, rep, sizeof rep);
        return mav_fail(m, "ParameterError", "parameter '%s' = %s: the native IgcController "
                                             "flies the gains compiled into it (the packaged "
                                             "%s and %s); for another gain file use the "
                                             "pythonfmu IgcController", name, rep,
                        CTL_IGC_FILE, CTL_ROLLHOLD_FILE);
    }
    values[0] = V_climb_rate_max;
    values[1] = V_h_error_max;
    values[2] = V_transfer_time;
    for (k = 0; k < 3; ++k)
        if (!(isfinite(values[k]) && values[k] >= 0.0))
            return mav_fail(m, "ParameterError", "parameter '%s' must be a finite number >= 0, "
                                                 "got %s", names[k], mav_repr(values[k], b));
    CD(m)->climb_rate_max = values[0];
    CD(m)->h_error_max = values[1];
    CD(m)->transfer_time = values[2];
    CD(m)->range_scaling = V_range_scaling != MAV_FALSE;
    CD(m)->rollhold_feedforward = V_rollhold_feedforward != MAV_FALSE;
    return 0;
}

/* igc.law.initial: the held command is the IGC operating-point trim, nothing shaped
 * or switched yet */
static void model_initial(MavInstance *m, double t0) {
    double *x = CD(m)->x;
    int k;
    (void)t0;
    for (k = 0; k < CTL_NS; ++k) x[k] = NAN;
    memcpy(x, CTL_GAINS[0].u_trim, 3 * sizeof *x);
    x[CTL_S_OFFSET_E] = x[CTL_S_OFFSET_R] = x[CTL_S_OFFSET_T] = 0.0;
    x[CTL_S_T_SWITCH] = -INFINITY;
    x[CTL_S_H_RATE] = 0.0;
}

/* igc.law.output: the held command */
static void model_output(MavInstance *m, double t) {
    (void)t;
    V_elevator_cmd = CD(m)->x[0];
    V_rudder_cmd = CD(m)->x[1];
    V_thrust_cmd = CD(m)->x[2];
}

/* igc.law.scaled_miss_distance: y_d = d (r0 / max(r_a, r0))^2 */
static double ctl_scaled_miss_distance(double d, double r_a, double r0) {
    if (!(isfinite(r0) && isfinite(r_a))) return d;
    return d * py_pow(r0 / ctl_py_max(r_a, r0), 2.0);
}

/* igc.law._shaped_altitude: h_new, its rate and the altitude the law feeds back */
static void ctl_shaped_altitude(const CtlData *cd, double h, double h_ref, double dt,
                                double *h_new, double *h_rate, double *h_law) {
    double h_c = cd->x[CTL_S_H_CMD], move, e;
    const double rmax = cd->climb_rate_max;
    int first = !isfinite(h_c);
    if (first) h_c = h;
    move = h_ref - h_c;
    const int limited = 0.0 < rmax && rmax < INFINITY;
    if (limited) move = ctl_py_min(ctl_py_max(move, -rmax * dt), rmax * dt);
    *h_new = h_c + move;
    e = cd->h_error_max;
    *h_law = (0.0 < e && e < INFINITY) ? ctl_py_min(ctl_py_max(*h_new, h - e), h + e) : *h_new;
    *h_rate = (limited && !first) ? move / dt : 0.0; /* no feed-forward when unshaped */
}

/* igc.law._raw: the unsaturated command of the current mode's law, and its gain */
static int ctl_raw(MavInstance *m, const double *u, double h_c, double h_rate, double y_d,
                   double va, double raw[3], const CtlGain **gain) {
    double y[CTL_NY], dy[CTL_NY], cmd[3], h_err, dphi;
    const CtlGain *g;
    int i, j, roll;
    const double mode = u[CTL_MODE];
    if (mode != 0.0 && mode != 1.0)
        return mav_fail(m, "ModeError", "input 'mode' must be 0 (IGC) or 1 (roll-hold), got %g",
                        mode);
    roll = mode == 1.0;
    g = &CTL_GAINS[roll];
    for (j = 0; j < CTL_D; ++j) y[j] = u[j]; /* the measured Y before y_d */
    y[CTL_D] = y_d;
#if CTL_NY == 8
    if (!isfinite(va))
        return mav_fail(m, "InputError", "the gain has eight outputs (airspeed) but the input "
                                         "'airspeed' is not finite");
    y[CTL_NY - 1] = va;
#else
    (void)va;
#endif
    for (j = 0; j < CTL_NY; ++j) dy[j] = y[j] - g->y_trim[j];
    h_err = y[CTL_H] - h_c;
    for (i = 0; i < 3; ++i) cmd[i] = g->u_trim[i];
    if (roll) {
        dphi = u[CTL_PHI_REF] - g->y_trim[CTL_PHI];
        if (CD(m)->rollhold_feedforward) {
            for (j = 0; j < CTL_NY; ++j) dy[j] = dy[j] - g->ff_y[j] * dphi;
            for (i = 0; i < 3; ++i) cmd[i] = cmd[i] + g->ff_u[i] * dphi;
        } else { /* the paper's form: the roll reference on phi alone */
            dy[CTL_PHI] = dy[CTL_PHI] - dphi;
        }
        dy[CTL_D] = 0.0;
    }
    if (h_rate != 0.0 && g->has_climb) {
        for (j = 0; j < CTL_NY; ++j) dy[j] = dy[j] - g->climb_y[j] * h_rate;
        for (i = 0; i < 3; ++i) cmd[i] = cmd[i] + g->climb_u[i] * h_rate;
    }
    dy[CTL_H] = h_err;
    for (i = 0; i < 3; ++i) {
        double acc = 0.0;
        for (j = 0; j < CTL_NY; ++j) acc += g->F[i][j] * dy[j];
        raw[i] = cmd[i] + acc;
    }
    *gain = g;
    return 0;
}

/* igc.law.step: one sample at time t, the state x updated in place */
static int ctl_step(MavInstance *m, double t, const double *u, double dt) {
    CtlData *cd = CD(m);
    double *x = cd->x, out[CTL_NS], raw[3], h_new, h_rate, h_law, y_d, w, mode, phi_ref, wp;
    const double T = cd->transfer_time;
    const CtlGain *g = &CTL_GAINS[0]; /* ctl_raw sets it */
    int i, switched;
    ctl_shaped_altitude(cd, u[CTL_H], u[CTL_H_REF], dt, &h_new, &h_rate, &h_law);
    /* LawParams.scaling_range: the gain's r0, NaN with range_scaling off */
    y_d = ctl_scaled_miss_distance(u[CTL_D], u[CTL_RANGE], cd->range_scaling ? CTL_R0 : NAN);
    if (ctl_raw(m, u, h_law, h_rate, y_d, u[CTL_VA], raw, &g) != 0) return -1;
    memcpy(out, x, sizeof out);
    mode = u[CTL_MODE];
    phi_ref = u[CTL_PHI_REF];
    wp = u[CTL_WP];
    /* a switch: the first sample, a mode change, a new waypoint, a new roll reference */
    switched = !isfinite(x[CTL_S_LAST_MODE]) || mode != x[CTL_S_LAST_MODE] ||
               phi_ref != x[CTL_S_LAST_PHI_REF] || wp != x[CTL_S_LAST_WP];
    if (switched && T > 0.0) {
        for (i = 0; i < 3; ++i) out[CTL_S_OFFSET_E + i] = x[i] - raw[i]; /* bumpless */
        out[CTL_S_T_SWITCH] = t;
    }
    w = T > 0.0 ? ctl_py_max(0.0, 1.0 - (t - out[CTL_S_T_SWITCH]) / T) : 0.0;
    for (i = 0; i < 3; ++i) { /* np.minimum(np.maximum(cmd, u_min), u_max) */
        double cmd = raw[i] + w * out[CTL_S_OFFSET_E + i];
        out[i] = ctl_np_minimum(ctl_np_maximum(cmd, g->u_min[i]), g->u_max[i]);
    }
    out[CTL_S_H_CMD] = h_new;
    out[CTL_S_H_RATE] = h_rate;
    out[CTL_S_LAST_MODE] = mode;
    out[CTL_S_LAST_WP] = wp;
    out[CTL_S_LAST_PHI_REF] = phi_ref;
    memcpy(x, out, sizeof out);
    return 0;
}

/* igc.stepper._step: law.step at every sample instant k * 0.02 s in [t, t + dt),
 * the inputs held */
static int model_step(MavInstance *m, double t, double dt) {
    double lo = ceil(t / CTL_PERIOD - CTL_CLOCK_RTOL);
    double hi = ceil((t + dt) / CTL_PERIOD - CTL_CLOCK_RTOL), u[CTL_N_INPUTS], x0[CTL_NS];
    int64_t k;
    if (!(hi - lo <= 1e9))
        return mav_fail(m, "ValueError", "dt = %s s holds more than 1e9 sample instants",
                        mav_repr(dt, (char[40]){0}));
    if (hi <= lo) return 0;
    ctl_inputs(m, u);
    memcpy(x0, CD(m)->x, sizeof x0);
    for (k = (int64_t)lo; k < (int64_t)hi; ++k)
        if (ctl_step(m, (double)k * CTL_PERIOD, u, CTL_PERIOD) != 0) {
            memcpy(CD(m)->x, x0, sizeof x0); /* as the stepper: the state of before */
            return -1;
        }
    model_output(m, t + dt);
    return 0;
}

static void model_save(const MavInstance *m, MavBuf *b) { mav_put(b, m->md, sizeof(CtlData)); }

static int model_load(MavInstance *m, MavReader *r) {
    mav_get(r, m->md, sizeof(CtlData));
    return r->bad ? -1 : 0;
}

static void model_release(MavInstance *m) { (void)m; }
