/*
 * baseline_probe: the native BaselineController's law and Python numerics, called
 * directly (tests/test_native_baseline.py); one translation unit with the FMU's sources.
 *
 *   baseline_probe hypot FILE   FILE: lines "a b" (C99 %a); prints py_hypot(a, b) as %a
 *   baseline_probe step FILE    FILE: lines "l1 x[0..BL_NS) u[0..BL_N_INPUTS)" (%a, nan,
 *                               inf); prints "ok" and the next state (%a), or
 *                               "err <Type>: <text>" (bl_step, baseline.law.step)
 */
#include "BaselineController_fmu.c"

static MavInstance probe; /* only mav_fail's fields are used */

int main(int argc, char **argv) {
    char line[8192];
    FILE *f;
    if (argc != 3 || !(f = fopen(argv[2], "r"))) return 2;
    while (fgets(line, sizeof line, f)) {
        char *p = line, *end;
        line[strcspn(line, "\n")] = '\0';
        if (strcmp(argv[1], "hypot") == 0) {
            double a = strtod(p, &end), b = strtod(end, NULL);
            printf("%a\n", py_hypot(a, b));
        } else if (strcmp(argv[1], "step") == 0) {
            double x[BL_NS], u[BL_N_INPUTS], out[BL_NS];
            int k, l1 = (int)strtol(p, &end, 10);
            for (k = 0; k < BL_NS; ++k) x[k] = strtod(p = end, &end);
            for (k = 0; k < BL_N_INPUTS; ++k) u[k] = strtod(p = end, &end);
            if (end == p) return 3; /* a short line */
            if (bl_step(&probe, l1, x, u, out) != 0) {
                printf("err %s: %s\n", probe.fail_type, probe.fail_text);
                continue;
            }
            printf("ok");
            for (k = 0; k < BL_NS; ++k) printf(" %a", out[k]);
            printf("\n");
        } else {
            return 2;
        }
    }
    fclose(f);
    return 0;
}
