/* supervisor_model.c: the WaypointSupervisor (Algorithm I with its documented extensions)
 * in C (the model hooks of mavfmu.h).
 *
 * Reference, held to it bit for bit by tests/test_native_supervisor.py:
 *   supervisor/stepper.py    configure, _initial, _output (held), _step (SampleClock)
 *   supervisor/algorithm.py  guidance_geometry, wrap_pi, is_feasible, _uses_course,
 *                            course_estimate, _track_fix (the crab at a new GPS fix),
 *                            initial_state, update (STEP I-IV, reach first, feasibility
 *                            always, rho hysteresis, the missed-waypoint tracker armed on
 *                            closing or in IGC mode, the roll-hold extension, statuses per
 *                            waypoint, the leg start, the propagated reach, the disc
 *                            feasibility, the tight roll-hold bank), feasibility_clearance,
 *                            propagated_range, tight_bank, leg_geometry, output (course,
 *                            h_ref, cross_track, track_angle_error)
 *   supervisor/params.py     parse_waypoints ("n,e" or "n,e,h"), SupervisorParams' checks
 *   mavigc.fmi/component.py      SampleClock.ticks
 * Python's float() and math.hypot are reproduced (py_float, py_hypot: CPython's algorithms),
 * the rest are the C library's functions Python's math calls.
 * Generated (WaypointSupervisor_gen.c, supervisor.native): the event and mode codes, the
 * choices of on_missed / reach_check / chi_source / feasibility / missed_arming /
 * feasibility_sin / reach_position / feasibility_target, MIN_COURSE_SPEED, pi and the
 * clock's tolerance.
 */

typedef struct {
    double north, east;
    double altitude; /* [m], NaN: none (h_ref_default) */
} SupWaypoint;

typedef struct {
    /* configuration (supervisor.params.SupervisorParams) */
    SupWaypoint *wp;
    int32_t n_wp;
    double r_t, R_min, phi_r, rho_switch, missed_margin, sample_period, rho_hysteresis;
    double h_ref_default, R_rollhold, rollhold_margin, airspeed, propagation_max;
    int32_t missed_samples, advance_on_missed, reach_any, chi_course, feasibility_always;
    int32_t arming_closing, rollhold_extend, feasibility_signed, reach_propagated;
    int32_t feasibility_disc, rollhold_tight;
    /* state (supervisor.algorithm.SupervisorState) */
    int32_t waypoint_index, mode, mission_complete, n_reached, n_infeasible, n_missed;
    int32_t last_event, n_increase, armed, extending;
    double last_event_time, range_prev, range_min, range_max, crab;
    double fix_north, fix_east, fix_v_north, fix_v_east;
    double leg_north, leg_east; /* start of the current leg [m] */
    double seen_north, seen_east, seen_time; /* the GPS position last seen, when [m, m, s] */
    int32_t tight; /* roll-hold banks at the R_min limit (latched) */
    int32_t *statuses; /* n_wp: 0 pending, then the Event of the waypoint */
} SupData;

#define MODEL_DATA_TYPE SupData
#define SD(m) ((SupData *)(m)->md)

/* ------------------------------------------------------------------ Python's numerics */
/* py_hypot: CPython's math.hypot, in the shell's mavfmu_math.c */

/* Python's float(text) for ASCII text: optional surrounding whitespace, a sign, decimal
 * digits with single underscores between digits, a fraction, an exponent, or
 * inf/infinity/nan (any case). 0 and *x, or -1 (Python raises ValueError). Python also
 * reads non-ASCII decimal digits and spaces; this reader refuses them. */
static int py_float(const char *s, double *x) {
    char buf[512];
    size_t n = 0;
    const char *p = s, *end;
    int digits = 0, prev_us = 0;
    while (*p == ' ' || (*p >= '\t' && *p <= '\r') || (*p >= 0x1c && *p <= 0x1f)) ++p;
    end = p + strlen(p);
    while (end > p && (end[-1] == ' ' || (end[-1] >= '\t' && end[-1] <= '\r') ||
                       (end[-1] >= 0x1c && end[-1] <= 0x1f)))
        --end;
    if ((size_t)(end - p) >= sizeof buf) return -1;
    if (p < end && (*p == '+' || *p == '-')) buf[n++] = *p++;
    {
        const char *w = p;
        size_t len = (size_t)(end - w);
        static const char *const words[3] = {"inf", "infinity", "nan"};
        int k;
        for (k = 0; k < 3; ++k) {
            size_t j;
            if (len != strlen(words[k])) continue;
            for (j = 0; j < len; ++j)
                if ((w[j] | 0x20) != words[k][j]) break;
            if (j == len) {
                *x = k < 2 ? (buf[0] == '-' ? -INFINITY : INFINITY) : NAN;
                return 0;
            }
        }
    }
#define SUP_DIGITS(required)                                                  \
    do {                                                                      \
        int any_ = 0;                                                         \
        prev_us = 0;                                                          \
        while (p < end && ((*p >= '0' && *p <= '9') || *p == '_')) {          \
            if (*p == '_') {                                                  \
                if (!any_ || prev_us) return -1;                              \
                prev_us = 1;                                                  \
            } else {                                                          \
                buf[n++] = *p;                                                \
                any_ = 1;                                                     \
                prev_us = 0;                                                  \
                ++digits;                                                     \
            }                                                                 \
            ++p;                                                              \
        }                                                                     \
        if (prev_us || ((required) && !any_)) return -1;                      \
    } while (0)
    SUP_DIGITS(0);
    if (p < end && *p == '.') {
        buf[n++] = *p++;
        if (p < end && *p == '_') return -1;
        SUP_DIGITS(0);
    }
    if (!digits) return -1;
    if (p < end && (*p == 'e' || *p == 'E')) {
        buf[n++] = *p++;
        if (p < end && (*p == '+' || *p == '-')) buf[n++] = *p++;
        SUP_DIGITS(1);
    }
#undef SUP_DIGITS
    if (p != end) return -1;
    buf[n] = '\0';
    *x = strtod(buf, NULL); /* correctly rounded, as Python's float() */
    return 0;
}

/* Python's repr() of the str s[0:n], for messages */
static void sup_str_repr(const char *s, size_t n, char *out, size_t cap) {
    char *tmp = (char *)malloc(n + 1);
    if (!tmp) {
        snprintf(out, cap, "'...'");
        return;
    }
    memcpy(tmp, s, n);
    tmp[n] = '\0';
    mav_str_repr(tmp, out, cap);
    free(tmp);
}

/* ------------------------------------------------------------------ parameters */
static int sup_wp_error(MavInstance *m, int position, const char *entry, size_t n,
                        const char *fmt, ...) {
    char reason[600], rep[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(reason, sizeof reason, fmt, ap);
    va_end(ap);
    if (position <= 0)
        return mav_fail(m, "WaypointParseError", "parameter 'waypoints': %s; expected "
                                                 "'north,east;north,east;...' in metres (NED)",
                        reason);
    sup_str_repr(entry, n, rep, sizeof rep);
    return mav_fail(m, "WaypointParseError", "parameter 'waypoints' entry %d (%s): %s; "
                                             "expected 'north,east;north,east;...' in metres "
                                             "(NED)", position, rep, reason);
}

static int sup_is_space(char c) {
    return c == ' ' || (c >= '\t' && c <= '\r') || (c >= 0x1c && c <= 0x1f);
}

/* [a, b) without surrounding whitespace (Python's str.strip() on ASCII) */
static void sup_strip(const char **a, const char **b) {
    while (*a < *b && sup_is_space(**a)) ++*a;
    while (*b > *a && sup_is_space((*b)[-1])) --*b;
}

/* supervisor.params.parse_waypoints */
static int sup_parse_waypoints(MavInstance *m, const char *text, SupWaypoint **out,
                               int32_t *count) {
    static const char *const what[3] = {"north", "east", "altitude"};
    const char *a = text, *b = text + strlen(text), *p;
    SupWaypoint *wp = NULL;
    int32_t n = 0, cap = 0;
    int position = 0;
    *out = NULL;
    *count = 0;
    sup_strip(&a, &b);
    if (b > a && b[-1] == ';') --b;
    {
        const char *x = a, *y = b;
        sup_strip(&x, &y);
        if (x == y) return sup_wp_error(m, 0, NULL, 0, "the waypoint list is empty");
    }
    for (p = a;; ) {
        const char *q = p, *ea, *eb, *r, *fa[3], *fb[3];
        char field[512];
        double v[3];
        int k, parts = 1;
        while (q < b && *q != ';') ++q;
        ++position;
        ea = p;
        eb = q;
        sup_strip(&ea, &eb);
        if (ea == eb) {
            free(wp);
            return sup_wp_error(m, position, p, (size_t)(q - p), "empty entry");
        }
        fa[0] = ea; /* field k is [fa[k], fb[k]) */
        for (r = ea; r < eb; ++r)
            if (*r == ',') {
                if (parts <= 2) {
                    fb[parts - 1] = r;
                    fa[parts] = r + 1;
                }
                ++parts;
            }
        if (parts != 2 && parts != 3) {
            free(wp);
            return sup_wp_error(m, position, ea, (size_t)(eb - ea), "needs 2 comma-separated "
                                "numbers (north,east) or 3 (north,east,altitude), got %d",
                                parts);
        }
        fb[parts - 1] = eb;
        v[2] = NAN;
        for (k = 0; k < parts; ++k) {
            const char *sa = fa[k], *sb = fb[k];
            char rep[300];
            size_t len = (size_t)(fb[k] - fa[k]);
            if (len >= sizeof field) len = sizeof field - 1;
            memcpy(field, fa[k], len);
            field[len] = '\0';
            sup_strip(&sa, &sb);
            sup_str_repr(sa, (size_t)(sb - sa), rep, sizeof rep);
            if (py_float(field, &v[k]) != 0) {
                free(wp);
                return sup_wp_error(m, position, ea, (size_t)(eb - ea), "%s %s is not a number",
                                    what[k], rep);
            }
            if (!isfinite(v[k])) {
                free(wp);
                return sup_wp_error(m, position, ea, (size_t)(eb - ea), "%s %s is not finite",
                                    what[k], rep);
            }
        }
        if (n > 0 && wp[n - 1].north == v[0] && wp[n - 1].east == v[1]) {
            free(wp);
            return sup_wp_error(m, position, ea, (size_t)(eb - ea), "duplicates entry %d "
                                "(zero-length leg)", position - 1);
        }
        if (n == cap) {
            SupWaypoint *more;
            cap = cap ? 2 * cap : 16;
            more = (SupWaypoint *)realloc(wp, (size_t)cap * sizeof *wp);
            if (!more) {
                free(wp);
                return mav_fail(m, "MemoryError", "waypoints");
            }
            wp = more;
        }
        wp[n].north = v[0];
        wp[n].east = v[1];
        wp[n].altitude = v[2];
        ++n;
        if (q >= b) break;
        p = q + 1;
    }
    *out = wp;
    *count = n;
    return 0;
}

/* the index of `value` among the n `choices`, or -1 */
static int sup_choice(const char *value, const char *const *choices, int n) {
    int k;
    for (k = 0; k < n; ++k)
        if (strcmp(value, choices[k]) == 0) return k;
    return -1;
}

/* supervisor.stepper.configure + SupervisorParams.__post_init__ (its checks in its order) */
static int model_configure(MavInstance *m) {
    SupData *d = SD(m), c;
    char b[40], b2[40], rep[300];
    int k;
#define SUP_STRING(name, CHOICES) {#name, V_##name, SUP_##CHOICES, SUP_##CHOICES##_REPR}
    const struct {
        const char *name;
        double value;
    } reals[] = {
        {"r_t", V_r_t},
        {"R_min", V_R_min},
        {"phi_r", V_phi_r},
        {"rho_switch", V_rho_switch},
        {"missed_margin", V_missed_margin},
        {"sample_period", V_sample_period},
        {"rho_hysteresis", V_rho_hysteresis},
        {"h_ref_default", V_h_ref_default},
        {"R_rollhold", V_R_rollhold},
        {"rollhold_margin", V_rollhold_margin},
        {"airspeed", V_airspeed},
        {"propagation_max", V_propagation_max},
    };
    const struct {
        const char *name, *value;
        const char *const *choices;
        const char *choices_repr;
    } strings[] = {
        SUP_STRING(chi_source, CHI_SOURCE),
        SUP_STRING(feasibility, FEASIBILITY),
        SUP_STRING(missed_arming, MISSED_ARMING),
        SUP_STRING(feasibility_sin, FEASIBILITY_SIN),
        SUP_STRING(reach_position, REACH_POSITION),
        SUP_STRING(feasibility_target, FEASIBILITY_TARGET),
        SUP_STRING(on_missed, ON_MISSED),
        SUP_STRING(reach_check, REACH_CHECK),
    };
#undef SUP_STRING
    memset(&c, 0, sizeof c);
    if (sup_parse_waypoints(m, V_waypoints, &c.wp, &c.n_wp) != 0) return -1;
#define SUP_FAIL(...)                                            \
    do {                                                         \
        free(c.wp);                                              \
        return mav_fail(m, "SupervisorParamError", __VA_ARGS__); \
    } while (0)
    for (k = 0; k < (int)(sizeof reals / sizeof reals[0]); ++k)
        if (!isfinite(reals[k].value))
            SUP_FAIL("%s: must be a finite number, got %s", reals[k].name,
                     mav_repr(reals[k].value, b));
    for (k = 0; k < 6; ++k) /* r_t, R_min, phi_r, sample_period */
        if ((k < 3 || k == 5) && reals[k].value <= 0.0)
            SUP_FAIL("%s: must be > 0, got %s", reals[k].name, mav_repr(reals[k].value, b));
    if (!(0.0 < V_rho_switch && V_rho_switch < SUP_PI))
        SUP_FAIL("rho_switch: must be in (0, pi) rad, got %s", mav_repr(V_rho_switch, b));
    if (V_R_rollhold < 0.0 || V_rollhold_margin < 0.0 || V_airspeed <= 0.0) {
        char b3[40];
        SUP_FAIL("R_rollhold and rollhold_margin must be >= 0 m and airspeed > 0 m/s, got "
                 "%s, %s, %s", mav_repr(V_R_rollhold, b), mav_repr(V_rollhold_margin, b2),
                 mav_repr(V_airspeed, b3));
    }
    if (V_propagation_max < 0.0)
        SUP_FAIL("propagation_max: must be >= 0 s, got %s", mav_repr(V_propagation_max, b));
    if (!(0.0 <= V_rho_hysteresis && V_rho_hysteresis < SUP_PI - V_rho_switch))
        SUP_FAIL("rho_hysteresis: must be in [0, pi - rho_switch) rad, got %s",
                 mav_repr(V_rho_hysteresis, b));
    for (k = 0; k < 6; ++k)
        if (sup_choice(strings[k].value, strings[k].choices, 2) < 0) {
            sup_str_repr(strings[k].value, strlen(strings[k].value), rep, sizeof rep);
            SUP_FAIL("%s: must be one of %s, got %s", strings[k].name, strings[k].choices_repr,
                     rep);
        }
    if (V_missed_margin < 0.0)
        SUP_FAIL("missed_margin: must be >= 0, got %s", mav_repr(V_missed_margin, b));
    if (V_missed_samples < 1)
        SUP_FAIL("missed_samples: must be an integer >= 1, got %d", (int)V_missed_samples);
    for (k = 6; k < 8; ++k)
        if (sup_choice(strings[k].value, strings[k].choices, 2) < 0) {
            sup_str_repr(strings[k].value, strlen(strings[k].value), rep, sizeof rep);
            SUP_FAIL("%s: must be one of %s, got %s", strings[k].name, strings[k].choices_repr,
                     rep);
        }
#undef SUP_FAIL
    c.statuses = (int32_t *)calloc((size_t)c.n_wp, sizeof *c.statuses);
    if (!c.statuses) {
        free(c.wp);
        return mav_fail(m, "MemoryError", "waypoints");
    }
    c.r_t = V_r_t;
    c.R_min = V_R_min;
    c.phi_r = V_phi_r;
    c.rho_switch = V_rho_switch;
    c.missed_margin = V_missed_margin;
    c.sample_period = V_sample_period;
    c.rho_hysteresis = V_rho_hysteresis;
    c.h_ref_default = V_h_ref_default;
    /* SupervisorParams: R_rollhold = 0 is derived, min_turn_radius(airspeed, phi_r) */
    c.R_rollhold = (V_R_rollhold == 0.0 && 0.0 < V_phi_r && V_phi_r < SUP_PI / 2)
                       ? V_airspeed * V_airspeed / (SUP_G0 * tan(V_phi_r)) : V_R_rollhold;
    c.rollhold_margin = V_rollhold_margin;
    c.airspeed = V_airspeed;
    c.propagation_max = V_propagation_max;
    c.missed_samples = V_missed_samples;
    c.advance_on_missed = strcmp(V_on_missed, SUP_ON_MISSED_ADVANCE) == 0;
    c.reach_any = strcmp(V_reach_check, SUP_REACH_ANY) == 0;
    c.chi_course = strcmp(V_chi_source, SUP_CHI_COURSE) == 0;
    c.feasibility_always = strcmp(V_feasibility, SUP_FEASIBILITY_ALWAYS) == 0;
    c.arming_closing = strcmp(V_missed_arming, SUP_ARMING_CLOSING) == 0;
    c.rollhold_extend = V_rollhold_extend != MAV_FALSE;
    c.feasibility_signed = strcmp(V_feasibility_sin, SUP_FEASIBILITY_SIGNED) == 0;
    c.reach_propagated = strcmp(V_reach_position, SUP_REACH_PROPAGATED) == 0;
    c.feasibility_disc = strcmp(V_feasibility_target, SUP_FEASIBILITY_DISC) == 0;
    c.rollhold_tight = V_rollhold_tight != MAV_FALSE;
    free(d->wp);
    free(d->statuses);
    *d = c; /* the state is set by model_initial */
    return 0;
}

/* ------------------------------------------------------------------ Algorithm I */
typedef struct {
    double sigma, rho, range, miss_distance;
} SupGeometry;

/* algorithm.wrap_pi: to (-pi, pi] */
static double sup_wrap_pi(double angle) {
    double w = remainder(angle, 2.0 * SUP_PI);
    return w <= -SUP_PI ? SUP_PI : w;
}

/* algorithm.guidance_geometry */
static SupGeometry sup_geometry(double north, double east, double chi, SupWaypoint wp) {
    SupGeometry g;
    double dn = wp.north - north, de = wp.east - east;
    g.sigma = atan2(dn, de);
    g.rho = sup_wrap_pi(0.5 * SUP_PI - (chi + g.sigma));
    g.range = py_hypot(dn, de);
    g.miss_distance = g.range * sin(g.rho);
    return g;
}

/* algorithm.leg_geometry: cross-track [m] and track-angle error [rad] on the leg from
 * (leg_north, leg_east) to wp; a zero-length leg takes the line of sight */
static void sup_leg(double north, double east, double chi, double leg_north, double leg_east,
                    SupWaypoint wp, double *cross, double *track) {
    const double ln = wp.north - leg_north, le = wp.east - leg_east;
    const double length = py_hypot(ln, le);
    double bearing;
    if (length > 0.0) {
        *cross = (ln * (east - leg_east) - le * (north - leg_north)) / length;
        bearing = atan2(le, ln);
    } else {
        *cross = 0.0;
        bearing = atan2(wp.east - east, wp.north - north);
    }
    *track = sup_wrap_pi(chi - bearing);
}

/* algorithm._uses_course: chi_source "course" and a finite GPS velocity */
static int sup_uses_course(const MavInstance *m) {
    return SD(m)->chi_course && isfinite(V_gps_v_north) && isfinite(V_gps_v_east);
}

/* algorithm.course_estimate: psi + crab with the GPS course, else psi */
static double sup_course(const MavInstance *m) {
    return sup_uses_course(m) ? sup_wrap_pi(V_psi + SD(m)->crab) : V_psi;
}

/* algorithm._track_fix: a new GPS fix (any of its four numbers changed) gives the crab */
static void sup_track_fix(MavInstance *m) {
    SupData *d = SD(m);
    if (!sup_uses_course(m)) return;
    if (V_gps_north == d->fix_north && V_gps_east == d->fix_east &&
        V_gps_v_north == d->fix_v_north && V_gps_v_east == d->fix_v_east)
        return;
    d->fix_north = V_gps_north;
    d->fix_east = V_gps_east;
    d->fix_v_north = V_gps_v_north;
    d->fix_v_east = V_gps_v_east;
    if (py_hypot(V_gps_v_north, V_gps_v_east) >= SUP_MIN_COURSE_SPEED)
        d->crab = sup_wrap_pi(atan2(V_gps_v_east, V_gps_v_north) - V_psi);
}

/* algorithm._track_position: a new GPS position and the sample time it was seen */
static void sup_track_position(MavInstance *m, double t) {
    SupData *d = SD(m);
    if (!(V_gps_north == d->seen_north && V_gps_east == d->seen_east)) {
        d->seen_north = V_gps_north;
        d->seen_east = V_gps_east;
        d->seen_time = t;
    }
}

/* algorithm.propagated_range: r_a of the fix propagated to t with its ground velocity,
 * once past its closest approach; +inf while closing, or unused, or too old */
static double sup_propagated_range(const MavInstance *m, double t, SupWaypoint wp) {
    const SupData *d = SD(m);
    const double age = t - d->seen_time;
    double dn, de;
    if (!d->reach_propagated || !(age <= d->propagation_max) ||
        !(isfinite(V_gps_v_north) && isfinite(V_gps_v_east)))
        return INFINITY;
    dn = wp.north - (V_gps_north + V_gps_v_north * age);
    de = wp.east - (V_gps_east + V_gps_v_east * age);
    if (dn * V_gps_v_north + de * V_gps_v_east > 0.0) return INFINITY; /* still closing */
    return py_hypot(dn, de);
}

/* algorithm.feasibility_clearance: > 0 feasible (r_disc 0: eq. rcons4 on the point) */
static double sup_clearance(double range, double rho, double R_min, int signed_, double r_disc) {
    double s = sin(rho), gap2;
    s = signed_ ? s : fabs(s);
    if (r_disc <= 0.0) return range - 2.0 * R_min * s;
    if (R_min <= r_disc) return INFINITY;
    gap2 = range * range + R_min * R_min - 2.0 * range * R_min * s;
    return sqrt(gap2 < 0.0 ? 0.0 : gap2) - (R_min - r_disc);
}

/* algorithm.tight_bank: atan(airspeed^2 / (g R_min)), at least phi_r */
static double sup_tight_bank(const SupData *d) {
    const double bank = atan(d->airspeed * d->airspeed / (SUP_G0 * d->R_min));
    return bank > d->phi_r ? bank : d->phi_r;
}

/* algorithm.initial_state(params, u) */
static void model_initial(MavInstance *m, double t0) {
    SupData *d = SD(m);
    SupGeometry g;
    (void)t0;
    d->waypoint_index = 0;
    d->mission_complete = d->n_reached = d->n_infeasible = d->n_missed = 0;
    d->last_event = SUP_EVENT_NONE;
    d->last_event_time = NAN;
    d->range_prev = NAN;
    d->range_min = INFINITY;
    d->n_increase = d->armed = d->extending = 0;
    d->range_max = -INFINITY;
    d->crab = 0.0;
    d->fix_north = d->fix_east = d->fix_v_north = d->fix_v_east = NAN;
    if (d->n_wp > 0) memset(d->statuses, 0, (size_t)d->n_wp * sizeof *d->statuses);
    d->seen_north = d->seen_east = d->seen_time = NAN;
    d->tight = 0;
    d->leg_north = V_gps_north; /* the first leg starts where the mission does */
    d->leg_east = V_gps_east;
    sup_track_fix(m);
    g = sup_geometry(V_gps_north, V_gps_east, sup_course(m), d->wp[0]);
    d->mode = fabs(g.rho) > d->rho_switch ? SUP_MODE_ROLL_HOLD : SUP_MODE_IGC;
}

/* algorithm.output */
static void model_output(MavInstance *m, double t) {
    SupData *d = SD(m);
    const double chi = sup_course(m);
    const SupWaypoint wp = d->wp[d->waypoint_index];
    SupGeometry g = sup_geometry(V_gps_north, V_gps_east, chi, wp);
    (void)t;
    V_miss_distance = g.miss_distance;
    V_rho = g.rho;
    V_range = g.range;
    V_mode = d->mode;
    V_phi_ref = (d->mission_complete || d->mode == SUP_MODE_IGC || d->extending)
                    ? 0.0 : copysign(d->tight ? sup_tight_bank(d) : d->phi_r, g.rho);
    V_waypoint_index = d->waypoint_index;
    V_mission_complete = d->mission_complete ? MAV_TRUE : MAV_FALSE;
    V_n_reached = d->n_reached;
    V_n_infeasible = d->n_infeasible;
    V_n_missed = d->n_missed;
    V_last_event = d->last_event;
    V_course = chi;
    V_h_ref = isfinite(wp.altitude) ? wp.altitude : d->h_ref_default;
    sup_leg(V_gps_north, V_gps_east, chi, d->leg_north, d->leg_east, wp, &V_cross_track,
            &V_track_angle_error);
}

static const char *const SUP_EVENT_NAMES[4] = {"none", "reached", "infeasible", "missed"};

/* algorithm._event */
static void sup_event(MavInstance *m, int event, double t) {
    SupData *d = SD(m);
    if (event == SUP_EVENT_REACHED) ++d->n_reached;
    else if (event == SUP_EVENT_INFEASIBLE) ++d->n_infeasible;
    else ++d->n_missed;
    d->last_event = event;
    d->last_event_time = t;
    if (0 <= d->waypoint_index && d->waypoint_index < d->n_wp)
        d->statuses[d->waypoint_index] = event; /* a late reach overwrites "missed" */
    mav_log_event(m, "waypoint %d %s at t = %.4f s", (int)d->waypoint_index,
                  SUP_EVENT_NAMES[event], t);
}

/* algorithm._advance: STEP IV */
static void sup_advance(SupData *d) {
    d->range_prev = NAN;
    d->range_min = INFINITY;
    d->n_increase = 0;
    d->armed = 0;
    d->range_max = -INFINITY;
    d->tight = 0;
    if (d->waypoint_index + 1 >= d->n_wp) {
        d->mission_complete = 1;
        d->mode = SUP_MODE_ROLL_HOLD; /* wings level: phi_ref = 0 after completion */
    } else { /* the next leg starts at the waypoint just left */
        d->leg_north = d->wp[d->waypoint_index].north;
        d->leg_east = d->wp[d->waypoint_index].east;
        ++d->waypoint_index;
    }
}

/* algorithm.update: one sample at time t */
static void sup_update(MavInstance *m, double t) {
    SupData *d = SD(m);
    double chi, r_disc;
    int32_t k;
    if (d->mission_complete) return;
    sup_track_fix(m);
    sup_track_position(m, t);
    chi = sup_course(m); /* after the fix: its crab */
    r_disc = d->feasibility_disc ? d->r_t : 0.0;
    for (k = 0; k < d->n_wp + 1; ++k) {
        SupGeometry g;
        SupWaypoint wp;
        double r_a, threshold;
        int feasible, inside;
        if (d->mission_complete) break;
        wp = d->wp[d->waypoint_index];
        g = sup_geometry(V_gps_north, V_gps_east, chi, wp);
        r_a = g.range;
        /* the reach test: the held fix, or the propagated fix's closest approach */
        inside = r_a < d->r_t || sup_propagated_range(m, t, wp) < d->r_t;
        /* the missed-waypoint tracker */
        if (r_a < d->range_min) {
            d->range_min = r_a;
            d->n_increase = 0;
        } else if (r_a > d->range_prev) {
            ++d->n_increase;
        } else if (r_a < d->range_prev) {
            d->n_increase = 0;
        }
        d->range_prev = r_a;
        if (r_a > d->range_max) d->range_max = r_a;
        if (d->arming_closing && r_a <= d->range_max - d->missed_margin) d->armed = 1;
        if (d->armed && d->n_increase >= d->missed_samples &&
            r_a - d->range_min >= d->missed_margin) {
            sup_event(m, SUP_EVENT_MISSED, t);
            d->range_min = r_a;
            d->n_increase = 0;
            d->armed = 0;
            d->range_max = r_a;
            if (d->advance_on_missed) {
                sup_advance(d);
                continue;
            }
        }
        if (d->reach_any && inside) {
            sup_event(m, SUP_EVENT_REACHED, t);
            sup_advance(d);
            continue;
        }
        { /* algorithm.is_feasible (feasibility_sin "signed": the paper's sin(rho)) */
            const double s = sin(g.rho);
            if (r_disc <= 0.0)
                feasible = r_a > 2.0 * d->R_min * (d->feasibility_signed ? s : fabs(s));
            else
                feasible = sup_clearance(r_a, g.rho, d->R_min, d->feasibility_signed,
                                         r_disc) > 0.0;
        }
        if (d->feasibility_always && !feasible) {
            sup_event(m, SUP_EVENT_INFEASIBLE, t);
            sup_advance(d);
            continue;
        }
        /* STEP II, with hysteresis: leaving IGC needs rho_switch + rho_hysteresis */
        threshold = d->rho_switch + (d->mode == SUP_MODE_ROLL_HOLD ? 0.0 : d->rho_hysteresis);
        if (fabs(g.rho) > threshold) {
            d->mode = SUP_MODE_ROLL_HOLD;
            if (d->rollhold_tight && d->R_min < d->R_rollhold) {
                /* inside the phi_r circle: the R_min limit (latched) */
                if (d->rollhold_extend) {
                    const double clear = sup_clearance(r_a, g.rho, d->R_min, 0, r_disc);
                    d->extending = clear < (d->extending ? d->rollhold_margin : 0.0);
                }
                d->tight = !d->extending &&
                           (d->tight || r_a < 2.0 * d->R_rollhold * fabs(sin(g.rho)));
            } else if (d->rollhold_extend) { /* inside the turn circle: wings level */
                double edge = 2.0 * d->R_rollhold * fabs(sin(g.rho));
                d->extending = r_a < edge + (d->extending ? d->rollhold_margin : 0.0);
            }
            break;
        }
        d->extending = 0;
        d->tight = 0;
        if (feasible) {
            d->mode = SUP_MODE_IGC;
            if (!d->arming_closing) d->armed = 1;
            /* STEP III */
            if (inside) {
                sup_event(m, SUP_EVENT_REACHED, t);
                sup_advance(d);
                continue;
            }
            break;
        }
        sup_event(m, SUP_EVENT_INFEASIBLE, t);
        sup_advance(d);
    }
}

/* supervisor.stepper._step with mavigc.fmi.component.SampleClock.ticks */
static int model_step(MavInstance *m, double t, double dt) {
    SupData *d = SD(m);
    const double period = d->sample_period;
    double lo = ceil(t / period - SUP_CLOCK_RTOL), hi = ceil((t + dt) / period - SUP_CLOCK_RTOL);
    int64_t k;
    if (!(hi - lo <= 1e9))
        return mav_fail(m, "ValueError", "dt = %s s holds more than 1e9 sample instants",
                        mav_repr(dt, (char[40]){0}));
    if (hi <= lo) return 0; /* no sample instant in [t, t + dt): state and outputs hold */
    for (k = (int64_t)lo; k < (int64_t)hi; ++k) sup_update(m, (double)k * period);
    model_output(m, t);
    return 0;
}

static void model_save(const MavInstance *m, MavBuf *b) {
    const SupData *d = SD(m);
    mav_put(b, d, sizeof *d);
    if (d->n_wp > 0) {
        mav_put(b, d->wp, (size_t)d->n_wp * sizeof *d->wp);
        mav_put(b, d->statuses, (size_t)d->n_wp * sizeof *d->statuses);
    }
}

static int model_load(MavInstance *m, MavReader *r) {
    SupData *d = SD(m);
    const size_t per = sizeof *d->wp + sizeof *d->statuses;
    mav_get(r, d, sizeof *d);
    d->wp = NULL;
    d->statuses = NULL;
    if (r->bad || d->n_wp < 0 || (size_t)d->n_wp > (r->size - r->pos) / per) {
        d->n_wp = 0;
        return -1;
    }
    if (d->n_wp > 0) {
        d->wp = (SupWaypoint *)malloc((size_t)d->n_wp * sizeof *d->wp);
        d->statuses = (int32_t *)malloc((size_t)d->n_wp * sizeof *d->statuses);
        if (!d->wp || !d->statuses) {
            free(d->wp);
            free(d->statuses);
            d->wp = NULL;
            d->statuses = NULL;
            d->n_wp = 0;
            return -1;
        }
        mav_get(r, d->wp, (size_t)d->n_wp * sizeof *d->wp);
        mav_get(r, d->statuses, (size_t)d->n_wp * sizeof *d->statuses);
    }
    if (d->waypoint_index < 0 || (d->n_wp > 0 && d->waypoint_index >= d->n_wp)) return -1;
    return r->bad ? -1 : 0;
}

static void model_release(MavInstance *m) {
    SupData *d = SD(m);
    free(d->wp);
    free(d->statuses);
    d->wp = NULL;
    d->statuses = NULL;
    d->n_wp = 0;
}
