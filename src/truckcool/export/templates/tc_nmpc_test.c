/*
 * tc_nmpc_test.c -- test harness of the exported NMPC step.
 *
 *   tc_nmpc_test REPLAY [TOL_RPM]
 *
 * REPLAY (text, whitespace separated): the number of samples N, then per sample
 *   x[5] d[5] last[2] n_rows preview[n_rows * 5] expected_cmd[2]
 * (as written by truckcool.export.replay). Every sample is fed to tc_nmpc_step in order; the
 * harness prints the largest deviation from the expected commands, the statuses, the step
 * times (p50, p99, max, us; CLOCK_MONOTONIC) and the workspace size, and exits 1 if a
 * deviation exceeds TOL_RPM (default 1e-6).
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "tc_nmpc.h"

#define MAX_ROWS 100000

static tc_nmpc_workspace ws;
static double preview[MAX_ROWS * TC_NMPC_ND];

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int read_n(FILE *f, double *v, int n) {
    int i;
    for (i = 0; i < n; ++i)
        if (fscanf(f, "%lf", &v[i]) != 1) return 0;
    return 1;
}

int main(int argc, char **argv) {
    FILE *f;
    int n, k, counts[4] = {0, 0, 0, 0};
    double tol = argc > 2 ? atof(argv[2]) : 1e-6, worst = 0.0, *us;
    if (argc < 2 || (f = fopen(argv[1], "r")) == NULL) {
        fprintf(stderr, "usage: %s REPLAY [TOL_RPM]\n", argv[0]);
        return 2;
    }
    if (fscanf(f, "%d", &n) != 1 || n < 1 || (us = malloc((size_t)n * sizeof(double))) == NULL) {
        fprintf(stderr, "%s: bad header\n", argv[1]);
        return 2;
    }
    if (tc_nmpc_init(&ws, NULL) != 0) {
        fprintf(stderr, "tc_nmpc_init failed\n");
        return 2;
    }
    for (k = 0; k < n; ++k) {
        double x[TC_NMPC_NX], d[TC_NMPC_ND], last[2], rows, expect[2], cmd[2];
        struct timespec t0, t1;
        tc_nmpc_info info;
        int status;
        if (!read_n(f, x, TC_NMPC_NX) || !read_n(f, d, TC_NMPC_ND) || !read_n(f, last, 2)
            || !read_n(f, &rows, 1) || rows < 0 || rows > MAX_ROWS
            || !read_n(f, preview, (int)rows * TC_NMPC_ND) || !read_n(f, expect, 2)) {
            fprintf(stderr, "%s: sample %d is incomplete\n", argv[1], k);
            return 2;
        }
        clock_gettime(CLOCK_MONOTONIC, &t0);
        status = tc_nmpc_step(&ws, x, d, preview, (int)rows, last, cmd, &info);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        us[k] = (t1.tv_sec - t0.tv_sec) * 1e6 + (t1.tv_nsec - t0.tv_nsec) * 1e-3;
        if (status < 0) {
            fprintf(stderr, "sample %d: bad argument\n", k);
            return 2;
        }
        counts[status]++;
        worst = fmax(worst, fmax(fabs(cmd[0] - expect[0]), fabs(cmd[1] - expect[1])));
    }
    fclose(f);
    qsort(us, (size_t)n, sizeof(double), cmp);
    printf("samples %d\nmax_deviation_rpm %.3e\nsolved %d\nmax_iter %d\nfallback_shifted %d\n"
           "fallback_safe %d\nstep_us_p50 %.1f\nstep_us_p99 %.1f\nstep_us_max %.1f\n"
           "workspace_bytes %lu\narena_peak_bytes %lu\n", n, worst, counts[0], counts[1],
           counts[2], counts[3], us[n / 2], us[(int)(0.99 * (n - 1))], us[n - 1],
           (unsigned long)TC_NMPC_WORKSPACE_BYTES, (unsigned long)ws.arena_peak);
    free(us);
    return worst <= tol ? 0 : 1;
}
