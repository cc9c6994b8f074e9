/* The cost of one C API call on the real-time path, per call: fj_sim_step (a heap handle),
 * fj_ctrl_step on a heap controller (fj_ctrl_create) and on a placed one (fj_ctrl_init). Medians of
 * ROUNDS rounds of CALLS calls each, in ns. Plain C99 against any ABI >= 7 of flexjoint.h, so the
 * handle table's cost (ABI 8: a lookup per call) can be measured side by side with an older
 * library:
 *
 *   cc -O2 -std=c99 -Icpp/include bench/c_api_step.c -Lbuild/dev -lflexjoint -lm -o step && ./step
 *   (the same with the include dir and library of an older revision: the "before")
 *
 * Prints one JSON line. No assertion: speed is reported, not tested. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "flexjoint/c/flexjoint.h"

#define ROUNDS 41
#define CALLS 20000

#if FJ_ABI_VERSION >= 8
typedef fj_config ctrl_config;
#define CTRL_DEFAULT fj_config_default
#define SET_TAUS(c) ((c).controller_filter_time_constants[0] = (c).controller_filter_time_constants[1] = \
                     (c).controller_filter_time_constants[2] = 0.005)
#else
typedef fj_ctrl_config ctrl_config;
#define CTRL_DEFAULT fj_ctrl_config_default
#define SET_TAUS(c) ((c).controller.filter_time_constants[0] = (c).controller.filter_time_constants[1] = \
                     (c).controller.filter_time_constants[2] = 0.005)
#endif

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp(const void* a, const void* b) {
    const double x = *(const double*)a, y = *(const double*)b;
    return (x > y) - (x < y);
}

static double median(double* v, int n) {
    qsort(v, (size_t)n, sizeof *v, cmp);
    return v[n / 2];
}

static double time_ctrl(fj_ctrl* c) {
    double per[ROUNDS];
    fj_ctrl_input in;
    fj_ctrl_output out;
    int r, k;
    memset(&in, 0, sizeof in);
    for (r = 0; r < ROUNDS; ++r) {
        double t0;
        fj_ctrl_reset(c);
        t0 = now();
        for (k = 0; k < CALLS; ++k) {
            const double t = 1e-3 * (double)k;
            in.y = 0.5 * cos(t);
            in.y_ref[0] = sin(t);
            in.y_ref[1] = cos(t);
            if (fj_ctrl_step(c, &in, sizeof in, &out, sizeof out) < 0) return NAN;
        }
        per[r] = (now() - t0) / CALLS * 1e9;
    }
    return median(per, ROUNDS);
}

static union {
    unsigned char bytes[FJ_CTRL_STORAGE_BYTES];
    long double align;
} mem;

int main(void) {
    fj_config sc;
    ctrl_config cc;
    fj_sim* sim = NULL;
    fj_ctrl* heap = NULL;
    fj_ctrl* placed = NULL;
    fj_sample s;
    double per[ROUNDS], sim_ns, heap_ns, placed_ns;
    int r, k;
    fj_config_default(&sc, sizeof sc);
#if FJ_ABI_VERSION >= 8
    SET_TAUS(sc);
#else
    sc.controller.filter_time_constants[0] = sc.controller.filter_time_constants[1] =
        sc.controller.filter_time_constants[2] = 0.005;
#endif
    CTRL_DEFAULT(&cc, sizeof cc);
    SET_TAUS(cc);
    if (fj_sim_create(&sc, sizeof sc, &sim, NULL, 0) != FJ_OK || fj_ctrl_create(&cc, sizeof cc, &heap, NULL, 0) != FJ_OK ||
        fj_ctrl_init(mem.bytes, sizeof mem.bytes, &cc, sizeof cc, &placed, NULL, 0) != FJ_OK) {
        fprintf(stderr, "c_api_step: create failed\n");
        return 1;
    }
    for (r = 0; r < ROUNDS; ++r) {
        double t0;
        fj_sim_reset(sim);
        t0 = now();
        for (k = 0; k < CALLS; ++k)
            if (fj_sim_step(sim, &s, sizeof s) != FJ_OK) return 1;
        per[r] = (now() - t0) / CALLS * 1e9;
    }
    sim_ns = median(per, ROUNDS);
    heap_ns = time_ctrl(heap);
    placed_ns = time_ctrl(placed);
    printf("{\"abi\": %d, \"fj_sim_step_ns\": %.1f, \"fj_ctrl_step_heap_ns\": %.1f, \"fj_ctrl_step_placed_ns\": %.1f}\n",
           (int)fj_abi_version(), sim_ns, heap_ns, placed_ns);
    fj_sim_destroy(sim);
    fj_ctrl_destroy(heap);
    fj_ctrl_destroy(placed);
    return 0;
}
