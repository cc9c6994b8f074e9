/*
 * flexjoint C API (plain C99; no C++ types cross this header).
 *
 * Two handles:
 *  - `fj_ctrl`, the controller alone (backstepping, DSC, ADSC with K-filters,
 *    lqg, aof): the caller reads its sensor, calls fj_ctrl_step once per sample
 *    and applies u. It can live in caller-owned memory (fj_ctrl_size,
 *    fj_ctrl_init) for firmware without malloc. See "controller component".
 *  - `fj_sim`, a closed-loop simulation: runs the flexible-joint plant of
 *    eq. (1) under one of the controllers (or open loop) as a sampled-data loop
 *    at period dt: read the measurement, compute u, hold u while the plant
 *    integrates.
 * Both are configured by one struct, fj_config, whose members are the
 * configuration keys (see "configuration").
 *
 * Rules
 *  - Every function returns an int32_t status (FJ_OK = 0, negative = error,
 *    positive = an event such as divergence). fj_status_string() names it; the
 *    handle's fj_sim_last_error() / fj_ctrl_last_error() explains the last
 *    failure in words. (Exceptions: the functions that return a string, and
 *    fj_abi_version / fj_abi_minor.)
 *  - fj_sim_create(), fj_sim_configure() and fj_ctrl_create() are the only
 *    calls that may allocate. fj_sim_reset(), fj_sim_step(), fj_sim_run(), the
 *    setters and every fj_ctrl_* call but fj_ctrl_create never allocate, never
 *    throw, and run in O(1) per step: fit for a 1 kHz loop.
 *  - Every array argument carries its length; every struct argument its size
 *    (sizeof as the caller compiled it). Structs only ever grow at the end (an
 *    ABI minor, FJ_ABI_MINOR, adds members; FJ_ABI_VERSION and the SONAME
 *    change only for a real break): the library accepts the size of every minor
 *    of its major version, reads the caller's prefix and takes the defaults for
 *    the members the caller does not know; it writes only the caller's prefix.
 *    A size it does not know (a newer header than the library, or none of its
 *    sizes) is FJ_ERR_ABI_MISMATCH (fj_struct_size lists the sizes).
 *  - A call that fails validation leaves the handle exactly as it was.
 *  - Handles: an fj_sim and an fj_ctrl from fj_ctrl_create are entries of the
 *    library's table of live handles (not pointers to the object): a handle that
 *    was destroyed (or never created, or of the other kind) is refused with
 *    FJ_ERR_BAD_HANDLE by every call, fj_*_destroy included, never freed twice
 *    or read after the free. Limits: about a million live heap handles; a
 *    destroyed handle's slot is reused with a new generation, so a stale handle
 *    could alias a new one only after 2^43 (64-bit; 2^11 on a 32-bit target)
 *    reuses of that slot. An fj_ctrl placed with fj_ctrl_init is the caller's
 *    memory with a magic word (cleared by fj_ctrl_destroy).
 *  - Threading: distinct handles (fj_sim or fj_ctrl) are fully independent
 *    (no shared mutable state but the table of live heap handles: creating
 *    and destroying a heap handle takes its lock, every other call on a handle
 *    is lock-free): each may be driven from its own thread. One handle is NOT
 *    thread-safe: calls on the same handle must not overlap (serialize them,
 *    e.g. own the handle in the control thread), and a handle must not be
 *    destroyed while another thread uses it. The calls without a handle
 *    (fj_status_*, fj_flag_*, fj_version, fj_abi_*, fj_key_*, fj_output_*,
 *    fj_struct_size, fj_config_default, fj_config_preset, fj_preset_count / at / find,
 *    fj_config_set_* / get_* on the
 *    caller's own struct, fj_ctrl_size, fj_theta_box, fj_canonical_params,
 *    fj_x_to_z, fj_z_to_x) are safe from any thread. The string of
 *    fj_sim_last_error() / fj_ctrl_last_error() belongs to the handle. Tested
 *    under ThreadSanitizer (cpp/harden/tsan_two_handles.cpp).
 *  - Thread safety, in full (each point is what tsan_two_handles.cpp runs):
 *    may be shared: nothing mutable but the handle table, which the library
 *      guards itself; so handles may be created, configured, stepped, reset
 *      and destroyed in parallel threads, one thread per handle at a time, and
 *      the handle-free calls above run alongside them;
 *    may move: a handle has no thread affinity; another thread may use it
 *      after a hand-over that orders the calls (a mutex, a join, a
 *      release/acquire flag);
 *    may not be shared: one handle (fj_sim, fj_ctrl, or the caller memory of a
 *      placed fj_ctrl) between threads whose calls overlap, fj_*_last_error()
 *      included: the library takes no lock for them, such calls race (the
 *      test's --overlap run shows ThreadSanitizer reporting it). The string a
 *      fj_*_last_error() returns is valid until the next call on that handle.
 *  - Interrupts: fj_ctrl_step, fj_ctrl_run, fj_ctrl_reset, fj_ctrl_get_state,
 *    fj_ctrl_set_state, fj_ctrl_state_size, fj_ctrl_reference_order,
 *    fj_traj_step, fj_traj_sample and fj_traj_reset may be called from an
 *    interrupt handler: they take no lock, allocate nothing, make no system
 *    call and touch only the handle's memory and their arguments (the
 *    bare-metal library flexjoint::firmware links no heap and no C++ runtime:
 *    scripts/ci/fw_link_check.sh; an error formats the handle's message with
 *    snprintf, on bare metal the application's own, which then must be
 *    reentrant too). The rule is the threads' rule above: the
 *    interrupted code must not be inside a call on the same handle; an
 *    interrupt that steps one handle may preempt a call on another (ctest
 *    CtrlApi.StepInAnInterruptOnAnotherHandleIsBitIdentical runs it with a
 *    POSIX signal as the interrupt: both handles' u bit-identical to runs
 *    without it). Not from an interrupt: fj_*_create and fj_*_destroy of heap
 *    handles (the handle table's lock, the heap), fj_ctrl_init,
 *    fj_ctrl_configure, fj_traj_init and fj_traj_configure (they may run for
 *    milliseconds; the controller's configure cost and stack on a Cortex-M4F
 *    are in docs/cortex-m.md). On a Cortex-M with an FPU the handler's
 *    floating-point context must be saved (the default lazy stacking,
 *    FPCCR.ASPEN = LSPEN = 1, does it).
 *
 * Units: SI throughout (rad, rad/s, s, N m, kg m^2, N m/rad).
 *
 * The blocks between "<<< generated" and ">>> generated" come from the lists
 * in cpp/include/flexjoint/{status,kinds,flags,config_keys,outputs,presets}.def
 * (cpp/tools/gen_header.cpp writes them; ctest header_fresh fails when they
 * are stale; regenerate with `cmake --build BUILD --target fj_regenerate_header`).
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

/** The major ABI version: bumped only for a real break (a member removed or
 *  moved, a signature changed); the SONAME is libflexjoint.so.FJ_ABI_VERSION. */
#define FJ_ABI_VERSION 8
/** The minor ABI version: bumped when members are appended to a struct (a new
 *  configuration key, a new output); a caller built against any minor of this
 *  major runs against a library of the same or a later minor. */
#define FJ_ABI_MINOR 1

/** The FJ_ABI_VERSION the library was built with. */
FJ_API int32_t fj_abi_version(void);
/** The FJ_ABI_MINOR the library was built with (>= the caller's). */
FJ_API int32_t fj_abi_minor(void);
/** Library version string, e.g. "0.1.0". */
FJ_API const char* fj_version(void);

/* ---------------------------------------------------------------- status -- */
/** Status codes. 0 = success; negative = the call was rejected and changed
 *  nothing; positive = an event of the run (the call itself was well formed). */
/* <<< generated: status */
enum fj_status {
    FJ_OK = 0,  /**< success */
    FJ_DIVERGED = 1,  /**< state non-finite or beyond divergence_bound: run stopped */
    FJ_CONTROLLER_FAULT = 2,  /**< controller produced a non-finite u: run stopped, u not applied (fj_ctrl_step: u = 0; call fj_ctrl_reset) */
    FJ_MEASUREMENT_REJECTED = 3,  /**< fj_ctrl_step / fj_sim_step: the reading was non-finite or jumped implausibly: u held, estimates not updated; not a stop */
    FJ_ERR_NULL_POINTER = -1,  /**< a required pointer is NULL */
    FJ_ERR_BAD_LENGTH = -2,  /**< an array length does not match (or a list has more values than its capacity) */
    FJ_ERR_NOT_FINITE = -3,  /**< a value is NaN or infinite */
    FJ_ERR_NON_POSITIVE = -4,  /**< a value that must be > 0 is not (inertia, stiffness, dt, tau) */
    FJ_ERR_NOT_HURWITZ = -5,  /**< observer gains k do not make A0 = A - k e1^T Hurwitz */
    FJ_ERR_TAU_BELOW_DT = -6,  /**< a filter time constant is smaller than the sample period */
    FJ_ERR_NEGATIVE = -7,  /**< a gain or magnitude that must be >= 0 is negative */
    FJ_ERR_BAD_KIND = -8,  /**< unknown controller / disturbance kind or enum name; a key read or written as the wrong type */
    FJ_ERR_OUT_OF_RANGE = -9,  /**< a count, index or integer is outside its allowed range */
    FJ_ERR_ALLOCATION = -10,  /**< out of memory in create/configure */
    FJ_ERR_INTERNAL = -11,  /**< an unexpected internal failure (a bug: please report) */
    FJ_ERR_ABI_MISMATCH = -12,  /**< a struct size the library does not know, or an fj_config whose header fj_config_default did not write */
    FJ_ERR_STOPPED = -13,  /**< the run has stopped (diverged or faulted): call fj_sim_reset */
    FJ_ERR_UNKNOWN_KEY = -14,  /**< fj_config_set_* / get_*: no such key, a host-only key, or a key newer than the caller's fj_config */
    FJ_ERR_BAD_HANDLE = -15,  /**< the handle is not live: destroyed, never created, or an fj_sim passed as an fj_ctrl (or the reverse) */
};
/* >>> generated: status */

/** Static English name and meaning of a status code; never NULL
 *  ("unknown status code" for a code that is not in enum fj_status). */
FJ_API const char* fj_status_string(int32_t status);
/** The code's identifier without the prefix, lower case (FJ_ERR_NOT_FINITE ->
 *  "not_finite", FJ_MEASUREMENT_REJECTED -> "measurement_rejected"); NULL for
 *  a code that is not in enum fj_status. */
FJ_API const char* fj_status_name(int32_t status);
/** Number of status codes (the enumerators of enum fj_status). */
FJ_API int32_t fj_status_count(size_t* n);
/** The i-th status code (i < fj_status_count); FJ_ERR_OUT_OF_RANGE past the end. */
FJ_API int32_t fj_status_at(size_t i, int32_t* code);

/* ----------------------------------------------------------------- flags -- */
/** Bits of fj_sample.flags and fj_ctrl_output.flags. */
/* <<< generated: flags */
#define FJ_FLAG_SATURATED 1  /**< u was clamped to the torque limit */
#define FJ_FLAG_PROJECTION 2  /**< theta_hat was clamped to its bounds */
#define FJ_FLAG_REJECTED 4  /**< the reading was rejected: u held (status FJ_MEASUREMENT_REJECTED) */
#define FJ_FLAG_REACQUIRED 8  /**< accepted after max_rejections rejections despite its jump */
#define FJ_FLAG_FROZEN 16  /**< rejected as a frozen sensor (with FJ_FLAG_REJECTED) */
#define FJ_FLAG_RESTARTED 32  /**< first reading after a gap >= 0.1 s: filters restarted at rest on it */
#define FJ_FLAG_REDUCED_BANDWIDTH 64  /**< lqg: the saturation supervisor runs a lower bandwidth rung; aof: the limit-cycle supervisor runs a lower gain rung */
/* >>> generated: flags */

/** Number of flag bits. */
FJ_API int32_t fj_flag_count(size_t* n);
/** The i-th flag: its bit, its name ("saturated") and doc (any pointer may be
 *  NULL); FJ_ERR_OUT_OF_RANGE past the end. */
FJ_API int32_t fj_flag_at(size_t i, int32_t* bit, const char** name, const char** doc);

/* --------------------------------------------------------- configuration -- */
#define FJ_MAX_SINE_TERMS 8     /**< terms of a sum-of-sines signal */
#define FJ_TRAJ_MAX_MOVES 32    /**< moves of a trajectory (fj_traj, reference.move_targets) */
#define FJ_MAX_PLANT_CHANGES 16 /**< timed parameter changes in one run */

/** The values of the enum-valued keys (fj_config_set_string takes their names). */
/* <<< generated: kinds */
/** controller.kind */
enum fj_controller_kind {
    FJ_CONTROLLER_OPEN_LOOP = 0,  /**< "open-loop": u = open-loop sum of sines; K-filters run as an observer */
    FJ_CONTROLLER_BACKSTEPPING = 1,  /**< "backstepping": full state, known parameters, analytic derivatives */
    FJ_CONTROLLER_DSC = 2,  /**< "dsc": full state, known parameters, first-order filters */
    FJ_CONTROLLER_ADSC = 3,  /**< "adsc": y = q1 only, K-filters, adaptive (eq. 15-30) */
    FJ_CONTROLLER_LQG = 4,  /**< "lqg": y = q1 only, known nominal model: flatness feedforward, Kalman filter with a disturbance state, pole placement (lqg.hpp) */
    FJ_CONTROLLER_AOF = 5,  /**< "aof": y = q1 only, adaptive output feedback for hardware (aof.hpp) */
    FJ_CONTROLLER_DOB = 6,  /**< "dob": y = q1 (or q2), stiff joints: disturbance-observer output feedback with adaptive feedforward (dob.hpp) */
};
/** disturbance.kind: d(t) enters the motor equation, J q2'' + K (q2 - q1) + d = u. */
enum fj_disturbance_kind {
    FJ_DISTURBANCE_NONE = 0,  /**< "none": d = 0 */
    FJ_DISTURBANCE_SINE = 1,  /**< "sine": d = amplitude sin(frequency t) */
    FJ_DISTURBANCE_STEP = 2,  /**< "step": d = amplitude for t >= step_time, else 0 */
};
/** controller.kfilter_init */
enum fj_kfilter_init {
    FJ_KFILTER_INIT_ZERO = 0,  /**< "zero": the K-filters start at zero (the paper) */
    FJ_KFILTER_INIT_REST = 1,  /**< "rest": the K-filters start at rest for the first measured y */
};
/** controller.dob.sensor */
enum fj_dob_sensor {
    FJ_DOB_SENSOR_LINK = 0,  /**< "link": dob reads the link angle q1 (y); the adaptive feedforward runs */
    FJ_DOB_SENSOR_MOTOR = 1,  /**< "motor": dob reads the motor angle q2 (y_motor); no adaptation */
};
/** plant.sensors */
enum fj_plant_sensors {
    FJ_PLANT_SENSORS_LINK = 0,  /**< "link": the link angle q1 is measured (y; y_motor NaN) */
    FJ_PLANT_SENSORS_MOTOR = 1,  /**< "motor": the motor angle q2 is measured (y_motor; y NaN) */
    FJ_PLANT_SENSORS_BOTH = 2,  /**< "both": both angles are measured (y and y_motor) */
};
/** reference.kind */
enum fj_reference_kind {
    FJ_REFERENCE_SINES = 0,  /**< "sines": y_d = sum of sines (reference.amplitudes, frequencies, phases) */
    FJ_REFERENCE_MOVES = 1,  /**< "moves": rest-to-rest moves through reference.move_targets with dwell times, y_d^(0..4) continuous (trajectory.hpp) */
    FJ_REFERENCE_SAMPLES = 2,  /**< "samples": piecewise polynomials in caller storage (C++ SimConfig::reference_samples; not settable through fj_config) */
};
/** reference.feasibility and fj_traj_spec.feasibility */
enum fj_traj_feasibility {
    FJ_TRAJ_FEASIBILITY_OFF = 0,  /**< "off": no torque check */
    FJ_TRAJ_FEASIBILITY_ERROR = 1,  /**< "error": a move that needs more than torque_fraction x the torque limit is refused (FJ_ERR_OUT_OF_RANGE + message) */
    FJ_TRAJ_FEASIBILITY_STRETCH = 2,  /**< "stretch": such a move is slowed until it fits */
};
/* >>> generated: kinds */

/** A timed change of the plant: at the first sample with time >= t, the
 *  parameters whose bit is set in mask (FJ_PLANT_CHANGE_I, ...) take these
 *  values (the others keep theirs). */
typedef struct fj_plant_change {
    double t;        /**< s, >= 0, not before the previous change */
    uint32_t mask;   /**< FJ_PLANT_CHANGE_I | _J | _K | _MGL */
    double I;        /**< kg m^2 */
    double J;        /**< kg m^2 */
    double K;        /**< N m/rad */
    double Mgl;      /**< N m */
} fj_plant_change;
#define FJ_PLANT_CHANGE_I 1u
#define FJ_PLANT_CHANGE_J 2u
#define FJ_PLANT_CHANGE_K 4u
#define FJ_PLANT_CHANGE_MGL 8u

/** The whole configuration of a simulation (fj_sim) or a controller (fj_ctrl,
 *  which reads simulation.dt, the nominal plant.I/J/K/Mgl and controller.*):
 *  one member per configuration key, named after the TOML key with '.' -> '_'
 *  (plant.Mgl -> plant_Mgl, controller.aof.bandwidth ->
 *  controller_aof_bandwidth). `flexjoint keys` and docs/keys.md list every key
 *  with its type, default, unit, range and meaning.
 *
 *  Use: fj_config_default(&cfg, sizeof cfg) first (it writes the header and
 *  the defaults: the paper's scenario with the printed ADSC gains), then set
 *  members directly or by key with fj_config_set_* (off the real-time path):
 *      fj_config cfg;
 *      fj_config_default(&cfg, sizeof cfg);
 *      cfg.controller_filter_time_constants[0] = 0.005;              (a member)
 *      fj_config_set_double(&cfg, sizeof cfg, "controller.aof.bandwidth", 6.0);
 *      fj_config_set_string(&cfg, sizeof cfg, "controller.kind", "aof");
 *  Every entry point checks the header (a struct not initialized by
 *  fj_config_default, or of another major ABI, is FJ_ERR_ABI_MISMATCH) and
 *  the size; the values are validated at create / configure, with messages
 *  naming the key. Members are only appended (by a minor ABI version). */
typedef struct fj_config {
    uint32_t abi_version;  /**< written by fj_config_default: FJ_ABI_VERSION */
    uint32_t struct_size;  /**< written by fj_config_default: the cfg_size it was given */
/* <<< generated: config */
    double simulation_dt;  /**< simulation.dt [s] (> 0): sample period of the controller (u held over it) */
    int32_t simulation_plant_substeps;  /**< simulation.plant_substeps (1..1000): RK4 sub-steps of the plant per sample */
    double simulation_divergence_bound;  /**< simulation.divergence_bound (> 0): stop the run when max abs(x_i) exceeds it */
    double plant_I;  /**< plant.I [kg m^2] (> 0): link inertia I of eq. (1) (fj_ctrl: the nominal model of the baselines and lqg) */
    double plant_J;  /**< plant.J [kg m^2] (> 0): motor inertia J of eq. (1) */
    double plant_K;  /**< plant.K [N m/rad] (> 0): joint stiffness K of eq. (1) */
    double plant_Mgl;  /**< plant.Mgl [N m] (>= 0): gravity torque Mgl of eq. (1) */
    double plant_x0[4];  /**< plant.x0 [rad, rad/s] (finite): [q1, q1', q2, q2'] at t = 0 */
    int32_t plant_encoder_counts_per_rev;  /**< plant.encoder_counts_per_rev (>= 0): quantization of the measured q1 (0: none) */
    double plant_measurement_noise_std;  /**< plant.measurement_noise_std [rad] (>= 0): standard deviation of the Gaussian noise on the measured q1 */
    uint64_t plant_noise_seed;  /**< plant.noise_seed (0 .. 2^64 - 1): seed of the deterministic noise (xoshiro256**) */
    int32_t plant_measurement_delay;  /**< plant.measurement_delay [samples] (0..16): delay of the measured angles */
    int32_t reference_n_terms;  /**< reference.n_terms (0..8): terms of the reference sum of sines (the length of its three lists) */
    double reference_amplitudes[FJ_MAX_SINE_TERMS];  /**< reference.amplitudes [rad] (finite): y_d = sum A sin(w t + p): the amplitudes A, up to 8 terms; the first reference_n_terms used */
    double reference_frequencies[FJ_MAX_SINE_TERMS];  /**< reference.frequencies [rad/s] (finite, abs(w) <= pi/dt): y_d: the frequencies w; the first reference_n_terms used */
    double reference_phases[FJ_MAX_SINE_TERMS];  /**< reference.phases [rad] (finite): y_d: the phases p (the three lists have one length); the first reference_n_terms used */
    double reference_transition_time;  /**< reference.transition_time [s] (0 or >= dt): start-up transition T: the controller's reference starts at the measured q1(0) at rest and joins y_d with time constant T (0: off) */
    int32_t disturbance_kind;  /**< disturbance.kind (a choice): disturbance torque d(t) on the motor: none, sine (A sin(w t)), step (A for t >= step_time); enum fj_disturbance_kind */
    double disturbance_amplitude;  /**< disturbance.amplitude [N m] (finite): amplitude A of the disturbance */
    double disturbance_frequency;  /**< disturbance.frequency [rad/s] (finite; sine: abs(w) <= pi/dt): frequency w of the sine disturbance */
    double disturbance_step_time;  /**< disturbance.step_time [s] (finite): time of the step disturbance */
    int32_t plant_change_count;  /**< plant_change.count (0..16): number of timed plant changes */
    fj_plant_change plant_change[FJ_MAX_PLANT_CHANGES];  /**< plant_change [s, plant.*] (t >= 0 in order; the parameters valid): timed parameter changes, e.g. [{t=10.0, Mgl=7.5}] (keys t, I, J, K, Mgl; up to 16); the first plant_change_count used */
    int32_t controller_kind;  /**< controller.kind (a choice): the controller: open-loop, backstepping, dsc, adsc (the paper), lqg (known-model baseline), aof (hardware), dob (stiff joints); enum fj_controller_kind */
    double controller_observer_gains[4];  /**< controller.observer_gains (A0 = A - k e1^T Hurwitz): k of the K-filters (eq. 12) */
    double controller_surface_gains[4];  /**< controller.surface_gains (>= 0): l1..l4 (ADSC), c1..c4 (backstepping, DSC) */
    double controller_filter_time_constants[3];  /**< controller.filter_time_constants [s] (>= dt): tau2..tau4 (ADSC), the DSC filters */
    double controller_adaptation_gains[4];  /**< controller.adaptation_gains (>= 0): diagonal of Lambda (eq. 18) */
    double controller_leakage;  /**< controller.leakage (>= 0): eta: sigma-modification of the adaptation (eq. 18) */
    double controller_theta0[4];  /**< controller.theta0 (finite; adsc: within theta_bounds): theta_hat(0) */
    double controller_robust_term;  /**< controller.robust_term [N m] (finite): Delta, subtracted from u (eq. 30) */
    int32_t controller_open_loop_input_n_terms;  /**< controller.open_loop_input.n_terms (0..8): terms of the open-loop input (the length of its three lists) */
    double controller_open_loop_input_amplitudes[FJ_MAX_SINE_TERMS];  /**< controller.open_loop_input.amplitudes [N m] (finite): open-loop: u(t) = sum A sin(w t + p), the amplitudes A; the first controller_open_loop_input_n_terms used */
    double controller_open_loop_input_frequencies[FJ_MAX_SINE_TERMS];  /**< controller.open_loop_input.frequencies [rad/s] (finite, abs(w) <= pi/dt): open-loop input: the frequencies w; the first controller_open_loop_input_n_terms used */
    double controller_open_loop_input_phases[FJ_MAX_SINE_TERMS];  /**< controller.open_loop_input.phases [rad] (finite): open-loop input: the phases p; the first controller_open_loop_input_n_terms used */
    double controller_torque_limit;  /**< controller.torque_limit [N m] (> 0, or none): abs(u) <= limit; ADSC feeds the clamped torque to its K-filters and pauses adaptation while clamped; INFINITY: none */
    double controller_theta_bounds[4][2];  /**< controller.theta_bounds (lo <= hi; a finite lower bound of theta4 > 0; or none): projection box of theta_hat, [[lo, hi] x 4] (none: no projection); [i][0] lo, [i][1] hi; -INFINITY, INFINITY: none */
    double controller_parameter_ranges[4][2];  /**< controller.parameter_ranges (0 < lo <= hi (Mgl: 0 <= lo); not with theta_bounds; or none): instead of theta_bounds: {I=[lo,hi], J, K, Mgl}, mapped through theta = [I + J, Mgl J/K, Mgl, I J/K]; [I, J, K, Mgl][lo, hi]; NaN: none */
    int32_t controller_kfilter_init;  /**< controller.kfilter_init (a choice): K-filters start at zero (paper) or at rest for the first measured q1; enum fj_kfilter_init */
    double controller_aof_bandwidth;  /**< controller.aof.bandwidth [rad/s] (> 0, <= pi/dt): aof: tracking-error poles (s + w_c)^4 */
    double controller_aof_observer_bandwidth;  /**< controller.aof.observer_bandwidth [rad/s] (> 0, <= pi/dt): aof: extended-state observer poles (s + w_o)^5; the noise knob */
    double controller_aof_regressor_bandwidth;  /**< controller.aof.regressor_bandwidth [rad/s] (> 0, <= pi/dt): aof: the estimator's regression filter lambda^4/(s + lambda)^4 */
    double controller_aof_forgetting_time;  /**< controller.aof.forgetting_time [s] (> 0 (inf: none)): aof: the estimator's covariance drifts by P0_3 dt/T_f per sample along the load direction [0, theta_c2/theta_c3, 1, 0] */
    double controller_aof_dead_zone;  /**< controller.aof.dead_zone [N m] (>= 0): aof: dead zone on the filtered prediction error */
    double controller_aof_covariance[4];  /**< controller.aof.covariance (>= 0): aof: P0 (units of the prediction-error variance); P(0) = 10 P0 for the start-up identification */
    double controller_aof_identified_bandwidth;  /**< controller.aof.identified_bandwidth [rad/s] (>= 0, <= pi/dt): aof: after the start-up identification the feedback blends to Butterworth poles of this radius; 0: keep (s + w_c)^4 */
    double controller_aof_identified_observer_bandwidth;  /**< controller.aof.identified_observer_bandwidth [rad/s] (>= 0, <= pi/dt): aof: ... and the observer switches to Butterworth poles of this radius; 0: keep (s + w_o)^5 */
    double controller_aof_activity_low;  /**< controller.aof.activity_low [N m] (>= 0): aof, with both identified bandwidths: activity (RMS of the band-limited lumped-disturbance estimate about its 1 s mean) at which observer and feedback start toward the rejecting patterns */
    double controller_aof_activity_high;  /**< controller.aof.activity_high [N m] (> activity_low): aof: activity at which the rejecting patterns are fully in */
    double controller_aof_rejection_boost;  /**< controller.aof.rejection_boost (>= 1): aof: radius of the rejecting Butterworth patterns / the identified ones (1: no scheduling) */
    double controller_aof_rejection_observer_bandwidth;  /**< controller.aof.rejection_observer_bandwidth [rad/s] (>= 0, <= pi/dt): aof: radius of the rejecting observer pattern, for a wider observer / feedback ratio while rejecting; 0: rejection_boost x identified_observer_bandwidth */
    double controller_max_velocity;  /**< controller.max_velocity [rad/s] (> 0 (inf: no jump check)): physical bound on the measured positions' speed: a reading that jumps more than max_velocity dt per sample is rejected (u held) */
    double controller_max_measurement_step;  /**< controller.max_measurement_step [rad] (>= 0 (inf: no jump check)): largest accepted jump of a reading per sample; 0: max_velocity dt */
    int32_t controller_max_rejections;  /**< controller.max_rejections [samples] (>= 1): after this many consecutive rejected readings the next finite one is accepted (re-acquired) */
    int32_t controller_frozen_samples;  /**< controller.frozen_samples [samples] (>= 0 (0: off)): a reading bit-identical for more than this many samples while y_d moved more than frozen_reference_change is a frozen sensor: rejected, u held */
    double controller_frozen_reference_change;  /**< controller.frozen_reference_change [rad] (> 0): see frozen_samples */
    double controller_bandwidth;  /**< controller.bandwidth [rad/s] (0 < bandwidth dt <= 1): lqg: closed-loop bandwidth: the plant poles on the Butterworth circle of this radius */
    double controller_observer_bandwidth;  /**< controller.observer_bandwidth [rad/s] (0 < it dt <= 1): lqg: Kalman filter bandwidth (its 5 poles, disturbance state included, near the Butterworth circle of this radius) */
    double controller_dob_bandwidth;  /**< controller.dob.bandwidth [rad/s] (>= 0, <= pi/dt): dob: feedback's rigid pair, Butterworth-2 of radius w_c; 0: the gain rule */
    double controller_dob_observer_bandwidth;  /**< controller.dob.observer_bandwidth [rad/s] (>= 0, <= pi/dt): dob: observer's rigid pair and disturbance, Butterworth-3 of radius w_o; 0: the gain rule */
    double controller_dob_damping;  /**< controller.dob.damping ([0, 1)): dob: damping of the feedback's elastic pair; 0: the gain rule */
    double controller_dob_observer_damping;  /**< controller.dob.observer_damping ([0, 1)): dob: damping of the observer's elastic pair; 0: the gain rule */
    int32_t controller_dob_sensor;  /**< controller.dob.sensor (a choice): dob: the measured angle, link (q1) or motor (q2, no adaptation); enum fj_dob_sensor */
    int32_t controller_dob_adaptation;  /**< controller.dob.adaptation (0 or 1): dob: 1: adaptive feedforward from the estimator (link sensor); 0: the nominal feedforward */
    double controller_dob_regressor_bandwidth;  /**< controller.dob.regressor_bandwidth [rad/s] (> 0, <= pi/dt): dob: the estimator's regression filter lambda^4/(s + lambda)^4 */
    double controller_dob_forgetting_time;  /**< controller.dob.forgetting_time [s] (> 0 (inf: none)): dob: the estimator's random walk along the load direction */
    double controller_dob_dead_zone;  /**< controller.dob.dead_zone [N m] (>= 0): dob: dead zone on the estimator's filtered prediction error */
    double controller_dob_error_scale;  /**< controller.dob.error_scale [N m] (> 0): dob: sigma_e of the estimator's prior, P(0) = (half-width / sigma_e)^2 per parameter */
    double controller_dob_identified_threshold;  /**< controller.dob.identified_threshold (> 0): dob: a parameter enters the feedforward once its relative posterior std (estimator.hpp 6.) is below it */
    double controller_dob_friction_bounds[4];  /**< controller.dob.friction_bounds [N m s/rad, N m] (lo <= 0 <= hi, finite): dob: [b_lo, b_hi, Fc_lo, Fc_hi], box of the estimated total viscous and motor Coulomb friction; 0, 0: off */
    double controller_dob_coulomb_velocity;  /**< controller.dob.coulomb_velocity [rad/s] (> 0): dob: v_c of the Coulomb regressor tanh(q2' / v_c) */
    double plant_link_viscous_friction;  /**< plant.link_viscous_friction [N m s/rad] (>= 0, finite): b1: link viscous friction b1 q1' (plant.hpp) */
    double plant_motor_viscous_friction;  /**< plant.motor_viscous_friction [N m s/rad] (>= 0, finite): b2: motor viscous friction b2 q2' */
    double plant_motor_coulomb_friction;  /**< plant.motor_coulomb_friction [N m] (>= 0, finite): Fc: motor Coulomb friction Fc sgn(q2'), sticking while abs(net torque) < Fc */
    double plant_transmission_damping;  /**< plant.transmission_damping [N m s/rad] (>= 0, finite): D: damping D (q1' - q2') beside the spring K */
    double plant_torque_lag;  /**< plant.torque_lag [s] (>= 0, finite): T: first-order current-loop lag T tau' = u - tau of the applied torque (0: tau = u) */
    int32_t plant_sensors;  /**< plant.sensors (a choice): the measured angles: link (q1), motor (q2) or both; same encoder counts and noise std; enum fj_plant_sensors */
    int32_t reference_kind;  /**< reference.kind (sines or moves): which reference y_d: the sum of sines, or the moves of reference.move_targets (reference.hpp); enum fj_reference_kind */
    double reference_start;  /**< reference.start [rad] (finite): moves: y_d before the first move */
    double reference_initial_hold;  /**< reference.initial_hold [s] (>= 0): moves: hold at reference.start before the first move (the idle start) */
    int32_t reference_n_moves;  /**< reference.n_moves (0..32): moves of the reference (the length of reference.move_targets) */
    double reference_move_targets[FJ_TRAJ_MAX_MOVES];  /**< reference.move_targets [rad] (finite): moves: the waypoints, up to 32; each move rest to rest, y_d^(0..4) continuous; the first reference_n_moves used */
    int32_t reference_n_move_dwells;  /**< reference.n_move_dwells (0..32): length of reference.move_dwells */
    double reference_move_dwells[FJ_TRAJ_MAX_MOVES];  /**< reference.move_dwells [s] (>= 0; none or one per target): moves: the hold after arriving at each target (none: 0); the first reference_n_move_dwells used */
    int32_t reference_n_move_durations;  /**< reference.n_move_durations (0..32): length of reference.move_durations */
    double reference_move_durations[FJ_TRAJ_MAX_MOVES];  /**< reference.move_durations [s] (>= 0; none or one per target): moves: the least duration of each move (none, 0: as fast as the limits allow); the first reference_n_move_durations used */
    double reference_max_velocity;  /**< reference.max_velocity [rad/s] (> 0 or none): moves: velocity limit of y_d (none: no limit); INFINITY: none */
    double reference_max_acceleration;  /**< reference.max_acceleration [rad/s^2] (> 0 or none): moves: acceleration limit of y_d (none: no limit); INFINITY: none */
    double reference_max_jerk;  /**< reference.max_jerk [rad/s^3] (> 0 or none): moves: jerk limit of y_d (none: no limit); INFINITY: none */
    int32_t reference_feasibility;  /**< reference.feasibility (a choice): moves: the torque check against the plant (plant.*) and controller.torque_limit: off, error or stretch; enum fj_traj_feasibility */
    double reference_torque_fraction;  /**< reference.torque_fraction ((0, 1]): moves: the share of the torque limit the moves' feedforward may use */
/* >>> generated: config */
} fj_config;

/** Fill *cfg (cfg_size = sizeof(fj_config) as the caller compiled it) with the
 *  header and the defaults: the paper's scenario: I = J = 1, K = 40, Mgl = 5,
 *  x0 = [0.5, 0, 0, 0], y_d = sin t, dt = 1 ms, ADSC with the printed gains
 *  (k = [10 50 110 80], l = [10 9 6 4], tau = 0.2, Lambda = diag(950 60 830
 *  0.3)), eta = 0, theta_hat(0) = 0, Delta = 0; no torque limit, no
 *  projection, ideal measurement, no start-up transition. */
FJ_API int32_t fj_config_default(fj_config* cfg, size_t cfg_size);

/** The presets: the configuration files shipped with the Python package
 *  (the TOML files of python/flexjoint/configs) as fj_config values, for firmware that
 *  configures from C. Each is fj_config_default with the keys its file sets
 *  that live in fj_config; the file's host-only keys (simulation.duration,
 *  ...) are the Python package's (an fj_sim runs as long as it is stepped).
 *  Generated: presets.def, written from the TOML files by
 *  scripts/update_presets.py (pytest test_presets fails when it is stale). */
/* <<< generated: presets */
enum fj_preset {
    FJ_PRESET_DEFAULT = 0,  /**< "default": fj_config_default: the paper's scenario, ADSC with the printed gains */
    FJ_PRESET_HARDWARE = 1,  /**< "hardware": python/flexjoint/configs/hardware.toml: the shipped hardware controller, adaptive output feedback, on the issue-4 scenario; controller.kind aof; host-only, not in fj_config (flexjoint.simulate reads them): simulation.duration = 20.0 */
    FJ_PRESET_LQG = 2,  /**< "lqg": python/flexjoint/configs/lqg.toml: the known-model baseline on the issue-4 scenario; controller.kind lqg; host-only, not in fj_config (flexjoint.simulate reads them): simulation.duration = 20.0 */
    FJ_PRESET_RECOMMENDED = 3,  /**< "recommended": python/flexjoint/configs/recommended.toml: the recommended practical ADSC on the issue-4 scenario; controller.kind adsc; host-only, not in fj_config (flexjoint.simulate reads them): simulation.duration = 20.0 */
};
/* >>> generated: presets */

/** Fill *cfg (cfg_size = sizeof(fj_config) as the caller compiled it) with the
 *  header and preset `preset` (enum fj_preset): FJ_PRESET_DEFAULT is
 *  fj_config_default; FJ_PRESET_HARDWARE the shipped hardware controller (kind
 *  aof with its gains, |u| <= 20 N m, theta_hat(0) and the parameter ranges,
 *  mapped to the theta box at create / configure as when set by key). Then set
 *  members as after fj_config_default. Off the real-time path (it builds the
 *  whole struct); no allocation. A firmware's controller:
 *      fj_config cfg;
 *      fj_config_preset(&cfg, sizeof cfg, FJ_PRESET_HARDWARE);
 *      cfg.simulation_dt = 0.0005;                          (e.g. a 2 kHz loop)
 *      fj_ctrl_init(mem, sizeof mem, &cfg, sizeof cfg, &ctrl, err, sizeof err);
 *  Statuses: FJ_ERR_NULL_POINTER; FJ_ERR_BAD_KIND (not a preset: see
 *  fj_preset_count); FJ_ERR_ABI_MISMATCH (a cfg_size the library does not know,
 *  or an older struct that cannot hold a key the preset sets). On failure *cfg
 *  is not written. New in ABI 8.1 (with fj_preset_count / at / find). */
FJ_API int32_t fj_config_preset(fj_config* cfg, size_t cfg_size, int32_t preset);
/** Number of presets (the enumerators of enum fj_preset, 0 .. n-1). */
FJ_API int32_t fj_preset_count(size_t* n);
/** The i-th preset: its value (= i), its name ("hardware", the file's stem;
 *  "default") and doc (static strings; any pointer may be NULL);
 *  FJ_ERR_OUT_OF_RANGE past the end. */
FJ_API int32_t fj_preset_at(size_t i, int32_t* preset, const char** name, const char** doc);
/** The preset named `name` ("hardware"); FJ_ERR_BAD_KIND if none. */
FJ_API int32_t fj_preset_find(const char* name, int32_t* preset);

/* ---------------------------------------------------------- the key table -- */
/** How a key is stored (fj_key_info.type). */
enum fj_key_type {
    FJ_KEY_DOUBLE = 0,      /**< double (count 1) or double[count] */
    FJ_KEY_OPTIONAL = 1,    /**< double; INFINITY = none */
    FJ_KEY_INT32 = 2,       /**< int32_t */
    FJ_KEY_UINT64 = 3,      /**< uint64_t */
    FJ_KEY_ENUM = 4,        /**< int32_t, one of `choices` (value = index) */
    FJ_KEY_COUNT = 5,       /**< int32_t: the used length of the lists whose count_offset is this key's offset */
    FJ_KEY_LIST = 6,        /**< double[count] of which the int32_t at count_offset are used */
    FJ_KEY_PAIRS = 7,       /**< double[count][2]: [lo, hi] pairs; none = [-INFINITY, INFINITY] each */
    FJ_KEY_RANGES = 8,      /**< double[4][2]: [lo, hi] of I, J, K, Mgl; none = NaN */
    FJ_KEY_CHANGES = 9,     /**< fj_plant_change[count], the int32_t at count_offset used */
    FJ_KEY_HOST_DOUBLE = 10,/**< not in fj_config: read by the Python package (host_default) */
    FJ_KEY_HOST_INT = 11    /**< not in fj_config: read by the Python package (host_default) */
};
#define FJ_KEY_USE_SIM 1u      /**< fj_sim reads the key */
#define FJ_KEY_USE_CTRL 2u     /**< fj_ctrl reads the key */
#define FJ_KEY_USE_HOST 4u     /**< only the Python package reads it (not in fj_config) */
#define FJ_KEY_INTERNAL 8u     /**< not a configuration-file key (the count of a list) */

/** One configuration key (fj_key_at). Strings are static. */
typedef struct fj_key_info {
    const char* path;     /**< "controller.aof.bandwidth" */
    const char* member;   /**< "controller_aof_bandwidth"; NULL for a host-only key */
    int32_t type;         /**< enum fj_key_type */
    uint32_t use;         /**< FJ_KEY_USE_* | FJ_KEY_INTERNAL */
    size_t count;         /**< 1, the array length, the list capacity, the pairs */
    size_t offset;        /**< offsetof(fj_config, member); SIZE_MAX for a host-only key */
    size_t size;          /**< sizeof the member (0 for a host-only key) */
    size_t count_offset;  /**< LIST, CHANGES: offset of the int32_t count; else SIZE_MAX */
    const char* const* choices;  /**< ENUM: the names, value = index; else NULL */
    size_t n_choices;     /**< ENUM: number of choices; else 0 */
    const char* unit;     /**< SI unit, "" for none */
    const char* range;    /**< the values the validation accepts, in words */
    const char* doc;      /**< one line */
    double host_default;  /**< host-only keys: the default; else NaN (read fj_config_default) */
    int32_t abi_minor;    /**< the FJ_ABI_MINOR in which the key appeared */
} fj_key_info;

/** Number of keys of the table. */
FJ_API int32_t fj_key_count(size_t* n);
/** The i-th key (i < fj_key_count); writes info_size bytes (sizeof as the
 *  caller compiled it); FJ_ERR_OUT_OF_RANGE past the end. */
FJ_API int32_t fj_key_at(size_t i, fj_key_info* info, size_t info_size);
/** The index of the key `path` (FJ_ERR_UNKNOWN_KEY if none). */
FJ_API int32_t fj_key_find(const char* path, size_t* index);

/*
 * Key-value access to an fj_config (off the real-time path; the struct members
 * are the fast way). `path` is a key of the table, or one element of it:
 * "plant.x0[2]" (an array or a list: index < count; a list's count does not
 * change), "controller.theta_bounds[1][0]" (pairs: [i][0] = lo, [i][1] = hi;
 * also for parameter_ranges, i = 0..3 for I, J, K, Mgl),
 * "plant_change[3].Mgl" (t, I, J, K, Mgl: setting a parameter sets its mask
 * bit; setting any field of change i raises plant_change.count to i + 1).
 * Values are not validated here (fj_sim_create / configure / fj_ctrl_* do,
 * with messages naming the key). Statuses: FJ_ERR_UNKNOWN_KEY (no such key, a
 * host-only key, or a key newer than the caller's struct), FJ_ERR_BAD_KIND (the
 * key has another type, or an unknown enum name), FJ_ERR_OUT_OF_RANGE (an
 * integer that does not fit the member, an index past the end),
 * FJ_ERR_BAD_LENGTH (fj_config_set_doubles: n is not the array's length, or
 * more than a list's capacity), FJ_ERR_ABI_MISMATCH (cfg_size or header).
 */
/** DOUBLE (scalar or element), OPTIONAL (INFINITY = none), LIST / PAIRS /
 *  RANGES / plant_change elements. */
FJ_API int32_t fj_config_set_double(fj_config* cfg, size_t cfg_size, const char* path, double value);
FJ_API int32_t fj_config_get_double(const fj_config* cfg, size_t cfg_size, const char* path, double* value);
/** INT32, ENUM (the value), COUNT, UINT64 (value >= 0). */
FJ_API int32_t fj_config_set_int(fj_config* cfg, size_t cfg_size, const char* path, int64_t value);
FJ_API int32_t fj_config_get_int(const fj_config* cfg, size_t cfg_size, const char* path, int64_t* value);
/** UINT64 (the whole range). */
FJ_API int32_t fj_config_set_uint64(fj_config* cfg, size_t cfg_size, const char* path, uint64_t value);
FJ_API int32_t fj_config_get_uint64(const fj_config* cfg, size_t cfg_size, const char* path, uint64_t* value);
/** ENUM by name ("aof"); the getter gives the static name (NULL: a value that
 *  is not a choice, status FJ_ERR_BAD_KIND). */
FJ_API int32_t fj_config_set_string(fj_config* cfg, size_t cfg_size, const char* path, const char* value);
FJ_API int32_t fj_config_get_string(const fj_config* cfg, size_t cfg_size, const char* path, const char** value);
/** A whole DOUBLE array (n = its length), LIST (n <= capacity: the values and
 *  the count = n; the rest of the list is zeroed), PAIRS or RANGES (n = 2 count,
 *  [lo0, hi0, lo1, hi1, ...]). The getter writes *n values (at most cap; a list:
 *  its count). */
FJ_API int32_t fj_config_set_doubles(fj_config* cfg, size_t cfg_size, const char* path, const double* values,
                                     size_t n);
FJ_API int32_t fj_config_get_doubles(const fj_config* cfg, size_t cfg_size, const char* path, double* values,
                                     size_t cap, size_t* n);

/** The theta box of controller.parameter_ranges (what the controllers use):
 *  ranges = [I_lo, I_hi, J_lo, J_hi, K_lo, K_hi, Mgl_lo, Mgl_hi] (len 8),
 *  box = [lo, hi] of theta = [I + J, Mgl J/K, Mgl, I J/K] (len 8). Validated
 *  (0 < lo <= hi; Mgl: 0 <= lo). */
FJ_API int32_t fj_theta_box(const double* ranges, size_t ranges_len, double* box, size_t box_len);

/* --------------------------------------------------------- struct sizes -- */
/** The structs whose size the library checks. */
enum fj_struct {
    FJ_STRUCT_CONFIG = 0,
    FJ_STRUCT_SAMPLE = 1,
    FJ_STRUCT_RUN_BUFFERS = 2,
    FJ_STRUCT_CTRL_INPUT = 3,
    FJ_STRUCT_CTRL_OUTPUT = 4,
    FJ_STRUCT_CTRL_RUN_BUFFERS = 5,
    FJ_STRUCT_KEY_INFO = 6,
    FJ_STRUCT_OUTPUT_INFO = 7,
    FJ_STRUCT_TRAJ_SPEC = 8
};
/** sizeof struct `which` as of ABI FJ_ABI_VERSION.minor (0 <= minor <=
 *  fj_abi_minor(); -1: the library's own). The library accepts exactly these
 *  sizes. */
FJ_API int32_t fj_struct_size(int32_t which, int32_t minor, size_t* size);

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

/* --------------------------------------------------------------- outputs -- */
/** The output signals (outputs.def): of fj_sim_step / fj_sim_run, or of
 *  fj_ctrl_step / fj_ctrl_run. */
enum fj_output_set { FJ_OUTPUTS_SIM = 0, FJ_OUTPUTS_CTRL = 1 };
/** One output signal (fj_output_at). */
typedef struct fj_output_info {
    const char* name;        /**< "theta_hat" */
    int32_t is_int;          /**< 0: double, 1: int32_t */
    size_t cols;             /**< values per sample */
    size_t sample_offset;    /**< offset in fj_sample / fj_ctrl_output; SIZE_MAX if not there */
    size_t buffer_offset;    /**< offset of its pointer in fj_run_buffers / fj_ctrl_run_buffers (the
                                  length follows the pointer) */
    const char* unit;
    const char* doc;
    int32_t abi_minor;       /**< the FJ_ABI_MINOR in which it appeared */
} fj_output_info;
FJ_API int32_t fj_output_count(int32_t set, size_t* n);
FJ_API int32_t fj_output_at(int32_t set, size_t i, fj_output_info* info, size_t info_size);

/* ------------------------------------------------------------ simulation -- */
typedef struct fj_sim fj_sim;

/** One sample of the loop, taken at time t before the plant integrates. */
typedef struct fj_sample {
/* <<< generated: sample */
    double t;  /**< [s] time of the sample */
    double x[4];  /**< [rad, rad/s] [q1, q1', q2, q2'] at t */
    double u;  /**< [N m] torque applied over [t, t + dt) */
    double y_ref;  /**< [rad] y_d(t) (the user's reference, without the start-up transition) */
    double z_hat[4];  /**< K-filter estimate of z: true params (open loop), estimated (adsc, aof), the Kalman estimate (lqg), else NaN */
    double z_hat_true_params[4];  /**< K-filter estimate with the plant's true parameters (open loop, adsc, aof), else NaN */
    double theta_hat[4];  /**< parameter estimate (adsc, aof), else NaN */
    double y_meas;  /**< [rad] the controller's reading of q1 */
    int32_t flags;  /**< FJ_FLAG_* bits (u clamped, theta_hat projected, reading rejected, ...) */
    double y_motor;  /**< [rad] the controller's reading of q2 (plant.sensors motor or both), else NaN */
    double tau;  /**< [N m] motor torque tau(t) (plant.torque_lag's state; no lag: u) */
/* >>> generated: sample */
} fj_sample;

/** Caller-owned output arrays for fj_sim_run; a NULL pointer with length 0
 *  skips that signal. Row-major: x is n x 4. A non-NULL array must hold at
 *  least n (or 4 n) values. Rows after a stop are filled with NaN (t continues
 *  on the sample grid, flags 0) and their status with the stop code. */
typedef struct fj_run_buffers {
/* <<< generated: run_buffers */
    double* t; size_t t_len;  /**< n values: time of the sample */
    double* x; size_t x_len;  /**< 4 n values: [q1, q1', q2, q2'] at t */
    double* u; size_t u_len;  /**< n values: torque applied over [t, t + dt) */
    double* y_ref; size_t y_ref_len;  /**< n values: y_d(t) (the user's reference, without the start-up transition) */
    double* z_hat; size_t z_hat_len;  /**< 4 n values: K-filter estimate of z: true params (open loop), estimated (adsc, aof), the Kalman estimate (lqg), else NaN */
    double* z_hat_true_params; size_t z_hat_true_params_len;  /**< 4 n values: K-filter estimate with the plant's true parameters (open loop, adsc, aof), else NaN */
    double* theta_hat; size_t theta_hat_len;  /**< 4 n values: parameter estimate (adsc, aof), else NaN */
    int32_t* status; size_t status_len;  /**< n values: FJ_OK, or the stop code from the stop on */
    double* y_meas; size_t y_meas_len;  /**< n values: the controller's reading of q1 */
    int32_t* flags; size_t flags_len;  /**< n values: FJ_FLAG_* bits (u clamped, theta_hat projected, reading rejected, ...) */
    double* y_motor; size_t y_motor_len;  /**< n values: the controller's reading of q2 (plant.sensors motor or both), else NaN */
    double* tau; size_t tau_len;  /**< n values: motor torque tau(t) (plant.torque_lag's state; no lag: u) */
/* >>> generated: run_buffers */
} fj_run_buffers;

/** Validate cfg and create a handle at t = 0 (reset applied). On failure *out
 *  is NULL and, if err is non-NULL, a message is written to err (err_len
 *  bytes including the terminator). Allocates. */
FJ_API int32_t fj_sim_create(const fj_config* cfg, size_t cfg_size, fj_sim** out,
                             char* err, size_t err_len);
/** Free a handle (NULL is accepted and returns FJ_OK; a destroyed one is
 *  FJ_ERR_BAD_HANDLE). */
FJ_API int32_t fj_sim_destroy(fj_sim* sim);
/** Replace the whole configuration (validated first; on failure nothing
 *  changes) and reset. No allocation. */
FJ_API int32_t fj_sim_configure(fj_sim* sim, const fj_config* cfg, size_t cfg_size);
/** reference.kind = "samples": a piecewise polynomial y_d(t), copied into
 *  storage the handle owns (allocates; not real-time), then the whole
 *  configuration with reference.kind = samples is installed and reset, as by
 *  fj_sim_configure (on failure nothing changes). Segment i covers
 *  [breaks[i], breaks[i + 1]); row i of coefs (degree + 1 values, degree
 *  0..9) holds the coefficients of (t - breaks[i])^0 .. ^degree (scipy
 *  PPoly's c[::-1, i]); n_breaks = segments + 1, coefs_len = segments x
 *  (degree + 1). Refused, naming the first offender: non-finite values,
 *  breaks that do not increase, a jump of y_d^(0..4) at a break above
 *  continuity_tolerance (default choice 1e-6) x the peak of |y_d^(m)|. The
 *  reference holds its last value after the last break. A later
 *  fj_sim_configure with reference.kind = samples keeps these segments;
 *  fj_sim_create cannot take them (create with another kind, then call this). */
FJ_API int32_t fj_sim_set_reference_samples(fj_sim* sim, const double* breaks, size_t n_breaks,
                                            const double* coefs, size_t coefs_len, int32_t degree,
                                            double continuity_tolerance);
/** Copy the active configuration into *cfg (cfg_size bytes, the header
 *  included); controller.parameter_ranges comes back as none, with the theta
 *  box it maps to in controller.theta_bounds (an equivalent configuration). */
FJ_API int32_t fj_sim_get_config(const fj_sim* sim, fj_config* cfg, size_t cfg_size);
/** Back to t = 0 with the configured x0, plant parameters and controller
 *  initial state. Real-time safe. */
FJ_API int32_t fj_sim_reset(fj_sim* sim);
/** Change the plant's physical parameters from the next step on (payload
 *  change). params = [I, J, K, Mgl], len = 4. Real-time safe. */
FJ_API int32_t fj_sim_set_plant_params(fj_sim* sim, const double* params, size_t len);
/** Change the controller during a run: the controller.* keys of cfg (the rest
 *  of cfg is ignored); validated against dt. With the same kind the
 *  controller's states are kept (filter discretizations are recomputed); with
 *  another kind the new controller starts at rest. */
FJ_API int32_t fj_sim_set_controller(fj_sim* sim, const fj_config* cfg, size_t cfg_size);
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
 *  next call on the handle. A NULL or dead handle gives a static message. */
FJ_API const char* fj_sim_last_error(const fj_sim* sim);

/* ------------------------------------------------------------ plant only -- */
/** The plant and its encoders without a controller (identification,
 *  experiments): the same model, integration and measurement as fj_sim
 *  (plant.hpp, measurement.hpp), driven by the caller's torque sequence.
 *  It reads plant.* (x0, losses, sensors, encoder, noise, delay),
 *  simulation.dt, simulation.plant_substeps, simulation.divergence_bound and
 *  disturbance.*; plant_change and the controller's keys are ignored.
 *
 *  Convention (the one of fj_sim's rows): sample k is at t_k = k dt (k counts
 *  from the last reset; consecutive runs continue). x[k] is the true state
 *  x(t_k) [q1, q1', q2, q2'] and y[k] / y_motor[k] the readings taken at t_k
 *  (quantized, noisy, delayed: measurement.hpp), before u[k] acts; then u[k]
 *  is held over [t_k, t_k + dt) (zero-order hold). An open-loop fj_sim with
 *  the same torques gives the same x and y_meas bit for bit. An angle that
 *  plant.sensors does not measure reads NaN. */
typedef struct fj_plant fj_plant;

/** Validate cfg (its plant part) and create a plant at t = 0 (reset with
 *  plant.x0). On failure *out is NULL and err (if non-NULL) holds the
 *  message. Allocates. */
FJ_API int32_t fj_plant_create(const fj_config* cfg, size_t cfg_size, fj_plant** out, char* err, size_t err_len);
/** Free a plant (NULL: FJ_OK; a destroyed one: FJ_ERR_BAD_HANDLE). */
FJ_API int32_t fj_plant_destroy(fj_plant* plant);
/** Back to t = 0: the state x0 (x0_len = 4: [q1, q1', q2, q2'], the torque
 *  lag's state tau = 0; x0_len = 5: tau = x0[4]) or, with NULL, 0, plant.x0;
 *  the encoders' noise and delay lines restart. x0 must be finite. Real-time
 *  safe. */
FJ_API int32_t fj_plant_reset(fj_plant* plant, const double* x0, size_t x0_len);
/** n samples with the torques u[0..n) (u_len >= n, all finite: checked before
 *  anything changes). Outputs (NULL, 0 skips one; else at least 4 n / n
 *  values): x the true states x(t_k), row-major n x 4; y the measured link
 *  angles; y_motor the measured motor angles. If the state becomes
 *  non-finite or exceeds simulation.divergence_bound at sample k, rows k..n-1
 *  are NaN, FJ_DIVERGED is returned and the plant refuses to run until
 *  reset. Real-time safe: no allocation, O(n substeps). */
FJ_API int32_t fj_plant_run(fj_plant* plant, size_t n, const double* u, size_t u_len, double* x, size_t x_len,
                            double* y, size_t y_len, double* y_motor, size_t y_motor_len);
/** The current state [q1, q1', q2, q2'] (len 4) or with tau (len 5), and the
 *  time of the next sample (t may be NULL). */
FJ_API int32_t fj_plant_state(const fj_plant* plant, double* x, size_t len, double* t);
/** Message of the plant's last error ("" if none). */
FJ_API const char* fj_plant_last_error(const fj_plant* plant);

/* ------------------------------------------------- controller component -- */
/*
 * The controller alone, for a loop that owns the plant (firmware, a robot, a
 * simulator of your own). One sample:
 *
 *     in.y = encoder_q1();  in.y_ref[0] = yd;  in.y_ref[1] = yd_dot;
 *     status = fj_ctrl_step(ctrl, &in, sizeof in, &out, sizeof out);
 *     apply_torque(out.u);            (always finite)
 *
 * Configuration: the same fj_config as a simulation; the controller reads
 * simulation.dt, plant.I/J/K/Mgl (the nominal model of the baselines and lqg)
 * and the controller.* keys.
 *
 * Input: ADSC, lqg and aof read y = q1 only; dob reads y = q1, or y_motor =
 * q2 with controller.dob.sensor = motor; backstepping and DSC read the full
 * state x = [q1, q1', q2, q2'] (they need it) and use the nominal plant
 * parameters as the known ones. y_ref[m] = d^m y_d/dt^m at the sample: ADSC
 * and DSC read m <= 1, backstepping, lqg, aof and dob m <= 4
 * (fj_ctrl_reference_order).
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
 * Every call checks that the handle is a live controller (FJ_ERR_BAD_HANDLE
 * otherwise; FJ_ERR_NULL_POINTER for NULL).
 */
typedef struct fj_ctrl fj_ctrl;

/** One sample's input (see above for which fields each kind reads). */
typedef struct fj_ctrl_input {
    double y;          /**< measured q1 [rad] (ADSC, lqg, aof) */
    double x[4];       /**< measured [q1, q1', q2, q2'] (backstepping, DSC) */
    double y_ref[5];   /**< y_d^(m), m = 0..4, at the sample [rad/s^m] */
    double y_motor;    /**< measured q2 [rad] (dob with controller.dob.sensor = motor); ABI 8.1: a
                            caller's 8.0 struct (without it) reads 0 */
} fj_ctrl_input;

/** One sample's output. */
typedef struct fj_ctrl_output {
/* <<< generated: ctrl_output */
    double u;  /**< [N m] torque to hold until the next sample; always finite */
    int32_t status;  /**< the step's status (as returned) */
    int32_t flags;  /**< FJ_FLAG_* bits */
    double theta_hat[4];  /**< parameter estimate (adsc, aof), else NaN */
    double z_hat[4];  /**< state estimate in z (adsc, aof: with the estimated parameters; lqg), else NaN */
    double surfaces[4];  /**< adsc s1..s4; backstepping / DSC e1..e4 */
/* >>> generated: ctrl_output */
} fj_ctrl_output;

/** Upper bounds of fj_ctrl_size for a static buffer (checked when the
 *  library is built; fj_ctrl_init still checks the real size and alignment).
 *  The kinds share one storage (a controller is as large as its largest
 *  kind), so the 8.0 bound holds for every kind of 8.x. FJ_CTRL_MAX_STATE
 *  grew in 8.1 (kind dob: 128 -> 256 values); a buffer of the 8.0 bound still
 *  holds the state of every 8.0 kind, and fj_ctrl_get_state refuses a buffer
 *  too small for dob's with a clear error. */
#define FJ_CTRL_STORAGE_BYTES 8192
#define FJ_CTRL_STORAGE_ALIGN 64
/** Largest fj_ctrl_state_size of the kinds of this version. */
#define FJ_CTRL_MAX_STATE 256

/** Caller arrays of fj_ctrl_run (n samples). Inputs: y (n; ADSC, lqg, aof) or
 *  x (4 n, row-major; backstepping, DSC), y_ref (n (y_ref_order + 1),
 *  row-major rows [y_d, y_d', ...]; y_ref_order >= fj_ctrl_reference_order).
 *  An input the kind does not read may be NULL with length 0. Outputs (the
 *  rows of fj_output_at(FJ_OUTPUTS_CTRL, ...)): NULL with length 0 skips one;
 *  theta_hat, z_hat, surfaces are 4 n. */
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

/** Bytes and alignment fj_ctrl_init needs (either pointer may be NULL). */
FJ_API int32_t fj_ctrl_size(size_t* bytes, size_t* align);
/** Validate cfg and place a controller at rest in mem (mem_len >= the size,
 *  mem aligned). On failure *out is NULL, mem is not a controller, and err
 *  (if non-NULL) says why. No allocation. */
FJ_API int32_t fj_ctrl_init(void* mem, size_t mem_len, const fj_config* cfg, size_t cfg_size,
                            fj_ctrl** out, char* err, size_t err_len);
/** As fj_ctrl_init in memory from the heap (the only allocating call). */
FJ_API int32_t fj_ctrl_create(const fj_config* cfg, size_t cfg_size, fj_ctrl** out, char* err,
                              size_t err_len);
/** End a controller: frees one from fj_ctrl_create, invalidates one from
 *  fj_ctrl_init (its memory is not touched otherwise). NULL: FJ_OK; a
 *  destroyed one: FJ_ERR_BAD_HANDLE. */
FJ_API int32_t fj_ctrl_destroy(fj_ctrl* ctrl);
/** Replace the configuration (validated first; on failure nothing changes).
 *  Same kind: states kept (gains, limits, dt changed at run time); another
 *  kind: the new controller starts at rest. No allocation; not for every
 *  sample (ADSC: one 12x12 matrix exponential). */
FJ_API int32_t fj_ctrl_configure(fj_ctrl* ctrl, const fj_config* cfg, size_t cfg_size);
/** Copy the active configuration: simulation.dt, plant.I/J/K/Mgl and the
 *  controller.* keys (parameter_ranges as in fj_sim_get_config); the keys the
 *  controller does not read hold their defaults. */
FJ_API int32_t fj_ctrl_get_config(const fj_ctrl* ctrl, fj_config* cfg, size_t cfg_size);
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
/** Highest derivative of y_d the configured kind reads (ADSC, DSC 1; backstepping, lqg, aof 4). */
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
/** Export: the controller's computed configuration data (every member
 *  configure() set: the discretizations, the Riccati and pole-placement gains,
 *  the constants; not the state) as n_data doubles and n_ints int64s, for
 *  fj_ctrl_init_exported in firmware that never runs configure's numerics
 *  (`flexjoint export-c` writes them, with the fj_config, as a C header;
 *  docs/export-c.md). Format: ints[0..7] = {magic 0x666a6578, format 1, kind,
 *  FJ_ABI_VERSION, n_data, n_ints, 8 (double), the state size}, data[0] = dt,
 *  then the members in a fixed order (flexjoint/export.hpp); exact (binary
 *  doubles). Sizes for the configured kind (they depend on the kind only). */
FJ_API int32_t fj_ctrl_export_size(const fj_ctrl* ctrl, size_t* n_data, size_t* n_ints);
/** Write the export data (n_data, n_ints exactly those of
 *  fj_ctrl_export_size, else FJ_ERR_BAD_LENGTH). The controller is not changed. */
FJ_API int32_t fj_ctrl_export(const fj_ctrl* ctrl, double* data, size_t n_data, int64_t* ints, size_t n_ints);
/** As fj_ctrl_init with the data of fj_ctrl_export from a controller
 *  configured with cfg (its fj_ctrl_get_config): validates cfg (the cheap
 *  checks of fj_ctrl_init), checks the format tag (FJ_ERR_ABI_MISMATCH: magic,
 *  format, ABI or scalar size; FJ_ERR_BAD_KIND: another kind than cfg's;
 *  FJ_ERR_BAD_LENGTH: truncated or too long; FJ_ERR_NOT_FINITE: a NaN;
 *  FJ_ERR_OUT_OF_RANGE: another dt, an integer or bool out of range), loads
 *  the data and resets: the controller then steps bit-identically to the one
 *  exported. It skips configure's numerics (no matrix exponential, no Riccati
 *  equation, no pole placement, and not the default configure of the default
 *  constructor fj_ctrl_init runs first): its cost is the config conversion and
 *  validation plus one pass over the data (docs/export-c.md has the figures).
 *  Values may be +-inf (an unbounded box, no torque limit), never NaN. On
 *  failure *out is NULL, mem is not a controller, err says why. No allocation. */
FJ_API int32_t fj_ctrl_init_exported(void* mem, size_t mem_len, const fj_config* cfg, size_t cfg_size,
                                     const double* data, size_t n_data, const int64_t* ints, size_t n_ints,
                                     fj_ctrl** out, char* err, size_t err_len);
/** Message of the handle's last failed call ("" if none). */
FJ_API const char* fj_ctrl_last_error(const fj_ctrl* ctrl);

/* ------------------------------------------------- trajectory generator -- */
/**
 * fj_traj: the reference generator alone (trajectory.hpp), for firmware that
 * feeds fj_ctrl: from a start position, after an initial hold, a list of
 * moves (waypoint targets, each followed by a dwell); every move is the
 * rest-to-rest degree-9 profile (y_d^(0..4) continuous, at rest at both
 * ends), as short as the velocity / acceleration / jerk limits allow, and
 * checked against the nominal model's torque (the flatness inverse dynamics
 * of eq. 1) with feasibility = error (refuse, naming the move, its peak
 * torque and the duration from which it fits) or stretch (slow the move until
 * its peak torque is torque_fraction x torque_limit).
 *
 *     fj_traj_spec spec;  fj_traj_spec_default(&spec, sizeof spec);
 *     spec.max_velocity = 2.0;  spec.torque_limit = 20.0;
 *     spec.feasibility = FJ_TRAJ_FEASIBILITY_STRETCH;  spec.torque_fraction = 0.5;
 *     double targets[] = {1.0, 0.0}, dwell[] = {0.5, 0.5};
 *     static _Alignas(FJ_TRAJ_STORAGE_ALIGN) unsigned char mem[FJ_TRAJ_STORAGE_BYTES];
 *     fj_traj* tr;  char err[256];
 *     fj_traj_init(mem, sizeof mem, &spec, sizeof spec, targets, 2, dwell, 2, NULL, 0, &tr, err, sizeof err);
 *     for (;;) { double yd[5]; fj_traj_step(tr, yd, 5); ... fj_ctrl_step with yd ... }
 *
 * Memory and time: fj_traj_init places it in caller memory (fj_traj_size),
 * fj_traj_create on the heap (the only allocating call; a handle of the
 * handle table). init / create / configure plan the moves (milliseconds: the
 * torque search), no heap in init / configure. fj_traj_reset, fj_traj_step,
 * fj_traj_sample and the getters never allocate and are O(1) per sample
 * (step: a cursor; sample: O(1) while t moves forward, else a binary search).
 * Before the first segment y_d is the start, after the end the last target,
 * with derivatives 0. At most FJ_TRAJ_MAX_MOVES moves (re-plan a longer
 * program in pieces).
 */
typedef struct fj_traj fj_traj;

/* FJ_TRAJ_MAX_MOVES: with FJ_MAX_SINE_TERMS above (the capacity of reference.move_targets too). */
/** Upper bounds of fj_traj_size for a static buffer (checked when the library is built). */
#define FJ_TRAJ_STORAGE_BYTES 12288
#define FJ_TRAJ_STORAGE_ALIGN 64

/* enum fj_traj_feasibility (fj_traj_spec.feasibility, reference.feasibility): with the kinds above. */
/** What set a move's duration (fj_traj_move_info). */
enum fj_traj_bound {
    FJ_TRAJ_BOUND_NONE = 0,          /**< no motion (target = previous position) */
    FJ_TRAJ_BOUND_DURATION = 1,      /**< the move's own duration (a lower bound) */
    FJ_TRAJ_BOUND_VELOCITY = 2,
    FJ_TRAJ_BOUND_ACCELERATION = 3,
    FJ_TRAJ_BOUND_JERK = 4,
    FJ_TRAJ_BOUND_TORQUE = 5         /**< stretched to fit the torque limit */
};

/** Limits and the model of a trajectory (size-tolerant like fj_config: fill
 *  it with fj_traj_spec_default, which writes the header; members are only
 *  appended). A limit of INFINITY is no limit. */
typedef struct fj_traj_spec {
    uint32_t abi_version;     /**< written by fj_traj_spec_default: FJ_ABI_VERSION */
    uint32_t struct_size;     /**< written by fj_traj_spec_default: the spec_size it was given */
    double dt;                /**< [s] > 0: the sample period of fj_traj_step (default 0.001) */
    double start;             /**< [rad] y_d before the first move (default 0) */
    double initial_hold;      /**< [s] >= 0: hold at start before the first move, the idle start (default 0) */
    double max_velocity;      /**< [rad/s] > 0, INFINITY: none (default) */
    double max_acceleration;  /**< [rad/s^2] > 0, INFINITY: none (default) */
    double max_jerk;          /**< [rad/s^3] > 0, INFINITY: none (default) */
    int32_t feasibility;      /**< enum fj_traj_feasibility (default OFF) */
    int32_t reserved;         /**< 0 */
    double torque_fraction;   /**< (0, 1]: the share of torque_limit the moves may use (default 1) */
    double torque_limit;      /**< [N m] > 0, INFINITY: none, no check (default) */
    double plant[4];          /**< the nominal model [I, J, K, Mgl] of eq. (1) (default: the plant.* defaults) */
} fj_traj_spec;

/** Defaults and the header {FJ_ABI_VERSION, spec_size}. */
FJ_API int32_t fj_traj_spec_default(fj_traj_spec* spec, size_t spec_size);
/** Bytes and alignment fj_traj_init needs (either pointer may be NULL). */
FJ_API int32_t fj_traj_size(size_t* bytes, size_t* align);
/** Validate and plan, then place the trajectory at t = 0 in mem (mem_len >=
 *  fj_traj_size, aligned). Moves: targets[n] (n = n_targets <= FJ_TRAJ_MAX_MOVES;
 *  0: hold start), dwell[n] (>= 0; NULL with length 0: none), durations[n]
 *  (lower bounds of each move's duration, >= 0; 0 or NULL with length 0: the
 *  limits decide). On failure *out is NULL and err says why (the key-style
 *  name of the bad value, e.g. "reference.moves[2].dwell"). No allocation. */
FJ_API int32_t fj_traj_init(void* mem, size_t mem_len, const fj_traj_spec* spec, size_t spec_size,
                            const double* targets, size_t n_targets, const double* dwell, size_t dwell_len,
                            const double* durations, size_t durations_len, fj_traj** out, char* err,
                            size_t err_len);
/** As fj_traj_init in memory from the heap (the only allocating call). */
FJ_API int32_t fj_traj_create(const fj_traj_spec* spec, size_t spec_size, const double* targets, size_t n_targets,
                              const double* dwell, size_t dwell_len, const double* durations, size_t durations_len,
                              fj_traj** out, char* err, size_t err_len);
/** Frees one from fj_traj_create, invalidates one from fj_traj_init. NULL: FJ_OK. */
FJ_API int32_t fj_traj_destroy(fj_traj* traj);
/** Re-plan (arguments as fj_traj_init); on failure nothing changes and
 *  fj_traj_last_error says why. Back to t = 0 on success. No allocation. */
FJ_API int32_t fj_traj_configure(fj_traj* traj, const fj_traj_spec* spec, size_t spec_size, const double* targets,
                                 size_t n_targets, const double* dwell, size_t dwell_len, const double* durations,
                                 size_t durations_len);
/** Back to sample 0 (t = 0). Real-time safe. */
FJ_API int32_t fj_traj_reset(fj_traj* traj);
/** yd[0..yd_len) = y_d^(0..yd_len-1) at t_k = k dt (1 <= yd_len <= 5), then k
 *  advances: call once per sample from init / reset. Real-time safe, O(1). */
FJ_API int32_t fj_traj_step(fj_traj* traj, double* yd, size_t yd_len);
/** yd (n x 5, row-major: the derivatives 0..4 per time) at the times t[0..n)
 *  (any order, finite; yd_len >= 5 n). Does not move the fj_traj_step
 *  cursor. Real-time safe. */
FJ_API int32_t fj_traj_sample(fj_traj* traj, const double* t, size_t n, double* yd, size_t yd_len);
/** End of the last move's dwell [s] (0: no segment). */
FJ_API int32_t fj_traj_duration(const fj_traj* traj, double* duration);
/** Number of moves planned. */
FJ_API int32_t fj_traj_move_count(const fj_traj* traj, size_t* n);
/** Move i's plan (each output may be NULL): start time [s], duration [s],
 *  peak |u| on the nominal model [N m] and when it occurs [s], what set its
 *  duration (enum fj_traj_bound). */
FJ_API int32_t fj_traj_move_info(const fj_traj* traj, size_t i, double* start_time, double* duration,
                                 double* peak_torque, double* peak_torque_time, int32_t* bound);
/** Message of the handle's last failed call ("" if none). */
FJ_API const char* fj_traj_last_error(const fj_traj* traj);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* FLEXJOINT_C_FLEXJOINT_H */
