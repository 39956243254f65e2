/* mavfmu_math.c: CPython's numerics a component's C must reproduce to the last bit.
 *
 * Part of the C sources native mav-igc FMUs ship (src/mavigc/fmi/native/c); a component
 * that needs it lists it in its NativeBuild `uses`. Included into the one translation unit
 * after mavfmu.h (math.h, float.h).
 */

/* CPython's math.hypot (Modules/mathmodule.c vector_norm: scaled, compensated sum of
 * squares, one Newton correction), so the range is Python's to the last bit (the C
 * library's hypot differs in about 0.6 % of the last bits, measured). */
typedef struct {
    double hi, lo;
} PyDL;

static PyDL py_fast_sum(double a, double b) {
    PyDL r;
    r.hi = a + b;
    r.lo = (a - r.hi) + b;
    return r;
}

static PyDL py_mul(double x, double y) {
    const double split = 134217729.0; /* 2^27 + 1 */
    double t = x * split, xhi = t - (t - x), xlo = x - xhi, yhi, ylo;
    PyDL r;
    t = y * split;
    yhi = t - (t - y);
    ylo = y - yhi;
    r.hi = x * y;
    r.lo = ((xhi * yhi - r.hi) + xhi * ylo + xlo * yhi) + xlo * ylo;
    return r;
}

static double py_vector_norm(int n, double *vec, double max, int found_nan) {
    double x, h, scale, csum = 1.0, frac1 = 0.0, frac2 = 0.0;
    PyDL pr, sm;
    int max_e, i;
    if (isinf(max)) return max;
    if (found_nan) return NAN;
    if (max == 0.0 || n <= 1) return max;
    frexp(max, &max_e);
    if (max_e < -1023) {
        for (i = 0; i < n; i++) vec[i] /= DBL_MIN;
        return DBL_MIN * py_vector_norm(n, vec, max / DBL_MIN, found_nan);
    }
    scale = ldexp(1.0, -max_e);
    for (i = 0; i < n; i++) {
        x = vec[i] * scale;
        pr = py_mul(x, x);
        sm = py_fast_sum(csum, pr.hi);
        csum = sm.hi;
        frac1 += pr.lo;
        frac2 += sm.lo;
    }
    h = sqrt(csum - 1.0 + (frac1 + frac2));
    pr = py_mul(-h, h);
    sm = py_fast_sum(csum, pr.hi);
    csum = sm.hi;
    frac1 += pr.lo;
    frac2 += sm.lo;
    x = csum - 1.0 + (frac1 + frac2);
    h += x / (2.0 * h);
    return h / scale;
}

static double py_hypot(double a, double b) {
    double v[2], max = 0.0;
    int k, nan_ = 0;
    v[0] = fabs(a);
    v[1] = fabs(b);
    for (k = 0; k < 2; ++k) {
        nan_ |= isnan(v[k]);
        if (v[k] > max) max = v[k];
    }
    return py_vector_norm(2, v, max, nan_);
}
