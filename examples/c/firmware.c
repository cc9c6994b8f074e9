/* A firmware-style 1 kHz control loop with the flexjoint controller alone
 * (plain C99, no malloc anywhere):
 *
 *   - the configuration is a preset, the shipped configuration files in C
 *     (fj_config_preset): by default FJ_PRESET_HARDWARE, the shipped hardware
 *     controller (kind aof, python/flexjoint/configs/hardware.toml);
 *     `fj_example_firmware --preset recommended` runs the practical ADSC of
 *     recommended.toml instead (any name of fj_preset_at);
 *   - the controller lives in a static buffer: fj_ctrl_size() says how much
 *     memory it needs, fj_ctrl_init() places it there;
 *   - every tick: read the encoder, fj_ctrl_step() once, apply the torque,
 *     act on the status;
 *   - the "hardware" (a flexible joint and a 16-bit encoder with a cable
 *     fault: 30 ms of failed reads at t = 4 s and one corrupted word at
 *     t = 6 s) is simulated HERE, outside the library, by a small RK4 of the
 *     joint's equations, standing in for the real robot.
 *
 * It exits 0 when the link tracks y_d = sin t within 0.01 rad over the last
 * 2 s, the controller never faulted and every bad reading was rejected;
 * ctest runs it with both presets. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "flexjoint/c/flexjoint.h"

/* ---- the "hardware": a single-link flexible joint, eq. (1) ----------------- */
typedef struct joint {
    double q1, w1, q2, w2; /* link angle, rate; motor angle, rate */
} joint;

static const double I_LINK = 1.0, J_MOTOR = 1.0, K_SPRING = 40.0, MGL = 5.0;

static void joint_rhs(const joint* x, double u, joint* dx) {
    const double spring = K_SPRING * (x->q1 - x->q2);
    dx->q1 = x->w1;
    dx->w1 = -(MGL * sin(x->q1) + spring) / I_LINK;
    dx->q2 = x->w2;
    dx->w2 = (u + spring) / J_MOTOR;
}

/* One 1 ms period with the torque held (what the motor driver does). */
static void joint_advance(joint* x, double u, double h) {
    joint k1, k2, k3, k4, t;
    joint_rhs(x, u, &k1);
    t.q1 = x->q1 + 0.5 * h * k1.q1; t.w1 = x->w1 + 0.5 * h * k1.w1;
    t.q2 = x->q2 + 0.5 * h * k1.q2; t.w2 = x->w2 + 0.5 * h * k1.w2;
    joint_rhs(&t, u, &k2);
    t.q1 = x->q1 + 0.5 * h * k2.q1; t.w1 = x->w1 + 0.5 * h * k2.w1;
    t.q2 = x->q2 + 0.5 * h * k2.q2; t.w2 = x->w2 + 0.5 * h * k2.w2;
    joint_rhs(&t, u, &k3);
    t.q1 = x->q1 + h * k3.q1; t.w1 = x->w1 + h * k3.w1;
    t.q2 = x->q2 + h * k3.q2; t.w2 = x->w2 + h * k3.w2;
    joint_rhs(&t, u, &k4);
    x->q1 += h / 6.0 * (k1.q1 + 2.0 * k2.q1 + 2.0 * k3.q1 + k4.q1);
    x->w1 += h / 6.0 * (k1.w1 + 2.0 * k2.w1 + 2.0 * k3.w1 + k4.w1);
    x->q2 += h / 6.0 * (k1.q2 + 2.0 * k2.q2 + 2.0 * k3.q2 + k4.q2);
    x->w2 += h / 6.0 * (k1.w2 + 2.0 * k2.w2 + 2.0 * k3.w2 + k4.w2);
}

/* A 16-bit absolute encoder on the link; a failed read gives NAN. */
static double encoder_read(const joint* x, long tick) {
    const double counts = 65536.0, two_pi = 6.283185307179586;
    if (tick >= 4000 && tick < 4030) return NAN;        /* 30 ms of CRC errors */
    if (tick == 6000) return x->q1 + 1024.0 * two_pi / counts * 64.0; /* a corrupted word */
    return floor(x->q1 / two_pi * counts + 0.5) * two_pi / counts;
}

/* ---- the controller's memory: static, no heap ------------------------------- */
static union {
    unsigned char bytes[FJ_CTRL_STORAGE_BYTES];
    double align_double;   /* the union is aligned for every member */
    long double align_long_double;
    void* align_pointer;
} ctrl_storage;

int main(int argc, char** argv) {
    fj_config cfg;
    fj_ctrl* ctrl = NULL;
    fj_ctrl_input in;
    fj_ctrl_output out;
    char err[256];
    size_t need = 0, align = 0;
    int32_t status, preset = FJ_PRESET_HARDWARE;
    const char* preset_name = "hardware";
    long tick, rejected = 0, faults = 0;
    const long n_ticks = 10001; /* 10 s at 1 kHz */
    const double dt = 1e-3;
    double worst_late = 0.0, u_peak = 0.0;
    joint plant = {0.0, 0.0, 0.0, 0.0};
    int i;

    if (argc == 3 && strcmp(argv[1], "--preset") == 0) {
        preset_name = argv[2];
        if (fj_preset_find(preset_name, &preset) != FJ_OK) {
            fprintf(stderr, "fj_example_firmware: no preset '%s'\n", preset_name);
            return 2;
        }
    } else if (argc != 1) {
        fprintf(stderr, "usage: fj_example_firmware [--preset NAME]   (default hardware)\n");
        return 2;
    }
    if (fj_abi_version() != FJ_ABI_VERSION) {
        fprintf(stderr, "ABI mismatch: library %d, header %d\n", (int)fj_abi_version(), FJ_ABI_VERSION);
        return 2;
    }
    if (fj_ctrl_size(&need, &align) != FJ_OK || need > sizeof ctrl_storage.bytes ||
        ((size_t)(const void*)ctrl_storage.bytes) % align != 0) {
        fprintf(stderr, "static buffer too small or misaligned: need %lu bytes aligned to %lu\n",
                (unsigned long)need, (unsigned long)align);
        return 2;
    }

    /* The shipped configuration in C: kind, gains, torque limit, theta_hat(0) and its box. */
    status = fj_config_preset(&cfg, sizeof cfg, preset);
    if (status != FJ_OK) {
        fprintf(stderr, "fj_config_preset: %s\n", fj_status_string(status));
        return 2;
    }
    cfg.simulation_dt = dt; /* this loop's period (the presets' is 1 ms too) */
    {
        const char* kind = NULL;
        /* by key (off the real-time path), as a firmware that reads its parameters by name does */
        if (fj_config_get_string(&cfg, sizeof cfg, "controller.kind", &kind) != FJ_OK) return 2;
        printf("preset %s: controller kind %s, |u| <= %g N m\n", preset_name, kind, cfg.controller_torque_limit);
    }

    status = fj_ctrl_init(ctrl_storage.bytes, sizeof ctrl_storage.bytes, &cfg, sizeof cfg, &ctrl, err, sizeof err);
    if (status != FJ_OK) {
        fprintf(stderr, "fj_ctrl_init: %s (%s)\n", err, fj_status_string(status));
        return 2;
    }
    printf("controller in a static buffer: %lu of %lu bytes, alignment %lu\n", (unsigned long)need,
           (unsigned long)sizeof ctrl_storage.bytes, (unsigned long)align);

    memset(&in, 0, sizeof in);
    for (tick = 0; tick < n_ticks; ++tick) {
        const double t = (double)tick * dt;
        /* 1. sample the sensor and the reference at the tick */
        in.y = encoder_read(&plant, tick);
        in.y_ref[0] = sin(t); /* y_d and its derivatives: adsc reads 0..1, aof 0..4 */
        in.y_ref[1] = cos(t);
        in.y_ref[2] = -sin(t);
        in.y_ref[3] = -cos(t);
        in.y_ref[4] = sin(t);
        /* 2. one controller step */
        status = fj_ctrl_step(ctrl, &in, sizeof in, &out, sizeof out);
        switch (status) {
            case FJ_OK: break;
            case FJ_MEASUREMENT_REJECTED: /* u is the held torque: apply it, count the event */
                ++rejected;
                break;
            case FJ_CONTROLLER_FAULT: /* u = 0: apply it, restart the controller */
                ++faults;
                fj_ctrl_reset(ctrl);
                break;
            default: /* a call error (bad reference): stop the drive */
                fprintf(stderr, "t = %.3f s: %s\n", t, fj_ctrl_last_error(ctrl));
                fj_ctrl_destroy(ctrl);
                return 1;
        }
        if (out.flags & FJ_FLAG_RESTARTED) printf("t = %.3f s: measurement back after a gap, filters restarted\n", t);
        /* 3. apply the torque; the hardware moves for one period */
        if (fabs(out.u) > u_peak) u_peak = fabs(out.u);
        joint_advance(&plant, out.u, dt);
        if (t >= 8.0 && fabs(plant.q1 - sin(t + dt)) > worst_late) worst_late = fabs(plant.q1 - sin(t + dt));
    }
    printf("rejected readings: %ld, controller faults: %ld, peak |u| = %.2f N m\n", rejected, faults, u_peak);
    printf("theta_hat = [");
    for (i = 0; i < 4; ++i) printf(i ? ", %.4g" : "%.4g", out.theta_hat[i]);
    printf("]\n");
    printf("final tracking error: max |q1 - y_d| over 8..10 s = %.2e rad\n", worst_late);
    fj_ctrl_destroy(ctrl); /* placed: only invalidated, the buffer stays ours */
    return (worst_late < 0.01 && faults == 0 && rejected >= 31) ? 0 : 1;
}
