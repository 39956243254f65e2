/* mavfmu_toml.c: a TOML 1.0 reader for the data files of the native mav-igc FMUs.
 *
 * It builds the same document as Python's tomllib for what the project's data files use
 * (tables, key/value pairs, inline tables, arrays, basic and literal strings, integers in
 * every base, floats with inf/nan, booleans, comments) and rejects what it does not read
 * with a message: multi-line strings and dates/times ("not supported by this reader").
 * Syntax errors name the line. Strings must be UTF-8; numbers are converted as Python
 * converts them (strtod: correctly rounded, like float()).
 *
 * Included into one FMU's translation unit; everything is static.
 */

enum { TOML_TABLE, TOML_ARRAY, TOML_STRING, TOML_INTEGER, TOML_FLOAT, TOML_BOOL };

typedef struct TomlValue {
    int kind;
    double num;              /* INTEGER (as Python's float(int)), FLOAT */
    int boolean;             /* BOOL */
    char *str;               /* STRING: UTF-8, NUL-terminated (no NUL inside: checked) */
    size_t n, cap;           /* TABLE / ARRAY: number of items */
    char **keys;             /* TABLE: keys in document order */
    struct TomlValue **items;
    int header;              /* TABLE: defined by a [header] (not inline, not implicit) */
    int is_inline;           /* TABLE / ARRAY written inline: closed to later additions */
    char *digits;            /* INTEGER: the decimal text (for messages), FLOAT: as written */
    int dotted;              /* TABLE: created by a dotted key (no [header] may define it) */
} TomlValue;

typedef struct {
    const char *p, *end;
    int line;
    char err[300];
} TomlParser;

static void toml_free(TomlValue *v) {
    size_t k;
    if (!v) return;
    for (k = 0; k < v->n; ++k) {
        if (v->keys) free(v->keys[k]);
        toml_free(v->items[k]);
    }
    free(v->keys);
    free(v->items);
    free(v->str);
    free(v->digits);
    free(v);
}

static TomlValue *toml_new(int kind) {
    TomlValue *v = (TomlValue *)calloc(1, sizeof *v);
    if (v) v->kind = kind;
    return v;
}

static int toml_fail(TomlParser *P, const char *fmt, ...) {
    va_list ap;
    int n;
    if (P->err[0]) return -1;
    n = snprintf(P->err, sizeof P->err, "line %d: ", P->line);
    va_start(ap, fmt);
    vsnprintf(P->err + n, sizeof P->err - (size_t)n, fmt, ap);
    va_end(ap);
    return -1;
}

static int toml_push(TomlParser *P, TomlValue *t, char *key, TomlValue *item) {
    if (t->n == t->cap) {
        size_t cap = t->cap ? 2 * t->cap : 8;
        TomlValue **items = (TomlValue **)realloc(t->items, cap * sizeof *items);
        if (!items) return toml_fail(P, "out of memory");
        t->items = items;
        if (t->kind == TOML_TABLE) {
            char **keys = (char **)realloc(t->keys, cap * sizeof *keys);
            if (!keys) return toml_fail(P, "out of memory");
            t->keys = keys;
        }
        t->cap = cap;
    }
    if (t->kind == TOML_TABLE) t->keys[t->n] = key;
    t->items[t->n++] = item;
    return 0;
}

static TomlValue *toml_lookup(const TomlValue *t, const char *key) {
    size_t k;
    for (k = 0; k < t->n; ++k)
        if (strcmp(t->keys[k], key) == 0) return t->items[k];
    return NULL;
}

/* ------------------------------------------------------------------ UTF-8 */
/* length of the valid UTF-8 sequence at s (1..4), 0 if invalid; its code point in *out */
static int toml_utf8_decode(const unsigned char *s, const unsigned char *end,
                            unsigned long *out) {
    unsigned c = s[0], cp;
    int n, k;
    if (c < 0x80) {
        *out = c;
        return 1;
    }
    if (c >= 0xc2 && c <= 0xdf) n = 2, cp = c & 0x1f;
    else if (c >= 0xe0 && c <= 0xef) n = 3, cp = c & 0x0f;
    else if (c >= 0xf0 && c <= 0xf4) n = 4, cp = c & 0x07;
    else return 0;
    if (end - s < n) return 0;
    for (k = 1; k < n; ++k) {
        if ((s[k] & 0xc0) != 0x80) return 0;
        cp = (cp << 6) | (s[k] & 0x3f);
    }
    if ((n == 3 && cp < 0x800) || (n == 4 && (cp < 0x10000 || cp > 0x10ffff)) ||
        (cp >= 0xd800 && cp <= 0xdfff))
        return 0;
    *out = cp;
    return n;
}

static int toml_utf8_len(const unsigned char *s, const unsigned char *end) {
    unsigned long cp;
    return toml_utf8_decode(s, end, &cp);
}

static int toml_put_utf8(char *out, unsigned long cp) {
    if (cp < 0x80) { out[0] = (char)cp; return 1; }
    if (cp < 0x800) {
        out[0] = (char)(0xc0 | (cp >> 6)); out[1] = (char)(0x80 | (cp & 0x3f)); return 2;
    }
    if (cp < 0x10000) {
        out[0] = (char)(0xe0 | (cp >> 12)); out[1] = (char)(0x80 | ((cp >> 6) & 0x3f));
        out[2] = (char)(0x80 | (cp & 0x3f)); return 3;
    }
    out[0] = (char)(0xf0 | (cp >> 18)); out[1] = (char)(0x80 | ((cp >> 12) & 0x3f));
    out[2] = (char)(0x80 | ((cp >> 6) & 0x3f)); out[3] = (char)(0x80 | (cp & 0x3f));
    return 4;
}

/* ------------------------------------------------------------------ lexing */
static void toml_ws(TomlParser *P) {
    while (P->p < P->end && (*P->p == ' ' || *P->p == '\t')) ++P->p;
}

/* whitespace, then an optional comment; must end the line (or the file) */
static int toml_eol(TomlParser *P) {
    toml_ws(P);
    if (P->p < P->end && *P->p == '#') {
        while (P->p < P->end && *P->p != '\n') {
            unsigned char c = (unsigned char)*P->p;
            if ((c < 0x20 && c != '\t' && !(c == '\r' && P->p + 1 < P->end && P->p[1] == '\n'))
                || c == 0x7f)
                return toml_fail(P, "a control character in a comment");
            ++P->p;
        }
    }
    if (P->p < P->end && *P->p == '\r' && P->p + 1 < P->end && P->p[1] == '\n') ++P->p;
    if (P->p < P->end && *P->p != '\n') return toml_fail(P, "expected the end of the line");
    if (P->p < P->end) {
        ++P->p;
        ++P->line;
    }
    return 0;
}

/* blank lines, comments and newlines (inside arrays) */
static int toml_skip_all(TomlParser *P) {
    for (;;) {
        toml_ws(P);
        if (P->p < P->end && (*P->p == '#' || *P->p == '\n' || *P->p == '\r')) {
            if (toml_eol(P) != 0) return -1;
            continue;
        }
        return 0;
    }
}

/* the next character is c: step over it (1), else 0 */
static int toml_take(TomlParser *P, char c) {
    if (P->p >= P->end || *P->p != c) return 0;
    ++P->p;
    return 1;
}

static int toml_bare_char(char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
           c == '_' || c == '-';
}

static char *toml_string(TomlParser *P); /* below */

/* one key part: bare or quoted */
static char *toml_key_part(TomlParser *P) {
    const char *s = P->p;
    char *k;
    toml_ws(P);
    s = P->p;
    if (P->p < P->end && (*P->p == '"' || *P->p == '\'')) return toml_string(P);
    while (P->p < P->end && toml_bare_char(*P->p)) ++P->p;
    if (P->p == s) {
        toml_fail(P, "expected a key");
        return NULL;
    }
    k = (char *)malloc((size_t)(P->p - s) + 1);
    if (!k) {
        toml_fail(P, "out of memory");
        return NULL;
    }
    memcpy(k, s, (size_t)(P->p - s));
    k[P->p - s] = '\0';
    return k;
}

/* a dotted key: parts[] (at most `max`), returns the count or -1 */
static int toml_key(TomlParser *P, char **parts, int max) {
    int n = 0;
    for (;;) {
        char *k = toml_key_part(P);
        if (!k) goto fail;
        if (n == max) {
            free(k);
            toml_fail(P, "a key with more than %d dotted parts", max);
            goto fail;
        }
        parts[n++] = k;
        toml_ws(P);
        if (!toml_take(P, '.')) return n;
    }
fail:
    while (n > 0) free(parts[--n]);
    return -1;
}

static int toml_hex(TomlParser *P, int n, unsigned long *cp) {
    int k;
    *cp = 0;
    for (k = 0; k < n; ++k) {
        char c = P->p < P->end ? *P->p : '\0';
        int d = (c >= '0' && c <= '9') ? c - '0' : (c >= 'a' && c <= 'f') ? c - 'a' + 10
                : (c >= 'A' && c <= 'F') ? c - 'A' + 10 : -1;
        if (d < 0) return toml_fail(P, "a \\u or \\U escape needs %d hex digits", n);
        *cp = *cp * 16 + (unsigned long)d;
        ++P->p;
    }
    if (*cp > 0x10ffff || (*cp >= 0xd800 && *cp <= 0xdfff))
        return toml_fail(P, "the escape is not a Unicode scalar value");
    return 0;
}

/* a basic "..." or literal '...' string (single line); NULL on error */
static char *toml_string(TomlParser *P) {
    char q = *P->p, *out, *o;
    const char *s;
    if (P->end - P->p >= 3 && P->p[1] == q && P->p[2] == q) {
        toml_fail(P, "a multi-line string (not supported by this reader)");
        return NULL;
    }
    ++P->p;
    s = P->p;
    out = (char *)malloc((size_t)(P->end - s) + 1);
    if (!out) {
        toml_fail(P, "out of memory");
        return NULL;
    }
    o = out;
    while (P->p < P->end && *P->p != q) {
        unsigned char c = (unsigned char)*P->p;
        int n;
        if (c == '\n' || c == '\r') break;
        if ((c < 0x20 && c != '\t') || c == 0x7f) {
            toml_fail(P, "a control character in a string");
            goto fail;
        }
        if (q == '"' && c == '\\') {
            unsigned long cp;
            char e = P->p + 1 < P->end ? P->p[1] : '\0';
            P->p += 2;
            switch (e) {
            case 'b': *o++ = '\b'; break;
            case 't': *o++ = '\t'; break;
            case 'n': *o++ = '\n'; break;
            case 'f': *o++ = '\f'; break;
            case 'r': *o++ = '\r'; break;
            case '"': *o++ = '"'; break;
            case '\\': *o++ = '\\'; break;
            case 'u':
            case 'U':
                if (toml_hex(P, e == 'u' ? 4 : 8, &cp) != 0) goto fail;
                if (cp == 0) {
                    toml_fail(P, "a NUL character in a string (not supported by this reader)");
                    goto fail;
                }
                o += toml_put_utf8(o, cp);
                break;
            default:
                toml_fail(P, "an unknown escape sequence in a string");
                goto fail;
            }
            continue;
        }
        n = toml_utf8_len((const unsigned char *)P->p, (const unsigned char *)P->end);
        if (n == 0) {
            toml_fail(P, "a string that is not valid UTF-8");
            goto fail;
        }
        memcpy(o, P->p, (size_t)n);
        o += n;
        P->p += n;
    }
    if (P->p >= P->end || *P->p != q) {
        toml_fail(P, "an unterminated string");
        goto fail;
    }
    ++P->p;
    *o = '\0';
    return out;
fail:
    free(out);
    return NULL;
}

/* digits with single underscores between digits; appends the digits to out */
static int toml_digits(TomlParser *P, int base, char *out, size_t *len, size_t cap) {
    int any = 0, prev_us = 0;
    for (;;) {
        char c = P->p < P->end ? *P->p : '\0';
        int d = (c >= '0' && c <= '9') ? c - '0' : (c >= 'a' && c <= 'f') ? c - 'a' + 10
                : (c >= 'A' && c <= 'F') ? c - 'A' + 10 : -1;
        if (c == '_') {
            if (!any || prev_us) return toml_fail(P, "a misplaced '_' in a number");
            prev_us = 1;
            ++P->p;
            continue;
        }
        if (d < 0 || d >= base) break;
        if (*len + 1 >= cap) return toml_fail(P, "a number that is too long");
        out[(*len)++] = c;
        any = 1;
        prev_us = 0;
        ++P->p;
    }
    if (!any) return toml_fail(P, "a number without digits");
    if (prev_us) return toml_fail(P, "a misplaced '_' in a number");
    out[*len] = '\0';
    return 0;
}

static TomlValue *toml_number(TomlParser *P) {
    char buf[400];
    size_t len = 0;
    TomlValue *v;
    int is_float = 0;
    const char *start = P->p;
    if (P->p < P->end && (*P->p == '+' || *P->p == '-')) buf[len++] = *P->p++;
    if (P->end - P->p >= 3 && (strncmp(P->p, "inf", 3) == 0 || strncmp(P->p, "nan", 3) == 0)) {
        v = toml_new(TOML_FLOAT);
        if (!v) return NULL;
        v->num = P->p[0] == 'i' ? (buf[0] == '-' ? -INFINITY : INFINITY) : NAN;
        P->p += 3;
        v->digits = (char *)malloc((size_t)(P->p - start) + 1);
        if (v->digits) {
            memcpy(v->digits, start, (size_t)(P->p - start));
            v->digits[P->p - start] = '\0';
        }
        return v;
    }
    if (len == 0 && P->end - P->p >= 2 && P->p[0] == '0' &&
        (P->p[1] == 'x' || P->p[1] == 'o' || P->p[1] == 'b')) {
        int base = P->p[1] == 'x' ? 16 : P->p[1] == 'o' ? 8 : 2;
        uint64_t acc = 0;
        size_t k;
        P->p += 2;
        if (toml_digits(P, base, buf, &len, sizeof buf) != 0) return NULL;
        for (k = 0; k < len; ++k) {
            int d = (buf[k] >= '0' && buf[k] <= '9') ? buf[k] - '0'
                    : (buf[k] | 0x20) - 'a' + 10;
            if (acc > (UINT64_MAX - (uint64_t)d) / (uint64_t)base) {
                toml_fail(P, "an integer beyond 64 bits (not supported by this reader)");
                return NULL;
            }
            acc = acc * (uint64_t)base + (uint64_t)d;
        }
        v = toml_new(TOML_INTEGER);
        if (!v) return NULL;
        v->num = (double)acc;
        v->digits = mav_format("%llu", (unsigned long long)acc);
        return v;
    }
    {
        size_t int_start = len;
        if (toml_digits(P, 10, buf, &len, sizeof buf) != 0) return NULL;
        if (P->p < P->end && (*P->p == '-' || *P->p == ':')) {
            toml_fail(P, "a date or time (not supported by this reader)");
            return NULL;
        }
        if (buf[int_start] == '0' && len - int_start > 1) {
            toml_fail(P, "a number with a leading zero");
            return NULL;
        }
    }
    if (P->p < P->end && *P->p == '.') {
        is_float = 1;
        buf[len++] = *P->p++;
        if (toml_digits(P, 10, buf, &len, sizeof buf) != 0) return NULL;
    }
    if (P->p < P->end && (*P->p == 'e' || *P->p == 'E')) {
        is_float = 1;
        buf[len++] = *P->p++;
        if (P->p < P->end && (*P->p == '+' || *P->p == '-')) buf[len++] = *P->p++;
        if (toml_digits(P, 10, buf, &len, sizeof buf) != 0) return NULL;
    }
    if (P->p < P->end && (*P->p == '-' || *P->p == ':' || *P->p == 'T')) {
        toml_fail(P, "a date or time (not supported by this reader)");
        return NULL;
    }
    v = toml_new(is_float ? TOML_FLOAT : TOML_INTEGER);
    if (!v) return NULL;
    v->num = strtod(buf, NULL); /* correctly rounded, as Python's float() */
    if (!is_float && v->num == 0.0) v->num = 0.0; /* float(int("-0")) is +0.0 */
    v->digits = (char *)malloc(len + 1);
    if (v->digits) {
        memcpy(v->digits, buf, len);
        v->digits[len] = '\0';
        if (!is_float && v->digits[0] == '+') memmove(v->digits, v->digits + 1, len);
        if (!is_float && v->num == 0.0) strcpy(v->digits, "0"); /* str(int("-0")) */
    }
    return v;
}

static TomlValue *toml_value(TomlParser *P, int depth);

static int toml_table_set(TomlParser *P, TomlValue *t, char **parts, int n, TomlValue *v);

/* `key = value` into table t (a value at nesting `depth`); 0 or -1 */
static int toml_key_value(TomlParser *P, TomlValue *t, int depth) {
    char *parts[8];
    int n = toml_key(P, parts, 8);
    TomlValue *v;
    if (n < 0) return -1;
    toml_ws(P);
    if (!toml_take(P, '=')) {
        while (n > 0) free(parts[--n]);
        return toml_fail(P, "expected '=' after a key");
    }
    toml_ws(P);
    v = toml_value(P, depth);
    if (!v || toml_table_set(P, t, parts, n, v) != 0) {
        while (n > 0) free(parts[--n]);
        toml_free(v);
        return -1;
    }
    return 0;
}

static TomlValue *toml_inline_table(TomlParser *P, int depth) {
    TomlValue *t = toml_new(TOML_TABLE);
    if (!t) return NULL;
    t->is_inline = 1;
    ++P->p; /* { */
    toml_ws(P);
    if (toml_take(P, '}')) return t;
    for (;;) {
        if (toml_key_value(P, t, depth + 1) != 0) break;
        toml_ws(P);
        if (toml_take(P, ',')) {
            toml_ws(P);
            if (P->p < P->end && *P->p == '}') {
                toml_fail(P, "a trailing comma in an inline table");
                break;
            }
            continue;
        }
        if (toml_take(P, '}')) return t;
        toml_fail(P, "expected ',' or '}' in an inline table");
        break;
    }
    toml_free(t);
    return NULL;
}

static TomlValue *toml_array(TomlParser *P, int depth) {
    TomlValue *a = toml_new(TOML_ARRAY);
    if (!a) return NULL;
    a->is_inline = 1;
    ++P->p; /* [ */
    for (;;) {
        TomlValue *v;
        if (toml_skip_all(P) != 0) break;
        if (toml_take(P, ']')) return a;
        v = toml_value(P, depth + 1);
        if (!v || toml_push(P, a, NULL, v) != 0) {
            toml_free(v);
            break;
        }
        if (toml_skip_all(P) != 0) break;
        if (toml_take(P, ',')) continue;
        if (toml_take(P, ']')) return a;
        toml_fail(P, "expected ',' or ']' in an array");
        break;
    }
    toml_free(a);
    return NULL;
}

static TomlValue *toml_value(TomlParser *P, int depth) {
    TomlValue *v;
    char c;
    if (depth > 32) {
        toml_fail(P, "values nested too deeply");
        return NULL;
    }
    if (P->p >= P->end) {
        toml_fail(P, "expected a value");
        return NULL;
    }
    c = *P->p;
    if (c == '"' || c == '\'') {
        char *s = toml_string(P);
        if (!s) return NULL;
        v = toml_new(TOML_STRING);
        if (!v) {
            free(s);
            return NULL;
        }
        v->str = s;
        return v;
    }
    if (c == '{') return toml_inline_table(P, depth);
    if (c == '[') return toml_array(P, depth);
    if (P->end - P->p >= 4 && strncmp(P->p, "true", 4) == 0 &&
        !(P->end - P->p > 4 && toml_bare_char(P->p[4]))) {
        P->p += 4;
        v = toml_new(TOML_BOOL);
        if (v) v->boolean = 1;
        return v;
    }
    if (P->end - P->p >= 5 && strncmp(P->p, "false", 5) == 0 &&
        !(P->end - P->p > 5 && toml_bare_char(P->p[5]))) {
        P->p += 5;
        return toml_new(TOML_BOOL);
    }
    if (c == '+' || c == '-' || (c >= '0' && c <= '9') || c == 'i' || c == 'n') {
        v = toml_number(P);
        if (v && P->p < P->end && toml_bare_char(*P->p)) {
            toml_free(v);
            toml_fail(P, "an invalid value");
            return NULL;
        }
        return v;
    }
    toml_fail(P, "an invalid value");
    return NULL;
}

/* t's item *key, a new empty table if t has none (*created); *key is then t's or freed
 * (NULL). NULL: out of memory (*key left to the caller) */
static TomlValue *toml_sub(TomlParser *P, TomlValue *t, char **key, int *created) {
    TomlValue *sub = toml_lookup(t, *key);
    *created = !sub;
    if (sub) {
        free(*key);
    } else {
        sub = toml_new(TOML_TABLE);
        if (!sub || toml_push(P, t, *key, sub) != 0) {
            toml_free(sub);
            return NULL;
        }
    }
    *key = NULL;
    return sub;
}

/* t[parts...] = v, creating implicit tables for dotted keys; duplicates are errors */
static int toml_table_set(TomlParser *P, TomlValue *t, char **parts, int n, TomlValue *v) {
    int k, created;
    for (k = 0; k < n - 1; ++k) {
        TomlValue *sub = toml_sub(P, t, &parts[k], &created);
        if (!sub) return -1;
        if (created)
            sub->dotted = 1;
        else if (sub->kind != TOML_TABLE || sub->is_inline || sub->header)
            return toml_fail(P, "a dotted key into a value that is already defined");
        t = sub;
    }
    if (toml_lookup(t, parts[n - 1])) return toml_fail(P, "the key '%s' defined twice",
                                                        parts[n - 1]);
    if (toml_push(P, t, parts[n - 1], v) != 0) return -1;
    parts[n - 1] = NULL;
    return 0;
}

/* the whole document; NULL with P->err */
static TomlValue *toml_parse(TomlParser *P) {
    TomlValue *root = toml_new(TOML_TABLE), *current;
    if (!root) {
        toml_fail(P, "out of memory");
        return NULL;
    }
    current = root;
    for (;;) {
        if (toml_skip_all(P) != 0) goto fail;
        if (P->p >= P->end) return root;
        if (toml_take(P, '[')) {
            char *parts[8];
            int n, k, created;
            TomlValue *t = root;
            if (P->p < P->end && *P->p == '[') {
                toml_fail(P, "an array of tables (not supported by this reader)");
                goto fail;
            }
            n = toml_key(P, parts, 8);
            if (n < 0) goto fail;
            toml_ws(P);
            if (!toml_take(P, ']')) {
                while (n > 0) free(parts[--n]);
                toml_fail(P, "expected ']' after a table name");
                goto fail;
            }
            for (k = 0; k < n; ++k) {
                TomlValue *sub = toml_sub(P, t, &parts[k], &created);
                if (sub && !created && (sub->kind != TOML_TABLE || sub->is_inline ||
                                        (k == n - 1 && (sub->header || sub->dotted)))) {
                    toml_fail(P, "a table defined twice");
                    sub = NULL;
                }
                if (!sub) {
                    while (n > 0) free(parts[--n]); /* the ones not yet taken */
                    goto fail;
                }
                if (k == n - 1) sub->header = 1;
                t = sub;
            }
            current = t;
        } else if (toml_key_value(P, current, 0) != 0) {
            goto fail;
        }
        if (toml_eol(P) != 0) goto fail;
    }
fail:
    toml_free(root);
    return NULL;
}

/* Python's repr() of a parsed value, for messages ("got 'abc'", "got True") */
static void toml_repr(const TomlValue *v, char *out, size_t cap) {
    char b[40];
    size_t k, pos = 0;
    if (cap == 0) return;
    out[0] = '\0';
    switch (v->kind) {
    case TOML_BOOL: snprintf(out, cap, "%s", v->boolean ? "True" : "False"); return;
    case TOML_INTEGER: snprintf(out, cap, "%s", v->digits ? v->digits : "?"); return;
    case TOML_FLOAT: snprintf(out, cap, "%s", mav_repr(v->num, b)); return;
    case TOML_STRING: mav_str_repr(v->str, out, cap); return;
    case TOML_ARRAY:
    case TOML_TABLE: {
        char item[200];
        pos += (size_t)snprintf(out + pos, cap - pos, "%s", v->kind == TOML_ARRAY ? "[" : "{");
        for (k = 0; k < v->n && pos + 8 < cap; ++k) {
            if (k) pos += (size_t)snprintf(out + pos, cap - pos, ", ");
            if (v->kind == TOML_TABLE) {
                TomlValue key = {TOML_STRING, 0, 0, v->keys[k], 0, 0, NULL, NULL, 0, 0, NULL, 0};
                toml_repr(&key, item, sizeof item);
                pos += (size_t)snprintf(out + pos, cap - pos, "%s: ", item);
            }
            toml_repr(v->items[k], item, sizeof item);
            pos += (size_t)snprintf(out + pos, cap - pos, "%s", item);
        }
        if (pos + 2 <= cap) snprintf(out + pos, cap - pos, "%s", v->kind == TOML_ARRAY ? "]" : "}");
        return;
    }
    }
}

/* Python's str.strip() == "" for a UTF-8 string (ASCII and Unicode whitespace) */
static int toml_blank(const char *s) {
    const unsigned char *p = (const unsigned char *)s, *end = p + strlen(s);
    while (p < end) {
        unsigned long cp;
        int n = toml_utf8_decode(p, end, &cp);
        if (n == 0) return 0;
        if (!((cp >= 0x09 && cp <= 0x0d) || (cp >= 0x1c && cp <= 0x20) || cp == 0x85 ||
              cp == 0xa0 || cp == 0x1680 || (cp >= 0x2000 && cp <= 0x200a) || cp == 0x2028 ||
              cp == 0x2029 || cp == 0x202f || cp == 0x205f || cp == 0x3000))
            return 0;
        p += n;
    }
    return 1;
}

/* whole-file UTF-8 check (Python reads the file as UTF-8 before parsing); -1 and the
 * offset of the first bad byte */
static long toml_check_utf8(const char *text, size_t len) {
    const unsigned char *p = (const unsigned char *)text, *end = p + len;
    while (p < end) {
        int n = toml_utf8_len(p, end);
        if (n == 0) return (long)(p - (const unsigned char *)text);
        p += n;
    }
    return -1;
}
