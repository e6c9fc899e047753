/* Peer driver for comparisons against the C library plfit (Debian libplfit-dev).
 * Not part of the build: compiled by compare_plfit.sh and make_fixtures.py.
 *
 * usage: plfit_driver c|d linear|stratified|lbfgs REPS SEED FILE
 * prints: xmin alpha D L p seconds_fit seconds_p   (p = -1 when REPS = 0)
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <plfit/plfit.h>

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc != 6) { fprintf(stderr, "usage: %s c|d method reps seed file\n", argv[0]); return 2; }
    int discrete = argv[1][0] == 'd';
    int reps = atoi(argv[3]);
    unsigned long seed = strtoul(argv[4], 0, 10);
    FILE *f = fopen(argv[5], "r");
    if (!f) { perror(argv[5]); return 2; }
    size_t cap = 1024, n = 0;
    double *xs = malloc(cap * sizeof(double)), v;
    while (fscanf(f, "%lf", &v) == 1) {
        if (n == cap) { cap *= 2; xs = realloc(xs, cap * sizeof(double)); }
        xs[n++] = v;
    }
    fclose(f);
    plfit_result_t res;
    plfit_mt_rng_t rng;
    srand((unsigned) seed);
    plfit_mt_init(&rng);
    double t0 = now(), t1, t2;
    if (!discrete) {
        plfit_continuous_options_t o;
        plfit_continuous_options_init(&o);
        o.xmin_method = strcmp(argv[2], "linear") == 0 ? PLFIT_LINEAR_ONLY : PLFIT_STRATIFIED_SAMPLING;
        o.p_value_method = PLFIT_P_VALUE_SKIP;
        if (plfit_continuous(xs, n, &o, &res)) return 1;
        t1 = now();
        res.p = -1;
        if (reps > 0) {
            o.p_value_method = PLFIT_P_VALUE_EXACT;
            /* plfit draws 0.25/eps^2 replicates. */
            o.p_value_precision = 0.5 / __builtin_sqrt((double)reps);
            o.rng = &rng;
            if (plfit_calculate_p_value_continuous(xs, n, &o, 0, &res)) return 1;
        }
    } else {
        plfit_discrete_options_t o;
        plfit_discrete_options_init(&o);
        o.p_value_method = PLFIT_P_VALUE_SKIP;
        if (plfit_discrete(xs, n, &o, &res)) return 1;
        t1 = now();
        res.p = -1;
        if (reps > 0) {
            o.p_value_method = PLFIT_P_VALUE_EXACT;
            o.p_value_precision = 0.5 / __builtin_sqrt((double)reps);
            o.rng = &rng;
            if (plfit_calculate_p_value_discrete(xs, n, &o, 0, &res)) return 1;
        }
    }
    t2 = now();
    printf("%.17g %.17g %.17g %.17g %.17g %.6f %.6f\n", res.xmin, res.alpha, res.D, res.L, res.p, t1 - t0, t2 - t1);
    return 0;
}
