/* mavfmu_shell.c: the FMI 2.0 co-simulation API of every mav-igc native FMU, and the
 * generic shell logic it shares with the FMI 3.0 API (mavfmu_shell3.c).
 *
 * Generic: everything component-specific comes from the generated <Model>_vars.h (the
 * variables of the component's mavigc.fmi Declaration) and the model hooks (mavfmu.h). It
 * enforces the rules mavigc.fmi.base.MavFmuBase enforces in the pythonfmu builds (the call
 * sequence of FMI 2.0.4 section 4.2.4, the causality/variability rules of section 2.2.7,
 * the communication point and step checks of section 4.2.2, finite Real inputs and
 * parameters), with the statuses FMI 2.0 defines for them, which pythonfmu cannot return:
 *
 *  - a refused call (wrong state, a variable that may not be set, an unknown value
 *    reference, a bad step, a non-finite input) and a failed computation (a parameter the
 *    model rejects, a state that became non-finite) return fmi2Error with one log line
 *    (status fmi2Error, category logStatusError) naming the instance, the call, the
 *    variable and the rule; nothing is applied or computed. The instance is then in state
 *    Error (FMI 2.0 section 2.1.3: "the simulation cannot be continued with this FMU
 *    instance"): it answers fmi2Get* (for debugging), fmi2SetFMUstate (to a state saved
 *    before), fmi2FreeFMUstate, fmi2Reset, fmi2FreeInstance and fmi2SetDebugLogging, and
 *    refuses everything else with fmi2Error;
 *  - fmi2Fatal only when memory runs out; then only fmi2FreeInstance.
 *
 * Logging: messages of status fmi2Error and fmi2Fatal always reach the host's logger;
 * the others only with loggingOn and their category enabled (fmi2SetDebugLogging; none
 * named: all). The text is passed as the format with every '%' doubled (the logger is a
 * printf-style function, FMI 2.0 section 2.1.5).
 *
 * FMU state: fmi2GetFMUstate serialises the whole instance (state machine, variables,
 * model data) into one buffer; fmi2SerializeFMUstate copies that buffer, so a serialised
 * state restores in any instance of the same FMU build (the GUID is checked) on the same
 * platform (byte order and double format are checked).
 *
 * Two parts: the generic shell (state machine, variable checks, logging, errors, the step
 * checks, FMU state), whose messages name the API's functions and rules through the
 * MAV_TXT_* macros below, and the FMI 2.0 functions on top of it, compiled unless
 * MAV_FMI3 is defined. mavfmu_shell3.c defines MAV_FMI3 and the FMI 3.0 texts, includes
 * this file for the generic part and adds the FMI 3.0 functions: one model, two APIs.
 */

#define MAV_MAGIC 0x4d415646u /* "MAVF" */
#define MAV_STATE_MAGIC 0x4d415653u /* "MAVS" */
#define MAV_TIME_RTOL 1e-9 /* as mavigc.fmi.base: communication points, fixed steps */

/* ------------------------------------------------------------------ the API's words */
#ifndef MAV_FMI3
#define MAV_API "fmi2" /* the prefix of the API's function names */
#define MAV_STATE_NAME_LIST \
    "Instantiated", "Initialization Mode", "stepComplete", "Terminated", "Error", "Fatal"
#define MAV_TYPE_NAME_LIST "Real", "Integer", "Boolean", "String"
#define RULE_STATES "FMI 2.0 section 4.2.4, co-simulation state machine"
#define RULE_SET "FMI 2.0 section 4.2.4: fmi2Set* is allowed"
#define RULE_STEP "FMI 2.0 section 4.2.2"
/* a call refused in state Error (fmi2DoStep says it its own way); %s: m->failure */
#define REFUSED_IN_ERROR                                                                   \
    "refused: the instance is in state Error since '%s'; after fmi2Error FMI 2.0 (section " \
    "2.1.3) allows only fmi2Get*, fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance"
#define MAV_TXT_FATAL "%s: out of memory; the instance is in state Fatal (only " \
    "fmi2FreeInstance)"
#define MAV_TXT_VR_RULE "FMI 2.0 section 2.2.7"
#define MAV_TXT_EXIT_INIT "fmi2ExitInitializationMode"
#define MAV_TXT_STEP_CALL "fmi2DoStep(t=%s s, dt=%s s)" /* how a refusal or failure names it */
#define MAV_TXT_STEP_NOW_ERROR "fmi2Error: the instance is now in state Error; " \
    "fmi2SetFMUstate to a saved state, fmi2Reset or fmi2FreeInstance"
#define MAV_TXT_STEP_IN_ERROR "the instance is in state Error since '%s'; call fmi2Reset, " \
    "or fmi2SetFMUstate to a saved state"
#define MAV_TXT_STEP_STATE "called in state %s; fmi2DoStep is allowed only after " \
    "fmi2ExitInitializationMode and before fmi2Terminate (%s)"
#define MAV_TXT_STEP_ZERO "communicationStepSize must be finite and > 0 (" RULE_STEP "; " \
    "FMI 2.0 has no zero step: FMI 1.0 used one for event iteration, FMI 2.0 has " \
    "initialization mode)"
#define MAV_TXT_STEP_KEEP "(canHandleVariableCommunicationStepSize = false, FMI 2.0 " \
    "section 4.3.1)"
#define MAV_TXT_STEP_PERIOD "(canHandleVariableCommunicationStepSize = false; " \
    "DefaultExperiment stepSize)"
#define MAV_TXT_STATE_OVERWRITE "(FMI 2.0 section 2.1.8: a non-NULL state is overwritten)"
#define MAV_TXT_GET_STATE "fmi2GetFMUstate"
#define MAV_STEP_STATE_NAME "stepComplete"
#endif

static const char *const MAV_STATE_NAMES[MAV_N_STATES] = {MAV_STATE_NAME_LIST};
static const char *const MAV_CATEGORY_NAMES[MAV_N_CATEGORIES] = {
    "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll",
    "logFmiCalls", "logEvents"};
static const char *const MAV_TYPE_NAMES[4] = {MAV_TYPE_NAME_LIST};

#define MAV_STATUS_CATEGORIES (MAV_BIT(MAV_LOG_WARNING) | MAV_BIT(MAV_LOG_DISCARD) | \
                               MAV_BIT(MAV_LOG_ERROR) | MAV_BIT(MAV_LOG_FATAL))

/* ------------------------------------------------------------------ small helpers */
static char *mav_strdup(const char *s) {
    size_t n = strlen(s) + 1;
    char *p = (char *)malloc(n);
    if (p) memcpy(p, s, n);
    return p;
}

/* x as Python's repr(float) writes it: the shortest digits that read back to x, fixed
 * notation for decimal exponents -4..15 ("0.02", "1.0", "1e-05", "1e+16"), "nan", "inf" */
static const char *mav_repr(double x, char buf[40]) {
    char digits[40], tmp[48];
    int prec, exp10, nd, neg, k, pos = 0;
    if (isnan(x)) return strcpy(buf, "nan");
    if (isinf(x)) return strcpy(buf, x > 0 ? "inf" : "-inf");
    if (x == 0.0) return strcpy(buf, signbit(x) ? "-0.0" : "0.0");
    for (prec = 1; prec <= 17; ++prec) {
        snprintf(tmp, sizeof tmp, "%.*e", prec - 1, x);
        if (strtod(tmp, NULL) == x) break;
    }
    /* tmp = [-]d[.ddd]e[+-]XX */
    neg = tmp[0] == '-';
    nd = 0;
    for (k = neg; tmp[k] && tmp[k] != 'e'; ++k)
        if (tmp[k] != '.') digits[nd++] = tmp[k];
    digits[nd] = '\0';
    exp10 = atoi(tmp + k + 1);
    while (nd > 1 && digits[nd - 1] == '0') digits[--nd] = '\0';
    if (neg) buf[pos++] = '-';
    if (exp10 >= -4 && exp10 < 16) {
        if (exp10 < 0) {
            buf[pos++] = '0';
            buf[pos++] = '.';
            for (k = 0; k < -exp10 - 1; ++k) buf[pos++] = '0';
            for (k = 0; k < nd; ++k) buf[pos++] = digits[k];
        } else {
            for (k = 0; k <= exp10; ++k) buf[pos++] = k < nd ? digits[k] : '0';
            buf[pos++] = '.';
            if (nd > exp10 + 1)
                for (k = exp10 + 1; k < nd; ++k) buf[pos++] = digits[k];
            else
                buf[pos++] = '0';
        }
        buf[pos] = '\0';
    } else {
        buf[pos++] = digits[0];
        if (nd > 1) {
            buf[pos++] = '.';
            for (k = 1; k < nd; ++k) buf[pos++] = digits[k];
        }
        snprintf(buf + pos, 40 - (size_t)pos, "e%c%02d", exp10 < 0 ? '-' : '+',
                 exp10 < 0 ? -exp10 : exp10);
    }
    return buf;
}

/* Python's repr() of a str (quotes chosen as Python chooses them, backslash escapes for
 * control characters), cut to fit `cap` */
static void mav_str_repr(const char *s, char *out, size_t cap) {
    const char *q = (strchr(s, '\'') && !strchr(s, '"')) ? "\"" : "'";
    size_t pos = 0, k;
    if (cap < 8) {
        if (cap) out[0] = '\0';
        return;
    }
    out[pos++] = q[0];
    for (k = 0; s[k] && pos + 6 < cap; ++k) {
        unsigned char c = (unsigned char)s[k];
        if (c == '\\' || c == (unsigned char)q[0]) {
            out[pos++] = '\\';
            out[pos++] = (char)c;
        } else if (c == '\n') {
            out[pos++] = '\\';
            out[pos++] = 'n';
        } else if (c == '\t') {
            out[pos++] = '\\';
            out[pos++] = 't';
        } else if (c == '\r') {
            out[pos++] = '\\';
            out[pos++] = 'r';
        } else if (c < 0x20 || c == 0x7f) {
            pos += (size_t)snprintf(out + pos, cap - pos, "\\x%02x", c);
        } else {
            out[pos++] = (char)c;
        }
    }
    out[pos++] = q[0];
    out[pos] = '\0';
}

/* printf into a fresh malloc'd string */
static char *mav_vformat(const char *fmt, va_list ap) {
    va_list aq;
    int n;
    char *p;
    va_copy(aq, ap);
    n = vsnprintf(NULL, 0, fmt, aq);
    va_end(aq);
    if (n < 0) return NULL;
    p = (char *)malloc((size_t)n + 1);
    if (p) vsnprintf(p, (size_t)n + 1, fmt, ap);
    return p;
}

static char *mav_format(const char *fmt, ...) {
    va_list ap;
    char *p;
    va_start(ap, fmt);
    p = mav_vformat(fmt, ap);
    va_end(ap);
    return p;
}

/* ------------------------------------------------------------------ logging */
/* a message below fmi2Error in `category` reaches the logger (loggingOn, the category or
 * logAll enabled) */
static int mav_wants(const MavInstance *m, int category) {
    return m->logging_on && (m->categories & (MAV_BIT(category) | MAV_BIT(MAV_LOG_ALL)));
}

#ifndef MAV_FMI3
/* the host's logger: printf-style in FMI 2.0, so `text` goes as "%s" */
#define MAV_LOG_TEXT(m, status, category, text) \
    (m)->logger((m)->env, (m)->name, (status), MAV_CATEGORY_NAMES[category], "%s", (text))

/* hand `text` to the host's logger, '%' doubled, as the format string */
static void mav_emit(MavInstance *m, MavStatus status, int category, const char *text) {
    size_t n = 0, k, j = 0;
    char *esc;
    if (!m->logger) return;
    if (status < MAV_ERR && !mav_wants(m, category)) return;
    for (k = 0; text[k]; ++k) n += text[k] == '%' ? 2 : 1;
    esc = (char *)malloc(n + 1);
    if (!esc) {
        m->logger(m->env, m->name, status, MAV_CATEGORY_NAMES[category],
                  "(a message was lost: out of memory)");
        return;
    }
    for (k = 0; text[k]; ++k) {
        esc[j++] = text[k];
        if (text[k] == '%') esc[j++] = '%';
    }
    esc[j] = '\0';
    m->logger(m->env, m->name, status, MAV_CATEGORY_NAMES[category], esc);
    free(esc);
}
#endif

/* "<Model> '<instance>' <what>" with fmi2OK in `category`: logFmiCalls, one line per FMI
 * call (mav_trace: "fmi2X(args)"), and logEvents, what a component decides (the model
 * code's mav_log_event) */
static void mav_log(MavInstance *m, int category, const char *fmt, ...) {
    va_list ap;
    char *what, *text;
    if (!mav_wants(m, category)) return;
    va_start(ap, fmt);
    what = mav_vformat(fmt, ap);
    va_end(ap);
    if (!what) return;
    text = mav_format("%s '%s' %s", MAV_MODEL_NAME, m->name, what);
    if (text) mav_emit(m, MAV_OK, category, text);
    free(text);
    free(what);
}

#define mav_trace(m, ...) mav_log((m), MAV_LOG_CALLS, __VA_ARGS__)

/* memory ran out: state Fatal, fmi2Fatal */
static MavStatus mav_fatal(MavInstance *m, const char *call) {
    char text[256];
    m->state = MAV_FATAL;
    if (!m->failure) m->failure = mav_strdup("out of memory");
    snprintf(text, sizeof text, MAV_TXT_FATAL, call);
    if (m->logger) MAV_LOG_TEXT(m, MAV_FATAL_STATUS, MAV_LOG_FATAL, text);
    return MAV_FATAL_STATUS;
}

/* log "<Model> '<instance>' <text>" with fmi2Error, enter state Error, return fmi2Error.
 * The first line of the first such text is kept for later refusals ("since ..."). */
static MavStatus mav_error_text(MavInstance *m, char *text) {
    if (!text) return mav_fatal(m, "logging");
    mav_emit(m, MAV_ERR, MAV_LOG_ERROR, text);
    if (m->state != MAV_ERROR && m->state != MAV_FATAL) {
        size_t n = strcspn(text, "\n");
        free(m->failure);
        m->failure = (char *)malloc(n + 1);
        if (m->failure) {
            memcpy(m->failure, text, n);
            m->failure[n] = '\0';
        }
        m->state = MAV_ERROR;
    }
    free(text);
    return MAV_ERR;
}

/* "<Model> '<instance>' <call>: <why>" as an error */
static MavStatus mav_refuse(MavInstance *m, const char *call, const char *fmt, ...) {
    va_list ap;
    char *why, *text;
    va_start(ap, fmt);
    why = mav_vformat(fmt, ap);
    va_end(ap);
    if (!why) return mav_fatal(m, call);
    text = mav_format("%s '%s' %s: %s", MAV_MODEL_NAME, m->name, call, why);
    free(why);
    return mav_error_text(m, text);
}

/* the model says why it failed (a Python exception's type and text) */
static int mav_fail(MavInstance *m, const char *type, const char *fmt, ...) {
    va_list ap;
    m->fail_type = type;
    va_start(ap, fmt);
    vsnprintf(m->fail_text, sizeof m->fail_text, fmt, ap);
    va_end(ap);
    return -1;
}

/* "<Model> '<instance>' <call> failed: <Type>: <text>" as an error */
static MavStatus mav_model_failed(MavInstance *m, const char *call) {
    return mav_error_text(m, mav_format("%s '%s' %s failed: %s: %s", MAV_MODEL_NAME, m->name,
                                        call, m->fail_type ? m->fail_type : "Error",
                                        m->fail_text));
}

/* ------------------------------------------------------------------ instance checks */
static MavInstance *mav_of(void *c) {
    MavInstance *m = (MavInstance *)c;
    return (m && m->magic == MAV_MAGIC) ? m : NULL;
}

/* refuse (fmi2Error) unless the instance is in one of the states of `allowed` */
static int mav_expect(MavInstance *m, const char *call, unsigned allowed, MavStatus *st) {
    char ok[160];
    int s, first = 1;
    if (allowed & MAV_BIT(m->state)) return 1;
    if (m->state == MAV_FATAL) {
        *st = MAV_FATAL_STATUS;
        return 0;
    }
    if (m->state == MAV_ERROR) {
        *st = mav_refuse(m, call, REFUSED_IN_ERROR, m->failure ? m->failure : "?");
        return 0;
    }
    ok[0] = '\0';
    for (s = 0; s < MAV_N_STATES; ++s) {
        if (!(allowed & MAV_BIT(s)) || s == MAV_ERROR || s == MAV_FATAL) continue;
        if (!first) strcat(ok, " or ");
        strcat(ok, MAV_STATE_NAMES[s]);
        first = 0;
    }
    *st = mav_refuse(m, call, "called in state %s; %s is allowed only in state %s (%s)",
                     MAV_STATE_NAMES[m->state], call, ok, RULE_STATES);
    return 0;
}

#define ALL_BUT_FATAL (MAV_BIT(MAV_INSTANTIATED) | MAV_BIT(MAV_INITIALIZATION) | \
                       MAV_BIT(MAV_STEP) | MAV_BIT(MAV_TERMINATED) | MAV_BIT(MAV_ERROR))
#define NOT_ERROR (MAV_BIT(MAV_INSTANTIATED) | MAV_BIT(MAV_INITIALIZATION) | \
                   MAV_BIT(MAV_STEP) | MAV_BIT(MAV_TERMINATED))

#define BEGIN(call, allowed)                                \
    MavInstance *m = mav_of(c);                             \
    MavStatus st_ = MAV_OK;                                 \
    if (!m) return MAV_ERR;                                 \
    if (!mav_expect(m, call, (allowed), &st_)) return st_;

/* ------------------------------------------------------------------ variables */
static void mav_release_strings(MavInstance *m) {
    int k;
    for (k = 0; k < MAV_N_STRING; ++k) {
        free(m->s[k]);
        m->s[k] = NULL;
    }
}

/* free what the instance's data owns: the String variables, the model data (and what it
 * owns), the failure text */
static void mav_release_data(MavInstance *m) {
    mav_release_strings(m);
    if (m->md) model_release(m);
    free(m->md);
    m->md = NULL;
    free(m->failure);
    m->failure = NULL;
}

/* every variable at its start value, the model data zeroed; 0, or -1 out of memory */
static int mav_start_values(MavInstance *m) {
    int k;
    for (k = 0; k < MAV_N_REAL; ++k) m->r[k] = MAV_REAL_START[k];
    for (k = 0; k < MAV_N_INTEGER; ++k) m->i[k] = MAV_INTEGER_START[k];
    for (k = 0; k < MAV_N_BOOLEAN; ++k) m->b[k] = MAV_BOOLEAN_START[k];
    mav_release_strings(m);
    for (k = 0; k < MAV_N_STRING; ++k)
        if (!(m->s[k] = mav_strdup(MAV_STRING_START[k]))) return -1;
    model_release(m);
    memset(m->md, 0, sizeof(MODEL_DATA_TYPE));
    m->configured = 0;
    return 0;
}

/* the name of a get/set call's type: ours, or (FMI 3.0) one no variable here has */
static const char *mav_type_name(int type) {
#ifdef MAV_OTHER_TYPE_NAMES
    static const char *const other[] = {MAV_OTHER_TYPE_NAMES};
    if (type >= 4) return other[type - 4];
#endif
    return MAV_TYPE_NAMES[type];
}

/* check every value reference of a get/set call: known, of type `type`; for a set also
 * settable in the current state. Refuses (fmi2Error) naming the first bad one. */
static int mav_check_vrs(MavInstance *m, const char *call, const MavValueReference vr[],
                         size_t nvr, int type, int set, MavStatus *st) {
    size_t k;
    if (nvr > 0 && !vr) {
        *st = mav_refuse(m, call, "the value reference array is NULL for nvr = %zu", nvr);
        return 0;
    }
    for (k = 0; k < nvr; ++k) {
        const MavVar *v;
        if (vr[k] >= (MavValueReference)MAV_N_VARS) {
#ifdef MAV_INDEPENDENT_VR
            if (vr[k] == MAV_INDEPENDENT_VR) { /* FMI 3.0's independent variable, time */
                if (type != MAV_REAL) {
                    *st = mav_refuse(m, call, "value reference %u is 'time', a %s, not a %s: "
                                              "use " MAV_API "%s%s", (unsigned)vr[k],
                                     MAV_TYPE_NAMES[MAV_REAL], mav_type_name(type),
                                     set ? "Set" : "Get", MAV_TYPE_NAMES[MAV_REAL]);
                    return 0;
                }
                if (set) {
                    *st = mav_refuse(m, call, "refused: 'time' (vr %u) is the independent "
                                              "variable; it can never be set (the host gives "
                                              "the time to fmi3EnterInitializationMode and "
                                              "fmi3DoStep); the value was not applied",
                                     (unsigned)vr[k]);
                    return 0;
                }
                continue;
            }
#define MAV_LAST_VR MAV_N_VARS
#else
#define MAV_LAST_VR (MAV_N_VARS - 1)
#endif
            *st = mav_refuse(m, call, "unknown value reference %u (%s has value references "
                                      "0..%d; " MAV_TXT_VR_RULE ")",
                             (unsigned)vr[k], MAV_MODEL_NAME, MAV_LAST_VR);
            return 0;
        }
        v = &MAV_VARS[vr[k]];
        if (v->type != type) {
            *st = mav_refuse(m, call, "value reference %u is '%s', a %s, not a %s: use "
                                      MAV_API "%s%s", (unsigned)vr[k], v->name,
                             MAV_TYPE_NAMES[v->type], mav_type_name(type),
                             set ? "Set" : "Get", MAV_TYPE_NAMES[v->type]);
            return 0;
        }
    }
    if (!set) return 1;
    if (m->state == MAV_ERROR && nvr > 0) {
        *st = mav_refuse(m, call, REFUSED_IN_ERROR "; the value was not applied",
                         m->failure ? m->failure : "?");
        return 0;
    }
    for (k = 0; k < nvr; ++k) {
        const MavVar *v = &MAV_VARS[vr[k]];
        const char *rule;
        char rule_buf[256];
        if (v->settable & MAV_BIT(m->state)) continue;
        if (!v->settable) {
            rule = v->variability == MAV_CONSTANT
                       ? "a constant can never be set (" MAV_TXT_VR_RULE ")"
                       : "the FMU computes it; a host may set only inputs, parameters and "
                         "variables with initial exact/approx (" MAV_TXT_VR_RULE ")";
        } else if (m->state == MAV_TERMINATED) {
            snprintf(rule_buf, sizeof rule_buf, "in state %s no fmi2Set* is allowed (%s)",
                     MAV_STATE_NAMES[m->state], RULE_STATES);
            rule = rule_buf;
        } else if (m->state == MAV_STEP) {
            rule = "after " MAV_TXT_EXIT_INIT " only inputs and tunable parameters may "
                   "be set (" RULE_SET " in " MAV_STEP_STATE_NAME " for causality input or "
                   "tunable parameters)";
        } else {
            snprintf(rule_buf, sizeof rule_buf, "in state %s it cannot be set (%s there for "
                     "initial exact/approx or inputs)", MAV_STATE_NAMES[m->state], RULE_SET);
            rule = rule_buf;
        }
        *st = mav_refuse(m, call, "refused: '%s' (vr %u) is %s; %s; the value was not "
                                  "applied", v->name, (unsigned)vr[k], v->kind, rule);
        return 0;
    }
    return 1;
}

/* ------------------------------------------------------------------ generic calls */
/* fmi2/3SetDebugLogging: switch categories on or off by name (none named: all); an
 * unknown name is a warning (returned; said even with logging off) */
static MavStatus mav_debug_logging(MavInstance *m, const char *call, int logging_on,
                                   size_t n, const char *const categories[]) {
    size_t k;
    unsigned mask = 0;
    int j;
    MavStatus st = MAV_OK;
    if (n > 0 && !categories)
        return mav_refuse(m, call, "the categories array is NULL for nCategories = %zu", n);
    for (k = 0; k < n; ++k) {
        for (j = 0; j < MAV_N_CATEGORIES; ++j)
            if (categories[k] && strcmp(categories[k], MAV_CATEGORY_NAMES[j]) == 0) break;
        if (j == MAV_N_CATEGORIES) {
            char *text = mav_format(
                "%s '%s' %s: unknown log category '%s' ignored (the "
                "categories are logStatusWarning, logStatusDiscard, logStatusError, "
                "logStatusFatal, logAll, logFmiCalls, logEvents)", MAV_MODEL_NAME, m->name,
                call, categories[k] ? categories[k] : "(NULL)");
            if (text) {
                /* a warning reaches the host only with logging on: say it anyway */
                if (m->logger) MAV_LOG_TEXT(m, MAV_WARNING, MAV_LOG_WARNING, text);
                free(text);
            }
            st = MAV_WARNING;
            continue;
        }
        mask |= MAV_BIT(j);
    }
    m->logging_on = logging_on;
    if (n == 0) {
        m->categories = logging_on ? (MAV_BIT(MAV_N_CATEGORIES) - 1u) : 0u;
    } else if (logging_on) {
        m->categories |= mask;
    } else {
        m->categories &= ~mask;
        m->logging_on = m->categories != 0u;
    }
    mav_trace(m, "%s(loggingOn=%d, nCategories=%zu)", call, logging_on, n);
    return st;
}

/* a new instance at its start values, in state Instantiated, its logger not yet set;
 * NULL: out of memory */
static MavInstance *mav_new_instance(const char *name, const char *resources,
                                     int logging_on) {
    MavInstance *m = (MavInstance *)calloc(1, sizeof *m);
    if (!m) return NULL;
    m->md = calloc(1, sizeof(MODEL_DATA_TYPE));
    m->name = mav_strdup(name);
    m->resources = resources ? mav_strdup(resources) : NULL;
    m->magic = MAV_MAGIC;
    m->logging_on = logging_on;
    /* loggingOn alone: the status categories; logAll, logFmiCalls and logEvents are
     * switched on by fmi2SetDebugLogging (by name, or all with nCategories = 0) */
    m->categories = m->logging_on ? MAV_STATUS_CATEGORIES : 0u;
    if (!m->md || !m->name || (resources && !m->resources) || mav_start_values(m) != 0) {
        m->magic = 0;
        mav_release_data(m);
        free(m->name);
        free(m->resources);
        free(m);
        return NULL;
    }
    m->state = MAV_INSTANTIATED;
    return m;
}

static void mav_free_instance(MavInstance *m) {
    m->magic = 0;
    mav_release_data(m);
    free(m->name);
    free(m->resources);
    free(m);
}

/* configure + initial + output at t0 (the stepper's initialisation); 0 or -1 (mav_fail) */
static int mav_initialize_model(MavInstance *m) {
    if (model_configure(m) != 0) return -1;
    m->configured = 1;
    model_initial(m, m->t0);
    model_output(m, m->t0);
    return 0;
}

/* enter initialization mode at start time t0 (checked by the caller) */
static void mav_enter_initialization(MavInstance *m) {
    /* outputs valid in initialization mode (FMI lets a host read them there), so a
     * master's outputs -> inputs pass hands on real initial values; a parameter the model
     * cannot use yet may still be set in initialization mode: exit decides */
    (void)mav_initialize_model(m);
    m->state = MAV_INITIALIZATION;
}

static MavStatus mav_exit_initialization(MavInstance *m, const char *call) {
    int k;
    char a[40];
    for (k = 0; k < MAV_N_REAL_PARAMS; ++k) {
        const MavVar *v = &MAV_VARS[MAV_REAL_PARAMS[k]];
        double x = m->r[v->slot];
        if (!isfinite(x))
            return mav_refuse(m, call,
                              "%s '%s' (vr %d) is %s, not a finite number; the component "
                              "would compute from it", v->kind, v->name, MAV_REAL_PARAMS[k],
                              mav_repr(x, a));
    }
    if (mav_initialize_model(m) != 0) return mav_model_failed(m, call);
    m->state = MAV_STEP;
    m->t_next = m->t0;
    m->has_dt = 0;
    return MAV_OK;
}

static MavStatus mav_reset(MavInstance *m, const char *call) {
    if (mav_start_values(m) != 0) return mav_fatal(m, call);
    m->state = MAV_INSTANTIATED;
    m->setup_done = 0;
    m->t0 = m->t_next = m->dt = 0.0;
    m->has_dt = 0;
    free(m->failure);
    m->failure = NULL;
    return MAV_OK;
}

/* mavigc.fmi.base.MavFmuBase._get: a value set in initialization mode since the outputs were
 * made (m->stale, `_set`) makes the initial outputs follow it before they are read, so a
 * master's repeated outputs -> inputs passes settle a chain (plant -> sensors ->
 * supervisor -> controller); a failure is left to fmi2ExitInitializationMode, as at
 * fmi2EnterInitializationMode */
static void mav_refresh(MavInstance *m) {
    if (!m->stale || m->state != MAV_INITIALIZATION) return;
    m->stale = 0;
    (void)mav_initialize_model(m);
}

/* set String variables: all checked and copied, then applied (nothing on failure) */
static MavStatus mav_set_strings(MavInstance *m, const char *call,
                                 const MavValueReference vr[], size_t nvr,
                                 const char *const value[]) {
    size_t k;
    char **copies;
    MavStatus st = MAV_OK;
    if (!mav_check_vrs(m, call, vr, nvr, MAV_STRING, 1, &st)) return st;
    if (nvr == 0) {
        if (m->state == MAV_INITIALIZATION) m->stale = 1; /* the outputs follow (get) */
        return MAV_OK;
    }
    if (!value) return mav_refuse(m, call, "the value array is NULL");
    for (k = 0; k < nvr; ++k)
        if (!value[k])
            return mav_refuse(m, call, "refused: the value for '%s' (vr %u) is a "
                                       "NULL pointer, not a string; the value was "
                                       "not applied", MAV_VARS[vr[k]].name,
                              (unsigned)vr[k]);
    copies = (char **)calloc(nvr, sizeof *copies);
    if (!copies) return mav_fatal(m, call);
    for (k = 0; k < nvr; ++k)
        if (!(copies[k] = mav_strdup(value[k]))) {
            while (k-- > 0) free(copies[k]);
            free(copies);
            return mav_fatal(m, call);
        }
    for (k = 0; k < nvr; ++k) {
        int slot = MAV_VARS[vr[k]].slot;
        free(m->s[slot]);
        m->s[slot] = copies[k];
    }
    free(copies);
    if (m->state == MAV_INITIALIZATION) m->stale = 1; /* the outputs follow (get) */
    return MAV_OK;
}

/* ------------------------------------------------------------------ stepping */
/* "<Model> '<instance>' <step call> refused: <why>; nothing was computed (...)" as an
 * error, <why> from the printf format `fmt` */
static MavStatus mav_step_refused(MavInstance *m, double t, double dt, const char *fmt, ...) {
    va_list ap;
    char a[40], b[40], *why, *text;
    va_start(ap, fmt);
    why = mav_vformat(fmt, ap);
    va_end(ap);
    if (!why) return mav_fatal(m, MAV_API "DoStep");
    text = mav_format("%s '%s' " MAV_TXT_STEP_CALL " refused: %s; nothing was computed ("
                      MAV_TXT_STEP_NOW_ERROR ")",
                      MAV_MODEL_NAME, m->name, mav_repr(t, a), mav_repr(dt, b), why);
    free(why);
    return mav_error_text(m, text);
}

/* canHandleVariableCommunicationStepSize = false: one constant step, a whole number of
 * the declared period (mavigc.fmi.base.MavFmuBase._fixed_step_ok) */
static int mav_fixed_step_ok(MavInstance *m, double dt) {
    double n;
    if (m->has_dt) return fabs(dt - m->dt) <= MAV_TIME_RTOL * m->dt;
    n = nearbyint(dt / MAV_FIXED_PERIOD); /* Python's round(): half to even */
    if (n >= 1.0 && fabs(dt - n * MAV_FIXED_PERIOD) <= MAV_TIME_RTOL * dt) {
        m->has_dt = 1;
        m->dt = dt;
        return 1;
    }
    return 0;
}

/* one communication step [t, t + dt): the checks of mavigc.fmi.base, then the model */
static MavStatus mav_do_step(MavInstance *m, double t, double dt) {
    char a[40], b[40];
    MavStatus st;
    int k;
    if (mav_wants(m, MAV_LOG_CALLS)) /* mav_repr is not free: only when traced */
        mav_trace(m, MAV_API "DoStep(t=%s, dt=%s)", mav_repr(t, a), mav_repr(dt, b));
    if (m->state != MAV_STEP) {
        if (m->state == MAV_FATAL) return MAV_FATAL_STATUS;
        if (m->state == MAV_ERROR)
            return mav_step_refused(m, t, dt, MAV_TXT_STEP_IN_ERROR,
                                    m->failure ? m->failure : "?");
        return mav_step_refused(m, t, dt, MAV_TXT_STEP_STATE, MAV_STATE_NAMES[m->state],
                                RULE_STATES);
    }
    if (!(dt > 0.0 && dt < INFINITY)) return mav_step_refused(m, t, dt, MAV_TXT_STEP_ZERO);
    if (!(fabs(t - m->t_next) <= MAV_TIME_RTOL * (1.0 + fabs(m->t_next))))
        return mav_step_refused(m, t, dt, "currentCommunicationPoint must be %s s, where the "
                                          "last step ended (startTime before the first "
                                          "step; %s)", mav_repr(m->t_next, a), RULE_STEP);
    if (!MAV_VARIABLE_STEP && !mav_fixed_step_ok(m, dt)) {
        if (m->has_dt)
            return mav_step_refused(m, t, dt, "the communication step must stay %s s, the "
                                              "step of this run " MAV_TXT_STEP_KEEP,
                                    mav_repr(m->dt, a));
        return mav_step_refused(m, t, dt, "the communication step must be a whole number of "
                                          "the component's %s s period " MAV_TXT_STEP_PERIOD,
                                mav_repr(MAV_FIXED_PERIOD, a));
    }
    for (k = 0; k < MAV_N_STEP_INPUTS; ++k) {
        const MavVar *v = &MAV_VARS[MAV_STEP_INPUTS[k]];
        if (!isfinite(m->r[v->slot])) {
            /* name every non-finite one, as mavigc.fmi.base does */
            char list[2048];
            size_t pos = 0;
            int j;
            list[0] = '\0';
            for (j = k; j < MAV_N_STEP_INPUTS; ++j) {
                const MavVar *w = &MAV_VARS[MAV_STEP_INPUTS[j]];
                if (isfinite(m->r[w->slot])) continue;
                pos += (size_t)snprintf(list + pos, pos < sizeof list ? sizeof list - pos : 0,
                                        "%s%s '%s' = %s", pos ? ", " : "",
                                        w->causality == MAV_INPUT ? "input"
                                                                  : "tunable parameter",
                                        w->name, mav_repr(m->r[w->slot], a));
                if (pos >= sizeof list) break;
            }
            return mav_step_refused(m, t, dt, "%s is not finite; the step would compute "
                                              "garbage from it", list);
        }
    }
    if (model_step(m, t, dt) != 0) {
        char *call = mav_format(MAV_TXT_STEP_CALL, mav_repr(t, a), mav_repr(dt, b));
        if (!call) return mav_fatal(m, MAV_API "DoStep");
        st = mav_model_failed(m, call);
        free(call);
        return st;
    }
    m->t_next = t + dt;
    return MAV_OK;
}

/* ------------------------------------------------------------------ FMU state */
static void mav_put(MavBuf *b, const void *p, size_t n) {
    if (b->oom) return;
    if (b->size + n > b->cap) {
        size_t cap = b->cap ? b->cap : 1024;
        unsigned char *d;
        while (cap < b->size + n) cap *= 2;
        d = (unsigned char *)realloc(b->data, cap);
        if (!d) {
            b->oom = 1;
            return;
        }
        b->data = d;
        b->cap = cap;
    }
    memcpy(b->data + b->size, p, n);
    b->size += n;
}

static void mav_get(MavReader *r, void *p, size_t n) {
    if (r->bad || n > r->size - r->pos) {
        r->bad = 1;
        memset(p, 0, n);
        return;
    }
    memcpy(p, r->data + r->pos, n);
    r->pos += n;
}

static void mav_put_u32(MavBuf *b, uint32_t x) { mav_put(b, &x, sizeof x); }
static void mav_put_f64(MavBuf *b, double x) { mav_put(b, &x, sizeof x); }
static void mav_put_str(MavBuf *b, const char *s) {
    uint32_t n = s ? (uint32_t)strlen(s) : 0xffffffffu;
    mav_put_u32(b, n);
    if (s) mav_put(b, s, n);
}
static uint32_t mav_get_u32(MavReader *r) {
    uint32_t x;
    mav_get(r, &x, sizeof x);
    return x;
}
static double mav_get_f64(MavReader *r) {
    double x;
    mav_get(r, &x, sizeof x);
    return x;
}
/* a malloc'd copy, NULL for a NULL string (*null set), or NULL with r->bad */
static char *mav_get_str(MavReader *r, int *null) {
    uint32_t n = mav_get_u32(r);
    char *s;
    *null = 0;
    if (r->bad) return NULL;
    if (n == 0xffffffffu) {
        *null = 1;
        return NULL;
    }
    if (n > r->size - r->pos) {
        r->bad = 1;
        return NULL;
    }
    s = (char *)malloc((size_t)n + 1);
    if (!s) {
        r->bad = 1;
        return NULL;
    }
    memcpy(s, r->data + r->pos, n);
    s[n] = '\0';
    r->pos += n;
    return s;
}

/* the state object: a header and the serialised instance */
typedef struct {
    uint32_t magic;
    size_t size;
    unsigned char *data;
} MavState;

static const char MAV_STATE_TAG[8] = {'M', 'A', 'V', 'F', 'M', 'U', 'S', '1'};

static void mav_serialize(const MavInstance *m, MavBuf *b) {
    int k;
    uint32_t endian = 0x01020304u;
    mav_put(b, MAV_STATE_TAG, sizeof MAV_STATE_TAG);
    mav_put_u32(b, endian);
    mav_put_u32(b, (uint32_t)sizeof(double));
    mav_put_str(b, MAV_GUID);
    mav_put_u32(b, (uint32_t)m->state);
    mav_put_u32(b, (uint32_t)m->setup_done);
    mav_put_f64(b, m->t0);
    mav_put_f64(b, m->t_next);
    mav_put_u32(b, (uint32_t)m->has_dt);
    mav_put_f64(b, m->dt);
    mav_put_u32(b, (uint32_t)m->configured);
    mav_put_str(b, m->failure);
    mav_put(b, m->r, sizeof(double) * MAV_N_REAL);
    mav_put(b, m->i, sizeof(mav_int) * MAV_N_INTEGER);
    mav_put(b, m->b, sizeof(mav_bool) * MAV_N_BOOLEAN);
    for (k = 0; k < MAV_N_STRING; ++k) mav_put_str(b, m->s[k]);
    model_save(m, b);
}

/* the serialised instance into `m`, all or nothing: 0, or -1 (malformed: m unchanged) */
static int mav_deserialize(MavInstance *m, const unsigned char *data, size_t size,
                           const char **why) {
    MavReader r = {data, size, 0, 0};
    MavInstance tmp;
    char tag[8];
    char *guid;
    int k, null;
    uint32_t state;
    *why = "it is not a serialized state of this FMU";
    mav_get(&r, tag, sizeof tag);
    if (r.bad || memcmp(tag, MAV_STATE_TAG, sizeof tag) != 0) return -1;
    if (mav_get_u32(&r) != 0x01020304u || mav_get_u32(&r) != sizeof(double)) {
        *why = "it was made on a platform with another byte order or double format";
        return -1;
    }
    guid = mav_get_str(&r, &null);
    if (!guid || strcmp(guid, MAV_GUID) != 0) {
        free(guid);
        *why = "it was made by another FMU or another build of this one (GUID differs)";
        return -1;
    }
    free(guid);
    /* a scratch instance holds what was read until every part is known to be good */
    tmp = *m;
    tmp.md = calloc(1, sizeof(MODEL_DATA_TYPE));
    tmp.failure = NULL;
    memset(tmp.s, 0, sizeof tmp.s); /* the strings read, not m's */
    if (!tmp.md) {
        *why = "out of memory";
        return -1;
    }
    state = mav_get_u32(&r);
    tmp.state = (int)state;
    tmp.setup_done = (int)mav_get_u32(&r);
    tmp.t0 = mav_get_f64(&r);
    tmp.t_next = mav_get_f64(&r);
    tmp.has_dt = (int)mav_get_u32(&r);
    tmp.dt = mav_get_f64(&r);
    tmp.configured = (int)mav_get_u32(&r);
    tmp.failure = mav_get_str(&r, &null);
    mav_get(&r, tmp.r, sizeof(double) * MAV_N_REAL);
    mav_get(&r, tmp.i, sizeof(mav_int) * MAV_N_INTEGER);
    mav_get(&r, tmp.b, sizeof(mav_bool) * MAV_N_BOOLEAN);
    for (k = 0; k < MAV_N_STRING; ++k) {
        tmp.s[k] = mav_get_str(&r, &null);
        if (!tmp.s[k]) r.bad = 1; /* variables are never NULL */
    }
    if (!r.bad && state <= MAV_TERMINATED && model_load(&tmp, &r) == 0 && !r.bad &&
        r.pos == r.size) {
        /* commit */
        mav_release_data(m);
        m->md = tmp.md;
        m->failure = tmp.failure;
        m->state = tmp.state;
        m->setup_done = tmp.setup_done;
        m->t0 = tmp.t0;
        m->t_next = tmp.t_next;
        m->has_dt = tmp.has_dt;
        m->dt = tmp.dt;
        m->configured = tmp.configured;
        memcpy(m->r, tmp.r, sizeof m->r);
        memcpy(m->i, tmp.i, sizeof m->i);
        memcpy(m->b, tmp.b, sizeof m->b);
        memcpy(m->s, tmp.s, sizeof m->s);
        return 0;
    }
    mav_release_data(&tmp);
    *why = "it is truncated or damaged";
    return -1;
}

static MavState *mav_state_of(void *s) {
    MavState *st = (MavState *)s;
    return (st && st->magic == MAV_STATE_MAGIC) ? st : NULL;
}

/* the FMU-state calls, for either API: `call` names the function in messages */
static MavStatus mav_state_get(MavInstance *m, const char *call, void **FMUstate) {
    MavBuf b = {NULL, 0, 0, 0};
    MavState *st;
    mav_trace(m, "%s()", call);
    if (!FMUstate) return mav_refuse(m, call, "the FMUstate pointer is NULL");
    if (*FMUstate && !mav_state_of(*FMUstate))
        return mav_refuse(m, call, "*FMUstate is neither NULL nor a state of "
                                   "this FMU " MAV_TXT_STATE_OVERWRITE);
    mav_serialize(m, &b);
    if (b.oom) {
        free(b.data);
        return mav_fatal(m, call);
    }
    st = (MavState *)*FMUstate;
    if (!st) {
        st = (MavState *)calloc(1, sizeof *st);
        if (!st) {
            free(b.data);
            return mav_fatal(m, call);
        }
        st->magic = MAV_STATE_MAGIC;
    }
    free(st->data);
    st->data = b.data;
    st->size = b.size;
    *FMUstate = st;
    return MAV_OK;
}

static MavStatus mav_state_set(MavInstance *m, const char *call, void *FMUstate) {
    MavState *st;
    const char *why;
    mav_trace(m, "%s()", call);
    st = mav_state_of(FMUstate);
    if (!st)
        return mav_refuse(m, call, "refused: FMUstate is not a state of this "
                                   "FMU (NULL, freed or foreign)");
    if (mav_deserialize(m, st->data, st->size, &why) != 0)
        return mav_refuse(m, call, "refused: %s", why);
    return MAV_OK;
}

static MavStatus mav_state_free(MavInstance *m, const char *call, void **FMUstate) {
    MavState *st;
    mav_trace(m, "%s()", call);
    if (!FMUstate || !*FMUstate) return MAV_OK; /* nothing to free */
    st = mav_state_of(*FMUstate);
    if (!st) return mav_refuse(m, call, "*FMUstate is not a state of this FMU");
    st->magic = 0;
    free(st->data);
    free(st);
    *FMUstate = NULL;
    return MAV_OK;
}

static MavStatus mav_state_size(MavInstance *m, const char *call, void *FMUstate,
                                size_t *size) {
    MavState *st = mav_state_of(FMUstate);
    if (!st || !size)
        return mav_refuse(m, call, "FMUstate is not a state of this FMU, or size is NULL");
    *size = st->size;
    return MAV_OK;
}

static MavStatus mav_state_serialize(MavInstance *m, const char *call, void *FMUstate,
                                     unsigned char serializedState[], size_t size,
                                     const char *size_call) {
    MavState *st = mav_state_of(FMUstate);
    if (!st || !serializedState)
        return mav_refuse(m, call, "FMUstate is not a state of this FMU, "
                                   "or serializedState is NULL");
    if (size < st->size)
        return mav_refuse(m, call, "size %zu is smaller than the state (%zu bytes; %s)", size,
                          st->size, size_call);
    memcpy(serializedState, st->data, st->size);
    return MAV_OK;
}

static MavStatus mav_state_deserialize(MavInstance *m, const char *call,
                                       const unsigned char serializedState[], size_t size,
                                       void **FMUstate) {
    MavState *st;
    MavInstance probe;
    const char *why;
    int bad;
    if (!serializedState || !FMUstate)
        return mav_refuse(m, call, "serializedState or FMUstate is NULL");
    /* check the bytes by reading them into a scratch copy of the instance */
    memset(&probe, 0, sizeof probe);
    probe.magic = MAV_MAGIC;
    probe.md = calloc(1, sizeof(MODEL_DATA_TYPE));
    if (!probe.md) return mav_fatal(m, call);
    bad = mav_deserialize(&probe, serializedState, size, &why) != 0;
    mav_release_data(&probe);
    if (bad) return mav_refuse(m, call, "refused: %s", why);
    st = (MavState *)calloc(1, sizeof *st);
    if (st) st->data = (unsigned char *)malloc(size ? size : 1);
    if (!st || !st->data) {
        free(st);
        return mav_fatal(m, call);
    }
    st->magic = MAV_STATE_MAGIC;
    memcpy(st->data, serializedState, size);
    st->size = size;
    *FMUstate = st;
    return MAV_OK;
}

#ifndef MAV_FMI3
/* ================================================================== the FMI 2.0 API */
/* ------------------------------------------------------------------ FMI: common */
FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                                           size_t nCategories, const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", ALL_BUT_FATAL)
    (void)st_;
    return mav_debug_logging(m, "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories,
                             categories);
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    MavInstance *m;
    const char *name = instanceName ? instanceName : "";
    (void)visible;
    if (!functions || !functions->logger) return NULL; /* nobody to tell */
#define INSTANTIATE_FAILS(...)                                                             \
    do {                                                                                   \
        char *t_ = mav_format(__VA_ARGS__);                                                \
        functions->logger(functions->componentEnvironment, name, fmi2Error,                \
                          "logStatusError", "%s", t_ ? t_ : "fmi2Instantiate failed");      \
        free(t_);                                                                          \
        return NULL;                                                                       \
    } while (0)
    if (!instanceName || !instanceName[0])
        INSTANTIATE_FAILS("%s fmi2Instantiate: instanceName must be a non-empty string "
                          "(FMI 2.0 section 2.1.5)", MAV_MODEL_NAME);
    if (fmuType != fmi2CoSimulation)
        INSTANTIATE_FAILS("%s '%s' fmi2Instantiate: fmuType %d is not fmi2CoSimulation (%d): "
                          "this FMU implements co-simulation only", MAV_MODEL_NAME, name,
                          (int)fmuType, (int)fmi2CoSimulation);
    if (!fmuGUID || strcmp(fmuGUID, MAV_GUID) != 0)
        INSTANTIATE_FAILS("%s '%s' fmi2Instantiate: fmuGUID '%s' is not this binary's GUID "
                          "'%s': the modelDescription.xml and the binary are from different "
                          "builds", MAV_MODEL_NAME, name, fmuGUID ? fmuGUID : "(NULL)",
                          MAV_GUID);
#undef INSTANTIATE_FAILS
    m = mav_new_instance(instanceName, fmuResourceLocation, loggingOn != fmi2False);
    if (!m) {
        functions->logger(functions->componentEnvironment, name, fmi2Fatal,
                          "logStatusFatal", "fmi2Instantiate: out of memory");
        return NULL;
    }
    m->logger = functions->logger;
    m->env = functions->componentEnvironment;
    mav_trace(m, "fmi2Instantiate(GUID %s, resources %s)", fmuGUID,
              fmuResourceLocation ? fmuResourceLocation : "(NULL)");
    return m;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    MavInstance *m = mav_of(c);
    if (!m) return;
    mav_trace(m, "fmi2FreeInstance()");
    mav_free_instance(m);
}

/* ------------------------------------------------------------------ initialisation */
FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    char a[40];
    BEGIN("fmi2SetupExperiment", MAV_BIT(MAV_INSTANTIATED))
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (mav_wants(m, MAV_LOG_CALLS))
        mav_trace(m, "fmi2SetupExperiment(startTime=%s)", mav_repr(startTime, a));
    if (m->setup_done)
        return mav_refuse(m, "fmi2SetupExperiment", "called twice; fmi2SetupExperiment is "
                                                   "allowed once, in state Instantiated (%s)",
                          RULE_STATES);
    if (!isfinite(startTime))
        return mav_refuse(m, "fmi2SetupExperiment", "startTime = %s s is not finite",
                          mav_repr(startTime, a));
    m->t0 = startTime;
    m->setup_done = 1;
    return st_;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN("fmi2EnterInitializationMode", MAV_BIT(MAV_INSTANTIATED))
    mav_trace(m, "fmi2EnterInitializationMode()");
    mav_enter_initialization(m);
    return st_;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    BEGIN("fmi2ExitInitializationMode", MAV_BIT(MAV_INITIALIZATION))
    (void)st_;
    mav_trace(m, "fmi2ExitInitializationMode()");
    return mav_exit_initialization(m, "fmi2ExitInitializationMode");
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN("fmi2Terminate", MAV_BIT(MAV_STEP))
    mav_trace(m, "fmi2Terminate()");
    m->state = MAV_TERMINATED;
    return st_;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN("fmi2Reset", ALL_BUT_FATAL)
    (void)st_;
    mav_trace(m, "fmi2Reset()");
    return mav_reset(m, "fmi2Reset");
}

/* ------------------------------------------------------------------ get / set */
#define GETTER(FN, CTYPE, TYPE, STORE, CONV)                                                 \
    FMI2_Export fmi2Status FN(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,  \
                              CTYPE value[]) {                                             \
        size_t k;                                                                          \
        BEGIN(#FN, ALL_BUT_FATAL)                                                          \
        mav_trace(m, #FN "(nvr=%zu)", nvr);                                                \
        mav_refresh(m);                                                                    \
        if (!mav_check_vrs(m, #FN, vr, nvr, TYPE, 0, &st_)) return st_;                    \
        if (nvr > 0 && !value) return mav_refuse(m, #FN, "the value array is NULL");      \
        for (k = 0; k < nvr; ++k) value[k] = CONV(m->STORE[MAV_VARS[vr[k]].slot]);          \
        return fmi2OK;                                                                     \
    }
#define AS_IS(x) (x)
GETTER(fmi2GetReal, fmi2Real, MAV_REAL, r, AS_IS)
GETTER(fmi2GetInteger, fmi2Integer, MAV_INTEGER, i, AS_IS)
GETTER(fmi2GetBoolean, fmi2Boolean, MAV_BOOLEAN, b, AS_IS)
GETTER(fmi2GetString, fmi2String, MAV_STRING, s, AS_IS)

#define SETTER(FN, CTYPE, TYPE, STORE, CONV)                                                 \
    FMI2_Export fmi2Status FN(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,  \
                              const CTYPE value[]) {                                       \
        size_t k;                                                                          \
        BEGIN(#FN, ALL_BUT_FATAL)                                                          \
        mav_trace(m, #FN "(nvr=%zu)", nvr);                                                \
        if (!mav_check_vrs(m, #FN, vr, nvr, TYPE, 1, &st_)) return st_;                    \
        if (nvr > 0 && !value) return mav_refuse(m, #FN, "the value array is NULL");      \
        for (k = 0; k < nvr; ++k) m->STORE[MAV_VARS[vr[k]].slot] = CONV(value[k]);          \
        if (m->state == MAV_INITIALIZATION) m->stale = 1; /* the outputs follow (get) */   \
        return fmi2OK;                                                                     \
    }
#define AS_BOOL(x) ((x) != fmi2False ? MAV_TRUE : MAV_FALSE)
SETTER(fmi2SetReal, fmi2Real, MAV_REAL, r, AS_IS)
SETTER(fmi2SetInteger, fmi2Integer, MAV_INTEGER, i, AS_IS)
SETTER(fmi2SetBoolean, fmi2Boolean, MAV_BOOLEAN, b, AS_BOOL)

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, const fmi2String value[]) {
    BEGIN("fmi2SetString", ALL_BUT_FATAL)
    (void)st_;
    mav_trace(m, "fmi2SetString(nvr=%zu)", nvr);
    return mav_set_strings(m, "fmi2SetString", vr, nvr, value);
}

/* ------------------------------------------------------------------ stepping */
FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    MavInstance *m = mav_of(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!m) return fmi2Error;
    return mav_do_step(m, currentCommunicationPoint, communicationStepSize);
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    BEGIN("fmi2CancelStep", NOT_ERROR)
    return mav_refuse(m, "fmi2CancelStep", "refused: fmi2DoStep never returns fmi2Pending "
                                           "here, so there is no step to cancel (FMI 2.0 "
                                           "section 4.2.2)");
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c,
                                                   const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[],
                                                   const fmi2Real value[]) {
    BEGIN("fmi2SetRealInputDerivatives", NOT_ERROR)
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return mav_refuse(m, "fmi2SetRealInputDerivatives",
                      "refused: canInterpolateInputs = false (inputs are held over a step)");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c,
                                                    const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[],
                                                    fmi2Real value[]) {
    BEGIN("fmi2GetRealOutputDerivatives", NOT_ERROR)
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return mav_refuse(m, "fmi2GetRealOutputDerivatives",
                      "refused: maxOutputDerivativeOrder = 0 (no output derivatives)");
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                    const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[]) {
    BEGIN("fmi2GetDirectionalDerivative", NOT_ERROR)
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return mav_refuse(m, "fmi2GetDirectionalDerivative",
                      "refused: providesDirectionalDerivative = false");
}

/* fmi2Get<Type>Status: the status kind KNOWN (an expression of s, 0: none) answered
 * with ANSWER; any other kind, or value NULL, fmi2Discard with a logStatusDiscard line
 * "<FN>: <WHY>" */
#define STATUS_GETTER(FN, CTYPE, KNOWN, ANSWER, WHY)                                        \
    FMI2_Export fmi2Status FN(fmi2Component c, const fmi2StatusKind s, CTYPE *value) {     \
        BEGIN(#FN, ALL_BUT_FATAL)                                                          \
        (void)s;                                                                           \
        if ((KNOWN) && value) {                                                            \
            *value = (ANSWER);                                                             \
            return fmi2OK;                                                                 \
        }                                                                                  \
        mav_emit(m, fmi2Discard, MAV_LOG_DISCARD, #FN ": " WHY);                           \
        return fmi2Discard;                                                                \
    }
STATUS_GETTER(fmi2GetStatus, fmi2Status, 0, fmi2OK, "no asynchronous step (fmi2DoStep never "
              "returns fmi2Pending): no status to give")
STATUS_GETTER(fmi2GetRealStatus, fmi2Real, s == fmi2LastSuccessfulTime,
              m->t_next /* where the last successful step ended */,
              "only fmi2LastSuccessfulTime is available")
STATUS_GETTER(fmi2GetIntegerStatus, fmi2Integer, 0, 0, "no integer status")
STATUS_GETTER(fmi2GetBooleanStatus, fmi2Boolean, s == fmi2Terminated,
              fmi2False /* the FMU never asks to end the simulation */,
              "only fmi2Terminated is available")
STATUS_GETTER(fmi2GetStringStatus, fmi2String, 0, NULL, "no string status")

/* ------------------------------------------------------------------ FMU state */
FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2GetFMUstate", NOT_ERROR)
    (void)st_;
    return mav_state_get(m, "fmi2GetFMUstate", FMUstate);
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    BEGIN("fmi2SetFMUstate", ALL_BUT_FATAL)
    (void)st_;
    return mav_state_set(m, "fmi2SetFMUstate", FMUstate);
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    MavInstance *m = mav_of(c);
    if (!m) return fmi2Error;
    return mav_state_free(m, "fmi2FreeFMUstate", FMUstate);
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate,
                                                  size_t *size) {
    BEGIN("fmi2SerializedFMUstateSize", ALL_BUT_FATAL)
    (void)st_;
    return mav_state_size(m, "fmi2SerializedFMUstateSize", FMUstate, size);
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size) {
    BEGIN("fmi2SerializeFMUstate", ALL_BUT_FATAL)
    (void)st_;
    return mav_state_serialize(m, "fmi2SerializeFMUstate", FMUstate,
                               (unsigned char *)serializedState, size,
                               "fmi2SerializedFMUstateSize");
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c,
                                               const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate) {
    BEGIN("fmi2DeSerializeFMUstate", ALL_BUT_FATAL)
    (void)st_;
    return mav_state_deserialize(m, "fmi2DeSerializeFMUstate",
                                 (const unsigned char *)serializedState, size, FMUstate);
}
#endif /* !MAV_FMI3: the FMI 2.0 API */
