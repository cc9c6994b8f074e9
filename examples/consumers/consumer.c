/* A tiny C consumer of an installed flexjoint: 2 s of the paper's ADSC loop (tau = 5 ms)
 * through the C API. Built three ways by scripts/ci/interop.sh (find_package,
 * pkg-config, add_subdirectory/FetchContent) and by the wheel test. */
#include <math.h>
#include <stdio.h>

#include "flexjoint/c/flexjoint.h"

int main(void) {
    fj_config cfg;
    fj_sim* sim = NULL;
    fj_sample s;
    char err[256];
    int k;
    if (fj_abi_version() != FJ_ABI_VERSION) {
        fprintf(stderr, "ABI mismatch: library %d, header %d\n", (int)fj_abi_version(), FJ_ABI_VERSION);
        return 2;
    }
    if (fj_config_default(&cfg, sizeof cfg) != FJ_OK) return 2;
    /* filter constants of 5 ms (the printed 0.2 s diverges, see README) */
    cfg.controller_filter_time_constants[0] = 0.005;
    cfg.controller_filter_time_constants[1] = 0.005;
    cfg.controller_filter_time_constants[2] = 0.005;
    if (fj_sim_create(&cfg, sizeof cfg, &sim, err, sizeof err) != FJ_OK) {
        fprintf(stderr, "fj_sim_create: %s\n", err);
        return 1;
    }
    for (k = 0; k <= 2000; ++k) {
        int32_t status = fj_sim_step(sim, &s, sizeof s);
        if (status != FJ_OK) {
            fprintf(stderr, "step %d: %s\n", k, fj_status_string(status));
            fj_sim_destroy(sim);
            return 1;
        }
    }
    fj_sim_destroy(sim);
    printf("consumer: flexjoint %s (ABI %d), t = %.3f s, q1 = %.6f, u = %.6f\n", fj_version(),
           (int)fj_abi_version(), s.t, s.x[0], s.u);
    return (isfinite(s.x[0]) && isfinite(s.u)) ? 0 : 1;
}
