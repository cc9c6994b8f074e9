/* A closed-loop SIMULATION through the flexjoint C API: 10 s of the paper's
 * ADSC (only q1 measured) with filter constants of 5 ms, one fj_sim_step per
 * sample (the library steps its own plant model), then the final tracking
 * error. Plain C99. For the controller alone in a firmware loop (your plant,
 * your sensor, a static buffer) see firmware.c. */
#include <math.h>
#include <stdio.h>

#include "flexjoint/c/flexjoint.h"

int main(void) {
    fj_config cfg;
    fj_sim* sim = NULL;
    fj_sample s;
    char err[256];
    int32_t status;
    int k;
    const int n_samples = 10001; /* t = 0 .. 10 s at 1 kHz */
    double worst_late = 0.0;

    if (fj_abi_version() != FJ_ABI_VERSION) {
        fprintf(stderr, "ABI mismatch: library %d, header %d\n", (int)fj_abi_version(), FJ_ABI_VERSION);
        return 2;
    }
    status = fj_config_default(&cfg, sizeof cfg);
    if (status != FJ_OK) return 2;
    cfg.controller_kind = FJ_CONTROLLER_ADSC;
    cfg.controller_filter_time_constants[0] = 0.005;
    cfg.controller_filter_time_constants[1] = 0.005;
    cfg.controller_filter_time_constants[2] = 0.005;

    status = fj_sim_create(&cfg, sizeof cfg, &sim, err, sizeof err);
    if (status != FJ_OK) {
        fprintf(stderr, "fj_sim_create: %s (%s)\n", err, fj_status_string(status));
        return 1;
    }
    for (k = 0; k < n_samples; ++k) {
        status = fj_sim_step(sim, &s, sizeof s);
        if (status != FJ_OK) {
            fprintf(stderr, "step %d: %s: %s\n", k, fj_status_string(status), fj_sim_last_error(sim));
            fj_sim_destroy(sim);
            return 1;
        }
        if (s.t >= 5.0 && fabs(s.x[0] - s.y_ref) > worst_late) worst_late = fabs(s.x[0] - s.y_ref);
    }
    printf("flexjoint %s, ADSC at 1 kHz for %.1f s\n", fj_version(), s.t);
    printf("final tracking error q1 - y_ref = %.3e rad (max over t >= 5 s: %.3e rad)\n", s.x[0] - s.y_ref,
           worst_late);
    printf("theta_hat = [%.4f %.4f %.4f %.4f]\n", s.theta_hat[0], s.theta_hat[1], s.theta_hat[2],
           s.theta_hat[3]);
    fj_sim_destroy(sim);
    return worst_late < 0.05 ? 0 : 1;
}
