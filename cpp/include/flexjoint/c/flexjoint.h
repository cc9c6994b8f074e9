/*
 * flexjoint C API (plain C99; no C++ types cross this header).
 *
 * Two handles:
 *  - `fj_ctrl`, the controller alone (backstepping, DSC, ADSC with K-filters):
 *    the caller reads its sensor, calls fj_ctrl_step once per sample and
 *    applies u. It can live in caller-owned memory (fj_ctrl_size, fj_ctrl_init)
 *    for firmware without malloc. See "controller component" below.
 *  - `fj_sim`, a closed-loop simulation: runs the flexible-joint plant of
 *    eq. (1) under one of the controllers (or open loop) as a sampled-data loop
 *    at period dt: read the measurement, compute u, hold u while the plant
 *    integrates.
 *
 * Rules
 *  - Every function returns an int32_t status (FJ_OK = 0, negative = error,
 *    positive = an event such as divergence). fj_status_string() names it; the
 *    handle's fj_sim_last_error() explains the last failure in words.
 *  - fj_sim_create() and fj_sim_configure() are the only calls that may
 *    allocate. fj_sim_reset(), fj_sim_step(), fj_sim_run() and the setters never
 *    allocate, never throw, and run in O(1) per step: fit for a 1 kHz loop.
 *  - Every array argument carries its length; every struct argument its size
 *    (sizeof as the caller compiled it), so a caller built against another
 *    layout gets FJ_ERR_ABI_MISMATCH instead of memory corruption.
 *  - A call that fails validation leaves the handle exactly as it was.
 *  - Threading: distinct handles (fj_sim or fj_ctrl) are fully independent
 *    (no shared mutable state, no locks): each may be driven from its own
 *    thread. One handle is NOT thread-safe: calls on the same handle must not
 *    overlap (serialize them, e.g. own the handle in the control thread). The
 *    calls without a handle (fj_status_string, fj_version, fj_abi_version,
 *    fj_config_default, fj_ctrl_config_default, fj_ctrl_size,
 *    fj_canonical_params, fj_x_to_z, fj_z_to_x) are safe from any thread. The
 *    string of fj_sim_last_error() / fj_ctrl_last_error() belongs to the handle.
 *    Tested under ThreadSanitizer (cpp/harden/tsan_two_handles.cpp).
 *  - Thread safety, in full (each point is what tsan_two_handles.cpp runs):
 *    may be shared: nothing mutable; the library keeps no global or static
 *      mutable state, so handles may be created, configured, stepped, reset
 *      and destroyed in parallel threads, one thread per handle at a time, and
 *      the handle-free calls above run alongside them;
 *    may move: a handle has no thread affinity; another thread may use it
 *      after a hand-over that orders the calls (a mutex, a join, a
 *      release/acquire flag);
 *    may not be shared: one handle (fj_sim, fj_ctrl, or the caller memory of a
 *      placed fj_ctrl) between threads whose calls overlap, fj_*_last_error()
 *      included: the library takes no lock, such calls race (the test's
 *      --overlap run shows ThreadSanitizer reporting it). The string a
 *      fj_*_last_error() returns is valid until the next call on that handle.
 *
 * Units: SI throughout (rad, rad/s, s, N m, kg m^2, N m/rad).
 */
#ifndef FLEXJOINT_C_FLEXJOINT_H
#define FLEXJOINT_C_FLEXJOINT_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#  if defined(FLEXJOINT_BUILDING_LIBRARY)
#    define FJ_API __declspec(dllexport)
#  else
#    define FJ_API __declspec(dllimport)
#  endif
#else
#  define FJ_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

/** Bumped whenever a struct layout or a function signature changes. */
#define FJ_ABI_VERSION 7

/* ---------------------------------------------------------------- status -- */
/** Status codes. 0 = success; negative = the call was rejected and changed
 *  nothing; positive = an event of the run (the call itself was well formed). */
enum fj_status {
    FJ_OK = 0,
    /* events (positive) */
    FJ_DIVERGED = 1,          /**< state non-finite or beyond divergence_bound: run stopped */
    FJ_CONTROLLER_FAULT = 2,  /**< controller produced a non-finite u: run stopped, u not applied
                                   (fj_ctrl_step: u = 0; call fj_ctrl_reset) */
    FJ_MEASUREMENT_REJECTED = 3, /**< fj_ctrl_step / fj_sim_step: the reading was non-finite or jumped
                                      implausibly: u held, estimates not updated; not a stop */
    /* errors (negative) */
    FJ_ERR_NULL_POINTER = -1,   /**< a required pointer is NULL */
    FJ_ERR_BAD_LENGTH = -2,     /**< an array length or struct size does not match */
    FJ_ERR_NOT_FINITE = -3,     /**< a value is NaN or infinite */
    FJ_ERR_NON_POSITIVE = -4,   /**< a value that must be > 0 is not (inertia, stiffness, dt, tau) */
    FJ_ERR_NOT_HURWITZ = -5,    /**< observer gains k do not make A0 = A - k e1^T Hurwitz */
    FJ_ERR_TAU_BELOW_DT = -6,   /**< a filter time constant is smaller than the sample period */
    FJ_ERR_NEGATIVE = -7,       /**< a gain or magnitude that must be >= 0 is negative */
    FJ_ERR_BAD_KIND = -8,       /**< unknown controller or disturbance kind */
    FJ_ERR_OUT_OF_RANGE = -9,   /**< a count or index is outside its allowed range */
    FJ_ERR_ALLOCATION = -10,    /**< out of memory in create/configure */
    FJ_ERR_INTERNAL = -11,      /**< an unexpected internal failure (a bug: please report) */
    FJ_ERR_ABI_MISMATCH = -12,  /**< struct size differs from the library's */
    FJ_ERR_STOPPED = -13        /**< the run has stopped (diverged or faulted): call fj_sim_reset */
};

/** Static English name and meaning of a status code; never NULL. */
FJ_API const char* fj_status_string(int32_t status);
/** The code's identifier without the prefix, lower case (FJ_ERR_NOT_FINITE ->
 *  "not_finite", FJ_MEASUREMENT_REJECTED -> "measurement_rejected"); NULL for
 *  a code that is not in enum fj_status. The one table both languages read. */
FJ_API const char* fj_status_name(int32_t status);

/** Library version string, e.g. "0.1.0". */
FJ_API const char* fj_version(void);
/** The FJ_ABI_VERSION the library was built with. */
FJ_API int32_t fj_abi_version(void);

/* ---------------------------------------------------------------- config -- */
#define FJ_MAX_SINE_TERMS 8    /**< terms of a sum-of-sines signal */
#define FJ_MAX_PLANT_CHANGES 16 /**< timed parameter changes in one run */

/** Controller kinds. */
enum fj_controller_kind {
    FJ_CONTROLLER_OPEN_LOOP = 0,     /**< u = open-loop sum of sines; K-filters run as an observer */
    FJ_CONTROLLER_BACKSTEPPING = 1,  /**< full state, known parameters, analytic derivatives */
    FJ_CONTROLLER_DSC = 2,           /**< full state, known parameters, first-order filters */
    FJ_CONTROLLER_ADSC = 3,          /**< y = q1 only, K-filters, adaptive (eq. 15-30) */
    FJ_CONTROLLER_LQG = 4,           /**< y = q1 only, known nominal model: flatness feedforward,
                                          Kalman filter with a disturbance state, pole placement (lqg.hpp) */
    FJ_CONTROLLER_AOF = 5            /**< y = q1 only, adaptive output feedback for hardware (aof.hpp) */
};

/** Gains of FJ_CONTROLLER_AOF (aof.hpp). */
typedef struct fj_aof_params {
    double bandwidth;            /**< w_c [rad/s] > 0: tracking-error poles (s + w_c)^4 */
    double observer_bandwidth;   /**< w_o [rad/s] > 0: observer poles (s + w_o)^5 */
    double regressor_bandwidth;  /**< lambda [rad/s] > 0: regression filter lambda^4/(s + lambda)^4 */
    double forgetting_time;      /**< T_f [s] > 0 (INFINITY: none): the estimator's covariance drifts by P0_3 dt/T_f per sample along the load direction */
    double dead_zone;            /**< [N m] >= 0 on the filtered prediction error */
    double covariance[4];        /**< diagonal of P0, >= 0 (aof.hpp section 4) */
    double identified_bandwidth;          /**< w_ic [rad/s] >= 0: Butterworth feedback poles after the start-up identification; 0: keep (s + w_c)^4 */
    double identified_observer_bandwidth; /**< w_io [rad/s] >= 0: Butterworth observer poles after the start-up identification; 0: keep (s + w_o)^5 */
    double activity_low;    /**< [N m] >= 0: disturbance activity at which the gains start toward the rejecting ones (with the identified gains) */
    double activity_high;   /**< [N m] > activity_low: activity at which the rejecting gains are fully in */
    double rejection_boost; /**< >= 1: radius ratio of the rejecting Butterworth patterns to the identified ones; 1: off */
    double rejection_observer_bandwidth; /**< w_ro [rad/s] >= 0: radius of the rejecting observer pattern; 0: rejection_boost w_io (ABI 7) */
} fj_aof_params;

/** Disturbance kinds: d(t) enters the motor equation, J q2'' + K (q2 - q1) + d = u. */
enum fj_disturbance_kind {
    FJ_DISTURBANCE_NONE = 0,
    FJ_DISTURBANCE_SINE = 1,  /**< d = amplitude sin(frequency t) */
    FJ_DISTURBANCE_STEP = 2   /**< d = amplitude for t >= step_time, else 0 */
};

/** Physical parameters of eq. (1). */
typedef struct fj_plant_params {
    double link_inertia;    /**< I   [kg m^2] > 0 */
    double motor_inertia;   /**< J   [kg m^2] > 0 */
    double stiffness;       /**< K   [N m/rad] > 0 */
    double gravity_torque;  /**< Mgl [N m] >= 0 */
} fj_plant_params;

/** s(t) = sum_j amplitude[j] sin(frequency[j] t + phase[j]), j < n_terms. */
typedef struct fj_sine_sum {
    int32_t n_terms;                       /**< 0..FJ_MAX_SINE_TERMS */
    double amplitude[FJ_MAX_SINE_TERMS];   /**< signal units */
    double frequency[FJ_MAX_SINE_TERMS];   /**< rad/s */
    double phase[FJ_MAX_SINE_TERMS];       /**< rad */
} fj_sine_sum;

typedef struct fj_disturbance {
    int32_t kind;       /**< enum fj_disturbance_kind */
    double amplitude;   /**< N m */
    double frequency;   /**< rad/s (sine) */
    double step_time;   /**< s (step) */
} fj_disturbance;

/** At the first sample with t >= time, the plant parameters whose bit is set
 *  in `mask` (1 = I, 2 = J, 4 = K, 8 = Mgl) take the values in `params`. */
typedef struct fj_plant_change {
    double time;            /**< s */
    uint32_t mask;
    fj_plant_params params;
} fj_plant_change;

typedef struct fj_controller_config {
    int32_t kind;                       /**< enum fj_controller_kind */
    double observer_gains[4];           /**< k (eq. 12); A0 = A - k e1^T must be Hurwitz */
    double surface_gains[4];            /**< l1..l4 (ADSC) or c1..c4 (baselines), >= 0 */
    double filter_time_constants[3];    /**< tau2..tau4 [s] (ADSC) or the DSC filters; >= dt */
    double adaptation_gains[4];         /**< diagonal of Lambda (eq. 18), >= 0 */
    double leakage;                     /**< eta >= 0 (sigma-modification, eq. 18) */
    double theta0[4];                   /**< theta_hat(0) */
    double robust_term;                 /**< Delta [N m] (eq. 30), subtracted from u */
    fj_sine_sum open_loop_input;        /**< u(t) for FJ_CONTROLLER_OPEN_LOOP [N m] */
    double torque_limit;                /**< abs(u) <= torque_limit [N m], > 0; INFINITY: none. ADSC: the
                                             K-filters see the applied torque, adaptation pauses while clamped */
    double theta_min[4];                /**< projection box of theta_hat (-INFINITY: none) */
    double theta_max[4];                /**< (INFINITY: none); a finite theta_min[3] must be > 0 */
    int32_t kfilter_init;               /**< 0: K-filters start at zero (paper); 1: at rest for y(0) */
    /* measurement plausibility (fj_ctrl_step; also in the simulation loop) */
    double max_velocity;                /**< bound on the measured positions' speed [rad/s] > 0 (default 100;
                                             INFINITY: no jump check) */
    double max_measurement_step;        /**< largest accepted jump per sample [rad] > 0; 0 (default):
                                             max_velocity dt; INFINITY: no jump check */
    int32_t max_rejections;             /**< after this many consecutive rejections (>= 1, default 100) the
                                             next finite reading is accepted (re-acquired) */
    int32_t frozen_samples;             /**< frozen sensor: a reading bit-identical for more than this many
                                             samples (default 50; 0: off) while y_d moved more than */
    double frozen_reference_change;     /**< this [rad] (> 0, default 0.01) is rejected, u held at the
                                             torque before the frozen run began */
    fj_aof_params aof;                  /**< FJ_CONTROLLER_AOF; it needs finite theta_min/theta_max */
    double bandwidth;                   /**< lqg: closed-loop bandwidth [rad/s], 0 < bandwidth dt <= 1 */
    double observer_bandwidth;          /**< lqg: Kalman filter bandwidth [rad/s], 0 < it dt <= 1 */
} fj_controller_config;

typedef struct fj_config {
    double dt;                   /**< sample period [s] > 0 (default 1e-3) */
    int32_t plant_substeps;      /**< RK4 sub-steps per sample, 1..1000 */
    double divergence_bound;     /**< stop when max|x_i| exceeds this (> 0) */
    fj_plant_params plant;
    double x0[4];                /**< [q1, q1', q2, q2'] at t = 0 */
    fj_sine_sum reference;       /**< y_d(t) [rad] */
    double reference_transition_time; /**< start-up transition from the measured q1(0) [s]; 0: none */
    int32_t encoder_counts_per_rev;   /**< quantization of the measured q1; 0: none */
    double measurement_noise_std;     /**< additive Gaussian noise on the measured q1 [rad], >= 0 */
    uint64_t noise_seed;              /**< seed of the (deterministic) noise */
    int32_t measurement_delay;        /**< 0 or 1 sample */
    fj_disturbance disturbance;
    int32_t n_plant_changes;     /**< 0..FJ_MAX_PLANT_CHANGES */
    fj_plant_change plant_changes[FJ_MAX_PLANT_CHANGES];
    fj_controller_config controller;
} fj_config;

/** Fill *cfg with the paper's scenario: I = J = 1, K = 40, Mgl = 5,
 *  x0 = [0.5, 0, 0, 0], y_d = sin t, dt = 1 ms, ADSC with the printed gains
 *  (k = [10 50 110 80], l = [10 9 6 4], tau = 0.2, Lambda = diag(950 60 830 0.3)),
 *  eta = 0, theta_hat(0) = 0, Delta = 0; no torque limit, no projection, ideal
 *  measurement, no start-up transition. cfg_size must be sizeof(fj_config). */
FJ_API int32_t fj_config_default(fj_config* cfg, size_t cfg_size);

/* ------------------------------------------------------- canonical form -- */
/** out = [a1, a2, a3, b0] (eq. 9, corrected) for params = [I, J, K, Mgl]:
 *  a1 = K (I + J)/(I J), a2 = Mgl/I, a3 = K Mgl/(I J), b0 = K/(I J).
 *  params_len = 4, out_len = 4. */
FJ_API int32_t fj_canonical_params(const double* params, size_t params_len, double* out, size_t out_len);
/** z = T x for n states (x and z are n x 4, row-major; x_len = 4 n, z_len >= x_len):
 *  z1 = q1, z2 = q1', z3 = K (q1/J + q2/I), z4 = K (q1'/J + q2'/I). */
FJ_API int32_t fj_x_to_z(const double* params, size_t params_len, const double* x, size_t x_len, double* z,
                         size_t z_len);
/** x = T^-1 z, the inverse of fj_x_to_z (same conventions). */
FJ_API int32_t fj_z_to_x(const double* params, size_t params_len, const double* z, size_t z_len, double* x,
                         size_t x_len);

/* ------------------------------------------------------------ simulation -- */
typedef struct fj_sim fj_sim;

/** One sample of the loop, taken at time t before the plant integrates. */
typedef struct fj_sample {
    double t;                     /**< s */
    double x[4];                  /**< [q1, q1', q2, q2'] at t */
    double u;                     /**< torque applied over [t, t + dt) [N m] */
    double y_ref;                 /**< y_d(t) [rad] */
    double y_meas;                /**< the controller's reading of q1 [rad] */
    int32_t flags;                /**< FJ_FLAG_SATURATED | FJ_FLAG_PROJECTION | FJ_FLAG_REJECTED | ... */
    double z_hat[4];              /**< K-filter estimate: true params (open loop), estimated (ADSC), else NaN */
    double z_hat_true_params[4];  /**< K-filter estimate with the plant's true parameters (open loop, ADSC), else NaN */
    double theta_hat[4];          /**< ADSC estimate, else NaN */
} fj_sample;

#define FJ_FLAG_SATURATED 1   /**< u was clamped to the torque limit */
#define FJ_FLAG_PROJECTION 2  /**< theta_hat was clamped to its bounds */
#define FJ_FLAG_REJECTED 4    /**< the reading was rejected: u held (status FJ_MEASUREMENT_REJECTED) */
#define FJ_FLAG_REACQUIRED 8  /**< accepted after max_rejections rejections despite its jump */
#define FJ_FLAG_FROZEN 16     /**< rejected as a frozen sensor (with FJ_FLAG_REJECTED) */
#define FJ_FLAG_RESTARTED 32  /**< first reading after a gap >= 0.1 s: filters restarted at rest on it */
#define FJ_FLAG_REDUCED_BANDWIDTH 64  /**< lqg: the saturation supervisor runs a lower bandwidth rung; aof: the limit-cycle supervisor runs a lower gain rung */

/** Caller-owned output arrays for fj_sim_run; a NULL pointer with length 0
 *  skips that signal. Row-major: x is n x 4. A non-NULL array must hold at
 *  least n (or 4 n) values. Rows after a stop are filled with NaN and their
 *  status with the stop code. */
typedef struct fj_run_buffers {
    double* t;                  size_t t_len;
    double* x;                  size_t x_len;
    double* u;                  size_t u_len;
    double* y_ref;              size_t y_ref_len;
    double* z_hat;              size_t z_hat_len;
    double* z_hat_true_params;  size_t z_hat_true_params_len;
    double* theta_hat;          size_t theta_hat_len;
    int32_t* status;            size_t status_len;
    double* y_meas;             size_t y_meas_len;
    int32_t* flags;             size_t flags_len;
} fj_run_buffers;

/** Validate cfg and create a handle at t = 0 (reset applied). On failure *out
 *  is NULL and, if err is non-NULL, a message is written to err (err_len
 *  bytes including the terminator). The only allocating call. */
FJ_API int32_t fj_sim_create(const fj_config* cfg, size_t cfg_size, fj_sim** out,
                             char* err, size_t err_len);
/** Free a handle (NULL is accepted and returns FJ_OK). */
FJ_API int32_t fj_sim_destroy(fj_sim* sim);
/** Replace the whole configuration (validated first; on failure nothing
 *  changes) and reset. No allocation. */
FJ_API int32_t fj_sim_configure(fj_sim* sim, const fj_config* cfg, size_t cfg_size);
/** Copy the active configuration into *cfg. */
FJ_API int32_t fj_sim_get_config(const fj_sim* sim, fj_config* cfg, size_t cfg_size);
/** Back to t = 0 with the configured x0, plant parameters and controller
 *  initial state. Real-time safe. */
FJ_API int32_t fj_sim_reset(fj_sim* sim);
/** Change the plant's physical parameters from the next step on (payload
 *  change). params = [I, J, K, Mgl], len = 4. Real-time safe. */
FJ_API int32_t fj_sim_set_plant_params(fj_sim* sim, const double* params, size_t len);
/** Change controller gains during a run; validated against dt. With the same
 *  kind the controller's states are kept (filter discretizations are
 *  recomputed); with another kind the new controller starts at rest. */
FJ_API int32_t fj_sim_set_controller(fj_sim* sim, const fj_controller_config* cfg,
                                     size_t cfg_size);
/** Take one sample (measure, control) and integrate the plant over dt.
 *  Returns FJ_OK, or FJ_DIVERGED / FJ_CONTROLLER_FAULT when the run stops at
 *  this sample (then *out is filled with NaN except t), or FJ_ERR_STOPPED
 *  after a stop. out may be NULL. Real-time safe. */
FJ_API int32_t fj_sim_step(fj_sim* sim, fj_sample* out, size_t out_size);
/** n_steps samples into caller arrays (one batch call). *n_valid receives the
 *  number of valid rows (n_steps unless the run stopped). Returns FJ_OK or the
 *  stop code. Real-time safe. */
FJ_API int32_t fj_sim_run(fj_sim* sim, size_t n_steps, const fj_run_buffers* buffers,
                          size_t buffers_size, size_t* n_valid);
/** Time [s] of the next sample. */
FJ_API int32_t fj_sim_time(const fj_sim* sim, double* t);
/** Time [s] at which the run stopped, NaN if it has not. */
FJ_API int32_t fj_sim_stopped_at(const fj_sim* sim, double* t);
/** Message of the handle's last failed call ("" if none); valid until the
 *  next call on the handle. NULL handle gives a static message. */
FJ_API const char* fj_sim_last_error(const fj_sim* sim);

/* ------------------------------------------------- controller component -- */
/*
 * The controller alone, for a loop that owns the plant (firmware, a robot, a
 * simulator of your own). One sample:
 *
 *     in.y = encoder_q1();  in.y_ref[0] = yd;  in.y_ref[1] = yd_dot;
 *     status = fj_ctrl_step(ctrl, &in, sizeof in, &out, sizeof out);
 *     apply_torque(out.u);            (always finite)
 *
 * Input: ADSC reads y = q1 only; backstepping and DSC read the full state
 * x = [q1, q1', q2, q2'] (they need it) and use `model` as the plant's known
 * parameters. y_ref[m] = d^m y_d/dt^m at the sample: ADSC and DSC read m <= 1,
 * backstepping m <= 4 (fj_ctrl_reference_order).
 *
 * Status of a step: FJ_OK; FJ_MEASUREMENT_REJECTED (a positive event: the
 * reading was non-finite or moved a position by more than
 * max_measurement_step (n + 1), n = rejections just before: u = the last
 * applied torque, held; the K-filters advance with y held at the last accepted
 * reading; theta_hat and the surface filters are frozen; a reading frozen
 * (bit-identical) for more than frozen_samples samples while y_d moved more
 * than frozen_reference_change is rejected too, u held at the torque from
 * before the frozen run; after max_rejections
 * rejections in a row the next finite reading is accepted: never locked out);
 * FJ_CONTROLLER_FAULT (the law produced a non-finite u: u = 0; call
 * fj_ctrl_reset); FJ_ERR_NOT_FINITE (a reference value the kind reads is not
 * finite: the call is rejected, nothing changes, out->u = the held u).
 *
 * Memory: fj_ctrl_init places the controller in caller memory (at least
 * fj_ctrl_size bytes, aligned; no heap anywhere: init, configure, reset, step
 * and run never allocate). fj_ctrl_create allocates it instead. fj_ctrl_destroy
 * ends either: it frees a created controller and only invalidates a placed one
 * (the memory stays the caller's; it may be reused by fj_ctrl_init).
 * Every call checks that the handle is a live controller (FJ_ERR_NULL_POINTER
 * otherwise).
 */
typedef struct fj_ctrl fj_ctrl;

/** A controller's whole configuration. */
typedef struct fj_ctrl_config {
    double dt;                        /**< sample period [s] > 0 */
    fj_plant_params model;            /**< nominal plant parameters (backstepping, DSC; ADSC ignores them) */
    fj_controller_config controller;  /**< kind FJ_CONTROLLER_BACKSTEPPING, _DSC or _ADSC */
} fj_ctrl_config;

/** One sample's input (see above for which fields each kind reads). */
typedef struct fj_ctrl_input {
    double y;          /**< measured q1 [rad] (ADSC) */
    double x[4];       /**< measured [q1, q1', q2, q2'] (backstepping, DSC) */
    double y_ref[5];   /**< y_d^(m), m = 0..4, at the sample [rad/s^m] */
} fj_ctrl_input;

/** One sample's output. */
typedef struct fj_ctrl_output {
    double u;             /**< torque to hold until the next sample [N m]; finite */
    int32_t flags;        /**< FJ_FLAG_SATURATED | _PROJECTION | _REJECTED | _REACQUIRED */
    int32_t status;       /**< the step's status (as returned) */
    double theta_hat[4];  /**< ADSC parameter estimate, else NaN */
    double z_hat[4];      /**< ADSC K-filter state estimate (estimated parameters), else NaN */
    double surfaces[4];   /**< ADSC s1..s4; backstepping / DSC e1..e4 */
} fj_ctrl_output;

/** Upper bounds of fj_ctrl_size for a static buffer (checked when the
 *  library is built; fj_ctrl_init still checks the real size and alignment). */
#define FJ_CTRL_STORAGE_BYTES 8192
#define FJ_CTRL_STORAGE_ALIGN 64
/** Largest fj_ctrl_state_size of the kinds of this version. */
#define FJ_CTRL_MAX_STATE 128

/** Caller arrays of fj_ctrl_run (n samples). Inputs: y (n; ADSC) or x (4 n,
 *  row-major; backstepping, DSC), y_ref (n (y_ref_order + 1), row-major rows
 *  [y_d, y_d', ...]; y_ref_order >= fj_ctrl_reference_order). An input the
 *  kind does not read may be NULL with length 0. Outputs: NULL with length 0
 *  skips one; theta_hat, z_hat, surfaces are 4 n. */
typedef struct fj_ctrl_run_buffers {
    const double* y;      size_t y_len;
    const double* x;      size_t x_len;
    const double* y_ref;  size_t y_ref_len;
    int32_t y_ref_order;
    double* u;            size_t u_len;
    int32_t* status;      size_t status_len;
    int32_t* flags;       size_t flags_len;
    double* theta_hat;    size_t theta_hat_len;
    double* z_hat;        size_t z_hat_len;
    double* surfaces;     size_t surfaces_len;
} fj_ctrl_run_buffers;

/** Defaults: dt = 1 ms, model I = J = 1, K = 40, Mgl = 5, the controller of
 *  fj_config_default (ADSC, printed gains). cfg_size = sizeof(fj_ctrl_config). */
FJ_API int32_t fj_ctrl_config_default(fj_ctrl_config* cfg, size_t cfg_size);
/** Bytes and alignment fj_ctrl_init needs (either pointer may be NULL). */
FJ_API int32_t fj_ctrl_size(size_t* bytes, size_t* align);
/** Validate cfg and place a controller at rest in mem (mem_len >= the size,
 *  mem aligned). On failure *out is NULL, mem is not a controller, and err
 *  (if non-NULL) says why. No allocation. */
FJ_API int32_t fj_ctrl_init(void* mem, size_t mem_len, const fj_ctrl_config* cfg, size_t cfg_size,
                            fj_ctrl** out, char* err, size_t err_len);
/** As fj_ctrl_init in memory from the heap (the only allocating call). */
FJ_API int32_t fj_ctrl_create(const fj_ctrl_config* cfg, size_t cfg_size, fj_ctrl** out, char* err,
                              size_t err_len);
/** End a controller: frees one from fj_ctrl_create, invalidates one from
 *  fj_ctrl_init (its memory is not touched otherwise). NULL: FJ_OK. */
FJ_API int32_t fj_ctrl_destroy(fj_ctrl* ctrl);
/** Replace the configuration (validated first; on failure nothing changes).
 *  Same kind: states kept (gains, limits, dt changed at run time); another
 *  kind: the new controller starts at rest. No allocation; not for every
 *  sample (ADSC: one 12x12 matrix exponential). */
FJ_API int32_t fj_ctrl_configure(fj_ctrl* ctrl, const fj_ctrl_config* cfg, size_t cfg_size);
/** Copy the active configuration. */
FJ_API int32_t fj_ctrl_get_config(const fj_ctrl* ctrl, fj_ctrl_config* cfg, size_t cfg_size);
/** Back to rest (no reading accepted yet, u = 0, the kind's initial state). */
FJ_API int32_t fj_ctrl_reset(fj_ctrl* ctrl);
/** One sample (see above). Real-time safe: no allocation, O(1). */
FJ_API int32_t fj_ctrl_step(fj_ctrl* ctrl, const fj_ctrl_input* in, size_t in_size, fj_ctrl_output* out,
                            size_t out_size);
/** n samples in one call (offline replay of logged data). All arrays are
 *  checked first (lengths, finite reference): on an error nothing changes.
 *  Then every sample is stepped (rejections and faults do not stop it; their
 *  codes are in status[]). Returns FJ_OK, FJ_CONTROLLER_FAULT if a sample
 *  faulted, else FJ_MEASUREMENT_REJECTED if one was rejected. *n_done (may be
 *  NULL) = samples stepped. */
FJ_API int32_t fj_ctrl_run(fj_ctrl* ctrl, size_t n, const fj_ctrl_run_buffers* buffers, size_t buffers_size,
                           size_t* n_done);
/** Highest derivative of y_d the configured kind reads (ADSC, DSC 1; backstepping 4). */
FJ_API int32_t fj_ctrl_reference_order(const fj_ctrl* ctrl, int32_t* order);
/** Number of doubles of the flat state of the configured kind. */
FJ_API int32_t fj_ctrl_state_size(const fj_ctrl* ctrl, size_t* n);
/** The whole changing state (not the configuration) as len = state_size
 *  doubles; fj_ctrl_set_state of it continues bit-identically. */
FJ_API int32_t fj_ctrl_get_state(const fj_ctrl* ctrl, double* state, size_t len);
/** Install a state from fj_ctrl_get_state of a controller of the same kind
 *  (validated: length, finite, flags and counters in range; on failure nothing
 *  changes). Real-time safe. */
FJ_API int32_t fj_ctrl_set_state(fj_ctrl* ctrl, const double* state, size_t len);
/** Message of the handle's last failed call ("" if none). */
FJ_API const char* fj_ctrl_last_error(const fj_ctrl* ctrl);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* FLEXJOINT_C_FLEXJOINT_H */
