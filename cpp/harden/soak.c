/* Soak run through the C API: N closed-loop samples of one configuration,
 * one fj_sim_step per sample (the real-time path), counting non-finite
 * values, stops, the theta_hat range and RSS at start and end.
 *
 *   fj_soak CONFIG.bin N LABEL
 *
 * CONFIG.bin is a raw fj_config (sizeof(fj_config) bytes, as written by
 * scripts/soak.sh through the Python package). Prints one JSON line. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "flexjoint/c/flexjoint.h"

static long rss_kib(void) {
    long pages = 0, resident = 0;
    FILE* f = fopen("/proc/self/statm", "r");
    if (f == NULL) return -1;
    if (fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = -1;
    fclose(f);
    return resident < 0 ? -1 : resident * 4; /* 4 KiB pages */
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char** argv) {
    fj_config cfg;
    fj_sim* sim = NULL;
    fj_sample s;
    char err[512];
    FILE* f;
    long long n, k, non_finite = 0, stops = 0, saturated = 0;
    double th_min[4], th_max[4], u_max = 0.0, e_max_late = 0.0, t0, t1;
    long rss0, rss_mid = -1, rss1;
    int i, adsc;
    int32_t st;

    if (argc != 4) {
        fprintf(stderr, "usage: fj_soak CONFIG.bin N LABEL\n");
        return 2;
    }
    f = fopen(argv[1], "rb");
    if (f == NULL || fread(&cfg, 1, sizeof cfg, f) != sizeof cfg) {
        fprintf(stderr, "fj_soak: cannot read %zu bytes of fj_config from %s\n", sizeof cfg, argv[1]);
        return 2;
    }
    fclose(f);
    n = atoll(argv[2]);
    st = fj_sim_create(&cfg, sizeof cfg, &sim, err, sizeof err);
    if (st != FJ_OK) {
        fprintf(stderr, "fj_soak: %s: %s\n", fj_status_string(st), err);
        return 2;
    }
    adsc = cfg.controller_kind == FJ_CONTROLLER_ADSC;
    for (i = 0; i < 4; ++i) {
        th_min[i] = INFINITY;
        th_max[i] = -INFINITY;
    }
    rss0 = rss_kib();
    t0 = now();
    for (k = 0; k < n; ++k) {
        st = fj_sim_step(sim, &s, sizeof s);
        if (st != FJ_OK) {
            ++stops;
            fprintf(stderr, "fj_soak %s: stop at sample %lld (t = %g s): %s\n", argv[3], k, s.t,
                    fj_sim_last_error(sim));
            fj_sim_reset(sim);
            continue;
        }
        if (!isfinite(s.u) || !isfinite(s.x[0]) || !isfinite(s.x[1]) || !isfinite(s.x[2]) || !isfinite(s.x[3]))
            ++non_finite;
        if (fabs(s.u) > u_max) u_max = fabs(s.u);
        if (s.flags & FJ_FLAG_SATURATED) ++saturated;
        if (s.t > 10.0 && fabs(s.x[0] - s.y_ref) > e_max_late) e_max_late = fabs(s.x[0] - s.y_ref);
        if (adsc) {
            for (i = 0; i < 4; ++i) {
                if (!isfinite(s.theta_hat[i])) ++non_finite;
                if (s.theta_hat[i] < th_min[i]) th_min[i] = s.theta_hat[i];
                if (s.theta_hat[i] > th_max[i]) th_max[i] = s.theta_hat[i];
            }
        }
        if (k == n / 100) rss_mid = rss_kib(); /* after the first 1 %: warm caches, first pages touched */
    }
    t1 = now();
    rss1 = rss_kib();
    printf("{\"label\": \"%s\", \"samples\": %lld, \"t_end_s\": %.6g, \"non_finite\": %lld, \"stops\": %lld, "
           "\"saturated\": %lld, \"max_abs_u\": %.6g, \"max_abs_e_after_10s\": %.6g, \"rss_kib_start\": %ld, "
           "\"rss_kib_1pct\": %ld, \"rss_kib_end\": %ld, \"ns_per_sample\": %.1f",
           argv[3], n, s.t, non_finite, stops, saturated, u_max, e_max_late, rss0, rss_mid, rss1,
           1e9 * (t1 - t0) / (double)(n > 0 ? n : 1));
    if (adsc) {
        printf(", \"theta_hat_min\": [%.6g, %.6g, %.6g, %.6g], \"theta_hat_max\": [%.6g, %.6g, %.6g, %.6g]", th_min[0],
               th_min[1], th_min[2], th_min[3], th_max[0], th_max[1], th_max[2], th_max[3]);
    }
    printf("}\n");
    fj_sim_destroy(sim);
    return (non_finite == 0 && stops == 0) ? 0 : 1;
}
