/* plant_model.c: the MavPlant's stepper in C (the model hooks of mavfmu.h).
 *
 * Reference: the Python stepper it is held to bit for bit by the tests (tests/test_native*):
 *   plant/stepper.py    configure, _initial, _fix_velocity, _output, _step (GPS
 *                       sampling with the fix's ground velocity, saturation timers, the
 *                       finiteness check)
 *   plant/integrate.py  advance_sampled, substeps_for (the integer substep grid)
 *   plant/dynamics.py   saturate_inputs, at_limits
 *   plant/params.py     load_params, params_from_dict, _check_physical (the data file)
 * Generated from the Python source (MavPlant_gen.c, by plant.native): the data-file schema,
 * the packaged mav150.toml (its text, parsed here like any param_file), the folding of the
 * parameters into the equations' constants (dynamics._fold, traced), air_data and
 * ground_velocity (translated by plant.kernel), which state slot each output is; the RK4
 * kernel is plant.kernel's.
 */

typedef struct {
    /* configuration (model_configure) */
    double P[PLANT_NP];   /* the data file's values, plant.params.SCHEMA order */
    double K[NK];         /* dynamics.Constants of P, the kernel's constant array */
    double x0[NX];        /* initial state (init_<name>) */
    double substep;       /* [s] at most */
    double gps_period;    /* [s] */
    /* state (plant.stepper.PlantState) */
    double x[NX];
    double t0;            /* GPS instants are t0 + k * gps_period */
    int64_t gps_k;        /* index of the next GPS instant */
    double gps_north, gps_east;
    double gps_v_north, gps_v_east; /* ground velocity of the fix state [m/s] */
    double sat_elevator, sat_rudder, sat_thrust; /* [s] */
} PlantData;

#define MODEL_DATA_TYPE PlantData
#define PD(m) ((PlantData *)(m)->md)

/* ------------------------------------------------------------------ the data file */
/* plant.params.ParameterFileError's text, then which parameter named the file */
static int plant_file_error(MavInstance *m, const char *origin, const char *fmt, ...) {
    char text[700];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (V_param_file[0])
        return mav_fail(m, "ParameterFileError", "%s: %s (parameter 'param_file')", origin,
                        text);
    return mav_fail(m, "ParameterFileError", "%s: %s", origin, text);
}

/* plant.params.params_from_dict + _check_physical on a parsed document -> P */
static int plant_params_from_doc(MavInstance *m, const TomlValue *doc, const char *origin,
                                 double *P) {
    int have[PLANT_NP];
    size_t s, k;
    int j, missing = 0, first = -1;
    char rep[300], b[40];
    memset(have, 0, sizeof have);
    for (s = 0; s < doc->n; ++s) {
        const char *sec = doc->keys[s];
        const TomlValue *table = doc->items[s];
        int known = 0;
        if (strcmp(sec, "meta") == 0) continue;
        for (j = 0; j < PLANT_N_SECTIONS; ++j) known |= strcmp(sec, PLANT_SECTIONS[j]) == 0;
        if (!known) return plant_file_error(m, origin, "unknown section [%s]", sec);
        if (table->kind != TOML_TABLE)
            return plant_file_error(m, origin, "[%s] must be a table", sec);
        for (k = 0; k < table->n; ++k) {
            const char *key = table->keys[k];
            const TomlValue *e = table->items[k], *value, *unit, *source;
            size_t f;
            int idx = -1;
            for (j = 0; j < PLANT_NP; ++j)
                if (strcmp(key, PLANT_PARAM_NAMES[j]) == 0) idx = j;
            if (idx < 0 || strcmp(PLANT_PARAM_SECTIONS[idx], sec) != 0)
                return plant_file_error(m, origin, "key '%s.%s': unknown key", sec, key);
            if (e->kind != TOML_TABLE) goto shape;
            for (f = 0; f < e->n; ++f)
                if (strcmp(e->keys[f], "value") && strcmp(e->keys[f], "unit") &&
                    strcmp(e->keys[f], "source") && strcmp(e->keys[f], "prior"))
                    goto shape;
            value = toml_lookup(e, "value");
            unit = toml_lookup(e, "unit");
            source = toml_lookup(e, "source");
            if (!value) return plant_file_error(m, origin, "key '%s.%s': missing 'value'", sec, key);
            if (!unit) return plant_file_error(m, origin, "key '%s.%s': missing 'unit'", sec, key);
            if (!source)
                return plant_file_error(m, origin, "key '%s.%s': missing 'source'", sec, key);
            if (value->kind != TOML_INTEGER && value->kind != TOML_FLOAT) {
                toml_repr(value, rep, sizeof rep);
                return plant_file_error(m, origin, "key '%s.%s': value must be a number, got %s",
                                        sec, key, rep);
            }
            if (!isfinite(value->num))
                return plant_file_error(m, origin, "key '%s.%s': value must be finite, got %s",
                                        sec, key, mav_repr(value->num, b));
            if (unit->kind != TOML_STRING || strcmp(unit->str, PLANT_PARAM_UNITS[idx]) != 0) {
                /* Python: f"... got '{entry['unit']}'" (str() of the value) */
                if (unit->kind == TOML_STRING) snprintf(rep, sizeof rep, "%s", unit->str);
                else if (unit->kind == TOML_FLOAT) snprintf(rep, sizeof rep, "%s", mav_repr(unit->num, b));
                else toml_repr(unit, rep, sizeof rep);
                return plant_file_error(m, origin, "key '%s.%s': unit must be '%s', got '%s'", sec,
                                        key, PLANT_PARAM_UNITS[idx], rep);
            }
            if (source->kind == TOML_STRING && toml_blank(source->str))
                return plant_file_error(m, origin, "key '%s.%s': empty source", sec, key);
            P[idx] = value->num;
            have[idx] = 1;
            continue;
        shape:
            return plant_file_error(m, origin, "key '%s.%s': expected {value = ..., unit = '...', "
                                               "source = '...'}", sec, key);
        }
    }
    for (j = 0; j < PLANT_NP; ++j)
        if (!have[j]) {
            if (first < 0) first = j;
            ++missing;
        }
    if (missing == 1)
        return plant_file_error(m, origin, "missing key '%s.%s'", PLANT_PARAM_SECTIONS[first],
                                PLANT_PARAM_NAMES[first]);
    if (missing > 1)
        return plant_file_error(m, origin, "missing key '%s.%s' (and %d more)",
                                PLANT_PARAM_SECTIONS[first], PLANT_PARAM_NAMES[first],
                                missing - 1);
    /* plant.params._check_physical */
    for (j = 0; j < PLANT_N_POSITIVE; ++j)
        if (P[PLANT_POSITIVE[j]] <= 0.0)
            return plant_file_error(m, origin, "key '%s' must be > 0, got %s",
                                    PLANT_PARAM_NAMES[PLANT_POSITIVE[j]],
                                    mav_repr(P[PLANT_POSITIVE[j]], b));
    if (py_pow(P[PP_s_xz], 2.0) > P[PP_s_xx] * P[PP_s_zz])
        return plant_file_error(m, origin, "key 's_xz' = %s is not realisable: s_xz^2 > s_xx "
                                           "s_zz", mav_repr(P[PP_s_xz], b));
    for (j = 0; j < PLANT_N_LIMITS; ++j)
        if (P[PLANT_LIMITS[j][0]] >= P[PLANT_LIMITS[j][1]])
            return plant_file_error(m, origin, "'%s' must be below '%s'",
                                    PLANT_PARAM_NAMES[PLANT_LIMITS[j][0]],
                                    PLANT_PARAM_NAMES[PLANT_LIMITS[j][1]]);
    return 0;
}

/* plant.params.load_params(param_file or None) -> P */
static int plant_load(MavInstance *m, const char *path, double *P) {
    TomlParser parser;
    TomlValue *doc;
    char *text = NULL;
    const char *origin = path;
    size_t len = 0;
    long bad;
    int rc;
    if (!path[0]) {
        origin = PLANT_DEFAULT_ORIGIN;
        text = (char *)PLANT_DEFAULT_TOML;
        len = strlen(PLANT_DEFAULT_TOML);
    } else {
        FILE *f = fopen(path, "rb");
        long n;
        if (!f) {
            if (errno == ENOENT) return plant_file_error(m, path, "plant data file not found");
            return plant_file_error(m, path, "cannot read the plant data file (%s)",
                                    strerror(errno));
        }
        if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0 ||
            n > 64L * 1024 * 1024) {
            fclose(f);
            return plant_file_error(m, path, "cannot read the plant data file (not a regular "
                                             "file of at most 64 MB)");
        }
        text = (char *)malloc((size_t)n + 1);
        if (!text) {
            fclose(f);
            return mav_fail(m, "MemoryError", "reading %s", path);
        }
        len = fread(text, 1, (size_t)n, f);
        fclose(f);
        if (len != (size_t)n) {
            free(text);
            return plant_file_error(m, path, "cannot read the plant data file");
        }
        text[len] = '\0';
    }
    bad = toml_check_utf8(text, len);
    if (bad >= 0) {
        if (text != PLANT_DEFAULT_TOML) free(text);
        return plant_file_error(m, origin, "not valid UTF-8 (byte %ld)", bad);
    }
    memset(&parser, 0, sizeof parser);
    parser.p = text;
    parser.end = text + len;
    parser.line = 1;
    doc = toml_parse(&parser);
    if (!doc) {
        rc = plant_file_error(m, origin, "not valid TOML (%s)", parser.err);
    } else {
        rc = plant_params_from_doc(m, doc, origin, P);
        toml_free(doc);
    }
    if (text != PLANT_DEFAULT_TOML) free(text);
    return rc;
}

/* ------------------------------------------------------------------ the hooks */
/* plant.stepper.configure (+ _calculated); the configuration is replaced on success only */
static int model_configure(MavInstance *m) {
    PlantData *d = PD(m);
    double P[PLANT_NP], K[NK], x0[NX];
    char b[40];
    int j;
    if (plant_load(m, V_param_file, P) != 0) return -1;
    plant_fold(P, K);
    for (j = 0; j < NK; ++j)
        if (!isfinite(K[j]))
            return mav_fail(m, "ZeroDivisionError", "the plant data give a non-finite "
                                                    "constant %s", PLANT_CONST_NAMES[j]);
    if (plant_initial_state(m, x0) != 0) return -1;
    if (!(isfinite(V_gps_period) && V_gps_period > 0))
        return mav_fail(m, "ParameterError", "parameter 'gps_period' must be a positive number "
                                             "of s, got %s", mav_repr(V_gps_period, b));
    if (!(isfinite(V_substep) && V_substep > 0))
        return mav_fail(m, "ParameterError", "parameter 'substep' must be a positive number of "
                                             "s, got %s", mav_repr(V_substep, b));
    memcpy(d->P, P, sizeof P);
    memcpy(d->K, K, sizeof K);
    memcpy(d->x0, x0, sizeof x0);
    d->substep = V_substep;
    d->gps_period = V_gps_period;
    V_compiled_kernel = 1; /* this binary is the compiled kernel */
    return 0;
}

/* plant.stepper._fix_velocity: dynamics.ground_velocity of a state */
static void plant_fix_velocity(const double *x, double *vn, double *ve) {
    double v[2];
    f_ground_velocity(x[PS_U], x[PS_V], x[PS_W], x[PS_PHI], x[PS_THETA], x[PS_PSI], v);
    *vn = v[0];
    *ve = v[1];
}

/* plant.stepper._initial */
static void model_initial(MavInstance *m, double t0) {
    PlantData *d = PD(m);
    memcpy(d->x, d->x0, sizeof d->x);
    if (V_air_relative_start) {
        /* init_u, v, w relative to the air: add the wind at t0, as
           dynamics.body_velocity_in_wind (air_data of the negated wind) */
        double air[6];
        f_air_data(d->x[PS_U], d->x[PS_V], d->x[PS_W], d->x[PS_PHI], d->x[PS_THETA],
                   d->x[PS_PSI], -V_wind_north, -V_wind_east, -V_wind_down, air);
        d->x[PS_U] = air[0];
        d->x[PS_V] = air[1];
        d->x[PS_W] = air[2];
    }
    d->t0 = t0;
    d->gps_k = 1;
    d->gps_north = d->x[PS_NORTH];
    d->gps_east = d->x[PS_EAST];
    plant_fix_velocity(d->x, &d->gps_v_north, &d->gps_v_east);
    d->sat_elevator = d->sat_rudder = d->sat_thrust = 0.0;
}

static void plant_inputs(const MavInstance *m, double u[NU]) {
    u[0] = V_elevator_cmd;
    u[1] = V_rudder_cmd;
    u[2] = V_thrust_cmd;
    u[3] = V_wind_north;
    u[4] = V_wind_east;
    u[5] = V_wind_down;
}

/* dynamics.saturate_inputs, with the wind: the kernel's input slots (plant.state.I) */
static void plant_saturate(const double *P, const double u[NU], double in[NU]) {
    double de = u[0], dr = u[1], th = u[2], lo, hi;
    lo = P[PP_elevator_min];
    hi = P[PP_elevator_max];
    de = de < lo ? lo : de > hi ? hi : de;
    lo = P[PP_rudder_min];
    hi = P[PP_rudder_max];
    dr = dr < lo ? lo : dr > hi ? hi : dr;
    lo = P[PP_thrust_min];
    hi = P[PP_thrust_max];
    th = th < lo ? lo : th > hi ? hi : th;
    in[0] = de;
    in[1] = dr;
    in[2] = th;
    in[3] = u[3];
    in[4] = u[4];
    in[5] = u[5];
}

/* plant.stepper._output */
static void model_output(MavInstance *m, double t) {
    PlantData *d = PD(m);
    double u[NU], in[NU], air[6];
    (void)t;
    plant_inputs(m, u);
    plant_publish_state(m, d->x);
    f_air_data(d->x[PS_U], d->x[PS_V], d->x[PS_W], d->x[PS_PHI], d->x[PS_THETA],
               d->x[PS_PSI], u[3], u[4], u[5], air);
    V_airspeed = air[3];
    V_alpha = air[4];
    V_beta = air[5];
    plant_saturate(d->P, u, in);
    V_thrust = in[2];
    V_gps_north = d->gps_north;
    V_gps_east = d->gps_east;
    V_gps_v_north = d->gps_v_north;
    V_gps_v_east = d->gps_v_east;
    V_sat_time_elevator = d->sat_elevator;
    V_sat_time_rudder = d->sat_rudder;
    V_sat_time_thrust = d->sat_thrust;
}

/* plant.stepper._step: integrate.advance_sampled, the finiteness check, GPS, timers */
static int model_step(MavInstance *m, double t, double dt) {
    PlantData *d = PD(m);
    double u[NU], in[NU], x[NX], sample[NX] = {0};
    const double period = d->gps_period, t_rel = t - d->t0;
    double nd, h, tol, t_end;
    int64_t n, i, j, k = d->gps_k;
    int have_sample = 0, s;
    plant_inputs(m, u);
    plant_saturate(d->P, u, in);
    memcpy(x, d->x, sizeof x);
    /* integrate.substeps_for: max(1, ceil(dt / substep - 1e-9)) */
    nd = ceil(dt / d->substep - 1e-9);
    if (!(nd <= 1e9))
        return mav_fail(m, "ValueError", "dt = %s s needs %.3g RK4 substeps of at most %s s "
                                         "(more than 1e9)", mav_repr(dt, (char[40]){0}), nd,
                        mav_repr(d->substep, (char[40]){0}));
    n = nd < 1.0 ? 1 : (int64_t)nd;
    h = dt / (double)n;
    tol = 1e-9 * period;
    i = 0;
    while (i < n) {
        j = n; /* the next substep end at or after a GPS instant, else the end of the step */
        if ((double)k * period <= t_rel + (double)n * h + tol) {
            for (j = i + 1; j <= n; ++j)
                if ((double)k * period <= t_rel + (double)j * h + tol) break;
        }
        mav_rk4(d->K, x, in, h, (int)(j - i));
        i = j;
        t_end = t_rel + (double)j * h;
        if ((double)k * period <= t_end + tol) {
            memcpy(sample, x, sizeof sample);
            have_sample = 1;
            while ((double)k * period <= t_end + tol) ++k;
        }
    }
    for (s = 0; s < NX; ++s)
        if (!isfinite(x[s]))
            return mav_fail(m, "FloatingPointError", "plant state became non-finite at t = "
                                                     "%.4f s", t + dt);
    memcpy(d->x, x, sizeof x);
    d->gps_k = k;
    if (have_sample) {
        d->gps_north = sample[PS_NORTH];
        d->gps_east = sample[PS_EAST];
        plant_fix_velocity(sample, &d->gps_v_north, &d->gps_v_east);
        mav_log_event(m, "GPS fix at t = %.4f s: north %.3f m, east %.3f m",
                      d->t0 + (double)(k - 1) * period, d->gps_north, d->gps_east);
    }
    /* dynamics.at_limits: the command at or beyond its limit */
    if (!(d->P[PP_elevator_min] < u[0] && u[0] < d->P[PP_elevator_max])) d->sat_elevator += dt;
    if (!(d->P[PP_rudder_min] < u[1] && u[1] < d->P[PP_rudder_max])) d->sat_rudder += dt;
    if (!(d->P[PP_thrust_min] < u[2] && u[2] < d->P[PP_thrust_max])) d->sat_thrust += dt;
    model_output(m, t + dt);
    return 0;
}

static void model_save(const MavInstance *m, MavBuf *b) { mav_put(b, m->md, sizeof(PlantData)); }

static int model_load(MavInstance *m, MavReader *r) {
    mav_get(r, m->md, sizeof(PlantData));
    return r->bad ? -1 : 0;
}

static void model_release(MavInstance *m) { (void)m; }
