/* A consumer of ABI 8.0: compiled against flexjoint_8_0.h (the C header as released in 8.0, kept
 * here unchanged) and run against the library of the tree (ctest abi_consumer_8_0). When a later
 * minor appends keys or signals, this program's structs are the smaller 8.0 ones: the library must
 * take the defaults for what it does not know, write only what this program has room for, and
 * refuse nothing this program does. Exit 0 and "abi 8.0 consumer: ok" when it does. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "flexjoint_8_0.h"

#define N 3000

static int fails = 0;
static void expect(int ok, const char* what) {
    if (!ok) {
        fprintf(stderr, "abi 8.0 consumer: FAILED: %s\n", what);
        ++fails;
    }
}

int main(void) {
    fj_config cfg, back;
    fj_sim* sim = NULL;
    fj_ctrl* ctrl = NULL;
    fj_sample s;
    fj_run_buffers b;
    fj_ctrl_input in;
    fj_ctrl_output out;
    fj_key_info key;
    char err[256] = "";
    static double t[N], x[4 * N], u[N];
    static int32_t status[N];
    size_t n = 0, size = 0, i;
    double d = 0.0;
    int32_t st;

    expect(fj_abi_version() == FJ_ABI_VERSION, "the library's major ABI is the header's");
    expect(fj_abi_minor() >= FJ_ABI_MINOR, "the library's minor ABI is at least the header's");
    expect(fj_struct_size(FJ_STRUCT_CONFIG, FJ_ABI_MINOR, &size) == FJ_OK && size == sizeof cfg,
           "the library knows the 8.0 size of fj_config");

    /* configuration: members and keys */
    expect(fj_config_default(&cfg, sizeof cfg) == FJ_OK, "fj_config_default with the 8.0 size");
    expect(cfg.struct_size == sizeof cfg && cfg.abi_version == FJ_ABI_VERSION, "the header is ours");
    cfg.controller_filter_time_constants[0] = cfg.controller_filter_time_constants[1] =
        cfg.controller_filter_time_constants[2] = 0.005;
    expect(fj_config_set_double(&cfg, sizeof cfg, "controller.leakage", 0.0) == FJ_OK, "a key by name");
    expect(fj_config_set_string(&cfg, sizeof cfg, "controller.kind", "adsc") == FJ_OK, "an enum by name");
    expect(fj_config_get_double(&cfg, sizeof cfg, "plant.K", &d) == FJ_OK && d == 40.0, "a default by name");
    expect(fj_key_count(&n) == FJ_OK && n >= 60, "the key table");
    expect(fj_key_at(0, &key, sizeof key) == FJ_OK && strcmp(key.path, "simulation.duration") == 0,
           "fj_key_at with the 8.0 fj_key_info");

    /* the simulation */
    st = fj_sim_create(&cfg, sizeof cfg, &sim, err, sizeof err);
    expect(st == FJ_OK, err);
    if (st != FJ_OK) return 1;
    memset(&b, 0, sizeof b);
    b.t = t;
    b.t_len = N;
    b.x = x;
    b.x_len = 4 * N;
    b.u = u;
    b.u_len = N;
    b.status = status;
    b.status_len = N;
    expect(fj_sim_run(sim, N, &b, sizeof b, &n) == FJ_OK && n == N, "fj_sim_run with the 8.0 fj_run_buffers");
    expect(fabs(x[4 * (N - 1)] - sin(t[N - 1])) < 0.01, "the 8.0 configuration tracks (ADSC, tau = 5 ms)");
    expect(fj_sim_step(sim, &s, sizeof s) == FJ_OK && s.t == (double)N * 1e-3, "fj_sim_step with the 8.0 fj_sample");
    expect(fj_sim_get_config(sim, &back, sizeof back) == FJ_OK && back.struct_size == sizeof back &&
               back.controller_filter_time_constants[1] == 0.005,
           "fj_sim_get_config writes the 8.0 prefix");
    expect(fj_sim_destroy(sim) == FJ_OK && fj_sim_destroy(sim) == FJ_ERR_BAD_HANDLE, "destroy, twice");

    /* the controller alone */
    st = fj_ctrl_create(&cfg, sizeof cfg, &ctrl, err, sizeof err);
    expect(st == FJ_OK, err);
    if (st != FJ_OK) return 1;
    memset(&in, 0, sizeof in);
    for (i = 0; i < 100; ++i) {
        in.y = 0.5 * cos(1e-3 * (double)i);
        in.y_ref[0] = sin(1e-3 * (double)i);
        in.y_ref[1] = cos(1e-3 * (double)i);
        st = fj_ctrl_step(ctrl, &in, sizeof in, &out, sizeof out);
        if (st != FJ_OK || !isfinite(out.u)) break;
    }
    expect(i == 100, "fj_ctrl_step with the 8.0 fj_ctrl_input / fj_ctrl_output");
    expect(fj_ctrl_destroy(ctrl) == FJ_OK, "fj_ctrl_destroy");

    if (fails == 0) printf("abi 8.0 consumer: ok against the library's ABI %d.%d\n", (int)fj_abi_version(),
                           (int)fj_abi_minor());
    return fails == 0 ? 0 : 1;
}
