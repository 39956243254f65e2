/* baseline_model.c: the BaselineController's sampled law in C (the model hooks of
 * mavfmu.h): conventional separated guidance and control, PN or L1 guidance to a bank
 * command, the bank through the rudder with a yaw damper, TECS-like energy control.
 *
 * Reference, held to it bit for bit by tests/test_native_baseline.py:
 *   baseline/stepper.py  configure (the guidance choice; param_file), _initial, _output,
 *                        _step (law.step at every SampleClock instant on the 0.02 s grid)
 *   baseline/law.py      initial, output, step, _shaped_altitude, _clip, _integrate,
 *                        _bank_command, pn_acceleration, l1_acceleration,
 *                        yaw_damper_signal
 * The law's parameters are the packaged baseline/data/baseline.toml, loaded and validated
 * by baseline.params at build time and compiled in (BaselineController_gen.c,
 * baseline/native.py: BL_P with the Python's field names, make_law's derived constants,
 * the initial state, the law's input and state slots, the guidance choices, G0, pi, the
 * period); param_file other than "" is refused at initialisation (the pythonfmu
 * BaselineController reads other files).
 *
 * Arithmetic: the Python law runs on Python floats, every operation IEEE double in the
 * order written; this file does the same operations in the same order (each Python
 * expression written as the same C expression: C's precedence and left-to-right
 * associativity of + - * / are Python's), compiled without contraction, so the commands
 * are the Python law's bit for bit. The math functions are the C library's that Python's
 * math calls (sin, cos, asin, atan), except math.hypot, whose CPython algorithm is
 * reproduced (py_hypot, the shell's mavfmu_math.c; the C library's hypot differs
 * from it in the last bit).
 */

typedef struct {
    /* configuration (baseline.law.Law: the guidance; the rest is compiled in) */
    int32_t l1; /* 1: L1 path following, 0: PN to the waypoint */
    /* state (baseline.law.LawState slots) */
    double x[BL_NS];
} BlData;

#define MODEL_DATA_TYPE BlData
#define BD(m) ((BlData *)(m)->md)

/* ------------------------------------------------------------------ configuration */
/* baseline.stepper.configure: the guidance (one of GUIDANCE_CHOICES, its message), then
 * the parameter file (compiled in: only "" flies) */
static int model_configure(MavInstance *m) {
    char rep[600];
    int k, found = 0;
    for (k = 0; k < BL_N_GUIDANCE; ++k)
        if (strcmp(V_guidance, BL_GUIDANCE[k]) == 0) found = 1;
    if (!found) {
        mav_str_repr(V_guidance, rep, sizeof rep);
        return mav_fail(m, "BaselineParamError", "parameter 'guidance' must be one of %s, "
                                                 "got %s", BL_GUIDANCE_REPR, rep);
    }
    if (V_param_file[0]) {
        mav_str_repr(V_param_file, rep, sizeof rep);
        return mav_fail(m, "ParameterError", "parameter 'param_file' = %s: the native "
                                             "BaselineController flies the law parameters "
                                             "compiled into it (the packaged %s); for another "
                                             "parameter file use the pythonfmu "
                                             "BaselineController", rep, BL_PARAM_FILE);
    }
    BD(m)->l1 = strcmp(V_guidance, BL_GUIDANCE_L1) == 0;
    return 0;
}

/* baseline.law.initial (generated: BL_X0) */
static void model_initial(MavInstance *m, double t0) {
    (void)t0;
    memcpy(BD(m)->x, BL_X0, sizeof BL_X0);
}

/* baseline.law.output: the held command */
static void model_output(MavInstance *m, double t) {
    (void)t;
    V_elevator_cmd = BD(m)->x[BL_S_ELEVATOR];
    V_rudder_cmd = BD(m)->x[BL_S_RUDDER];
    V_thrust_cmd = BD(m)->x[BL_S_THRUST];
}

/* ------------------------------------------------------------------ the law */
/* baseline.law.pn_acceleration: N Va0^2 d / max(r_a, r0)^2 */
static double bl_pn_acceleration(double d, double range_) {
    const double r0 = BL_P.reference_range;
    double r = (range_ == range_ && fabs(range_) != INFINITY) ? range_ : r0;
    r = r > r0 ? r : r0;
    return BL_PN_GAIN * d / (r * r);
}

/* baseline.law.l1_acceleration: the acceleration, *eta_out the eta kept; -1 where
 * Python's math.cos raises (an infinite angle) */
static int bl_l1_acceleration(MavInstance *m, double cross_track, double chi_err, double rho,
                              double range_, double ground_speed, double last_eta,
                              double *a_out, double *eta_out) {
    const BlParams *p = &BL_P;
    const double vg = ground_speed > p->ground_speed_min ? ground_speed : p->ground_speed_min;
    double l1 = p->l1_damping * p->l1_period * vg / BL_PI, to_go, eta, s, e, limit;
    l1 = l1 > p->l1_min ? l1 : p->l1_min;
    if (isinf(rho + chi_err)) return mav_fail(m, "ValueError", "math domain error");
    to_go = range_ * cos(rho + chi_err); /* along the leg, to the waypoint */
    if (to_go < -vg * p->l1_past_time) {
        eta = rho; /* well past the waypoint: fly to it */
    } else {
        s = -cross_track / l1;
        s = s < BL_SIN_CAPTURE ? s : BL_SIN_CAPTURE;
        s = s > -BL_SIN_CAPTURE ? s : -BL_SIN_CAPTURE;
        eta = asin(s) - chi_err;
    }
    limit = 0.9 * BL_PI; /* ArduPilot's _prevent_indecision */
    if (fabs(eta) > limit && fabs(last_eta) > limit && eta * last_eta < 0.0) eta = last_eta;
    e = eta < 0.5 * BL_PI ? eta : 0.5 * BL_PI;
    e = e > -0.5 * BL_PI ? e : -0.5 * BL_PI;
    *a_out = BL_K_L1 * vg * vg / l1 * sin(e);
    *eta_out = eta;
    return 0;
}

/* baseline.law.yaw_damper_signal: r - (g / Va) sin(phi) cos(theta) - its trim */
static double bl_yaw_damper_signal(double r, double phi, double theta, double airspeed) {
    const double va = airspeed > BL_P.airspeed_min ? airspeed : BL_P.airspeed_min;
    return r - BL_G0 / va * sin(phi) * cos(theta) - BL_P.yaw_damper_trim;
}

/* baseline.law._bank_command: guidance, clip about the trim bank, rate limit */
static int bl_bank_command(MavInstance *m, int l1, const double *u, const double *x,
                           double *phi_out, double *eta_out) {
    const BlParams *p = &BL_P;
    double eta = x[BL_S_LAST_ETA], phi, a = 0.0, lo, hi, last, rate;
    if (l1) {
        const double vg = py_hypot(u[BL_IN_GPS_V_NORTH], u[BL_IN_GPS_V_EAST]);
        if (bl_l1_acceleration(m, u[BL_IN_CROSS_TRACK], u[BL_IN_TRACK_ANGLE_ERROR],
                               u[BL_IN_RHO], u[BL_IN_RANGE], vg, eta, &a, &eta) != 0)
            return -1;
        phi = p->phi_trim + atan(a / BL_G0);
    } else {
        const double mode = u[BL_IN_MODE];
        if (mode == 1.0) {
            phi = u[BL_IN_PHI_REF];
        } else if (mode == 0.0) {
            phi = p->phi_trim + atan(bl_pn_acceleration(u[BL_IN_MISS_DISTANCE],
                                                        u[BL_IN_RANGE]) / BL_G0);
        } else {
            return mav_fail(m, "ModeError", "input 'mode' must be 0 (IGC) or 1 (roll-hold), "
                                            "got %.0f", mode);
        }
    }
    lo = p->phi_trim - p->phi_max;
    hi = p->phi_trim + p->phi_max;
    phi = phi < lo ? lo : (phi > hi ? hi : phi);
    last = x[BL_S_PHI_CMD];
    if (last != last) last = u[BL_IN_PHI]; /* the first sample: from the bank flown */
    rate = p->bank_rate_max * BL_DT;
    if (rate > 0.0)
        phi = phi < last - rate ? last - rate : (phi > last + rate ? last + rate : phi);
    *phi_out = phi;
    *eta_out = eta;
    return 0;
}

/* baseline.law._shaped_altitude: h_c towards h_ref at most climb_rate_max (from h), and
 * the error h_c - h clipped to +-h_error_max */
static void bl_shaped_altitude(double h_c, double h, double h_ref, double *h_new,
                               double *e_out) {
    const BlParams *p = &BL_P;
    double move, e;
    if (h_c != h_c) h_c = h;
    move = h_ref - h_c;
    if (p->climb_rate_max > 0.0) {
        const double mm = p->climb_rate_max * BL_DT;
        move = move < -mm ? -mm : (move > mm ? mm : move);
    }
    h_c = h_c + move;
    e = h_c - h;
    if (p->h_error_max > 0.0)
        e = e < -p->h_error_max ? -p->h_error_max : (e > p->h_error_max ? p->h_error_max : e);
    *h_new = h_c;
    *e_out = e;
}

/* baseline.law._clip: v clipped to [lo, hi], a NaN passes through */
static double bl_clip(double v, double lo, double hi) {
    v = (v > lo || v != v) ? v : lo;
    return (v < hi || v != v) ? v : hi;
}

/* baseline.law._integrate: conditional integration */
static double bl_integrate(double z, double e, double dt, double raw, double lo, double hi) {
    if ((raw >= hi && e > 0.0) || (raw <= lo && e < 0.0)) return z;
    return z + dt * e;
}

/* baseline.law.step: one sample with the inputs u, the next state into out (x is not
 * changed; out may not be x); 0, or -1 after mav_fail */
static int bl_step(MavInstance *m, int l1, const double *x, const double *u, double *out) {
    const BlParams *p = &BL_P;
    const double dt = BL_DT, va = u[BL_IN_AIRSPEED];
    double h_c, e_h, e_v, e_e, thrust_raw, thrust, theta_dev, theta_c, elev_dev, lpf;
    double elev_raw, phi_c = 0.0, eta = 0.0, e_phi, yd, rud_raw, int_v;
    int held;
    /* energy: throttle holds the altitude (total energy), pitch the airspeed */
    bl_shaped_altitude(x[BL_S_H_CMD], u[BL_IN_H], u[BL_IN_H_REF], &h_c, &e_h);
    e_v = p->airspeed - va;
    e_e = e_h + (p->airspeed * p->airspeed - va * va) / (2.0 * BL_G0);
    thrust_raw = p->thrust_trim + p->k_energy * e_e + p->k_energy_i * x[BL_S_INT_ENERGY];
    thrust = bl_clip(thrust_raw, p->thrust_min, p->thrust_max);
    theta_dev = -(p->k_speed * e_v + p->k_speed_i * x[BL_S_INT_SPEED]);
    theta_dev = bl_clip(theta_dev, -p->theta_c_max, p->theta_c_max);
    theta_c = p->theta_trim + theta_dev;
    elev_dev = (p->k_theta * (u[BL_IN_THETA] - theta_c) + p->k_q * u[BL_IN_Q] +
                p->k_mix * (thrust - p->thrust_trim));
    lpf = (1.0 - BL_ALPHA) * x[BL_S_ELEVATOR_LPF] + BL_ALPHA * elev_dev;
    elev_raw = p->elevator_trim + lpf;
    /* lateral: guidance -> bank command -> rudder, with the yaw damper */
    if (bl_bank_command(m, l1, u, x, &phi_c, &eta) != 0) return -1;
    e_phi = phi_c - u[BL_IN_PHI];
    yd = bl_yaw_damper_signal(u[BL_IN_R], u[BL_IN_PHI], u[BL_IN_THETA], va);
    rud_raw = (p->rudder_trim + p->k_phi * e_phi + p->k_phi_i * x[BL_S_INT_PHI] -
               p->k_yaw * yd);
    /* integrals (conditional): the speed integral lowers theta_c, i.e. raises the elevator */
    held = theta_dev <= -p->theta_c_max || theta_dev >= p->theta_c_max;
    int_v = held ? x[BL_S_INT_SPEED]
                 : bl_integrate(x[BL_S_INT_SPEED], e_v, dt, elev_raw, p->elevator_min,
                                p->elevator_max);
    out[BL_S_ELEVATOR] = bl_clip(elev_raw, p->elevator_min, p->elevator_max);
    out[BL_S_RUDDER] = bl_clip(rud_raw, p->rudder_min, p->rudder_max);
    out[BL_S_THRUST] = thrust;
    out[BL_S_INT_PHI] = bl_integrate(x[BL_S_INT_PHI], e_phi, dt, rud_raw, p->rudder_min,
                                     p->rudder_max);
    out[BL_S_INT_SPEED] = int_v;
    out[BL_S_INT_ENERGY] = bl_integrate(x[BL_S_INT_ENERGY], e_e, dt, thrust_raw,
                                        p->thrust_min, p->thrust_max);
    out[BL_S_ELEVATOR_LPF] = lpf;
    out[BL_S_H_CMD] = h_c;
    out[BL_S_PHI_CMD] = phi_c;
    out[BL_S_LAST_ETA] = eta;
    return 0;
}

/* baseline.stepper._step: law.step at every sample instant k * 0.02 s in [t, t + dt),
 * the inputs held; a failed sample leaves the state of before (as the stepper) */
static int model_step(MavInstance *m, double t, double dt) {
    BlData *bd = BD(m);
    double lo = ceil(t / BL_PERIOD - BL_CLOCK_RTOL);
    double hi = ceil((t + dt) / BL_PERIOD - BL_CLOCK_RTOL), u[BL_N_INPUTS], x[BL_NS];
    int64_t k;
    if (!(hi - lo <= 1e9))
        return mav_fail(m, "ValueError", "dt = %s s holds more than 1e9 sample instants",
                        mav_repr(dt, (char[40]){0}));
    if (hi <= lo) return 0;
    bl_inputs(m, u);
    memcpy(x, bd->x, sizeof x);
    for (k = (int64_t)lo; k < (int64_t)hi; ++k) {
        double next[BL_NS];
        if (bl_step(m, bd->l1, x, u, next) != 0) return -1;
        memcpy(x, next, sizeof x);
    }
    memcpy(bd->x, x, sizeof x);
    model_output(m, t + dt);
    return 0;
}

static void model_save(const MavInstance *m, MavBuf *b) { mav_put(b, m->md, sizeof(BlData)); }

static int model_load(MavInstance *m, MavReader *r) {
    mav_get(r, m->md, sizeof(BlData));
    return (r->bad || (BD(m)->l1 != 0 && BD(m)->l1 != 1)) ? -1 : 0;
}

static void model_release(MavInstance *m) { (void)m; }
