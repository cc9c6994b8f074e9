// The controller component's C API (fj_ctrl_*) as a C caller sees it: every
// function's bad inputs, validate-then-commit, caller memory without heap,
// batch replay = steps, state round trip.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/time.h>

#include <cmath>
#include <csignal>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "flexjoint/c/flexjoint.h"

namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

fj_config corrected() {
  fj_config c;
  EXPECT_EQ(fj_config_default(&c, sizeof(c)), FJ_OK);
  for (double& tau : c.controller_filter_time_constants) tau = 0.005;
  return c;
}

struct Ctrl {
  fj_ctrl* h = nullptr;
  explicit Ctrl(const fj_config& cfg) {
    char err[256] = {0};
    EXPECT_EQ(fj_ctrl_create(&cfg, sizeof(cfg), &h, err, sizeof(err)), FJ_OK) << err;
  }
  ~Ctrl() { fj_ctrl_destroy(h); }
  Ctrl(const Ctrl&) = delete;
  Ctrl& operator=(const Ctrl&) = delete;
};

fj_ctrl_input input(int k) {
  fj_ctrl_input in;
  std::memset(&in, 0, sizeof(in));
  const double t = 1e-3 * k;
  in.y = 0.5 * std::cos(t);
  in.x[0] = in.y;
  in.x[1] = -0.5 * std::sin(t);
  in.x[2] = in.y;
  in.x[3] = in.x[1];
  in.y_ref[0] = std::sin(t);
  in.y_ref[1] = std::cos(t);
  in.y_ref[2] = -std::sin(t);
  in.y_ref[3] = -std::cos(t);
  in.y_ref[4] = std::sin(t);
  return in;
}

std::vector<double> state_of(const fj_ctrl* c) {
  size_t n = 0;
  EXPECT_EQ(fj_ctrl_state_size(c, &n), FJ_OK);
  std::vector<double> v(n);
  EXPECT_EQ(fj_ctrl_get_state(c, v.data(), v.size()), FJ_OK);
  return v;
}

}  // namespace

TEST(CtrlApi, StatusTableHasNamesForEveryCode) {
  EXPECT_STREQ(fj_status_name(FJ_MEASUREMENT_REJECTED), "measurement_rejected");
  EXPECT_STREQ(fj_status_name(FJ_ERR_STOPPED), "stopped");
  EXPECT_EQ(fj_status_name(4), nullptr);
  EXPECT_EQ(fj_status_name(-16), nullptr);
  for (int32_t s = -15; s <= 3; ++s) {
    ASSERT_NE(fj_status_name(s), nullptr) << s;
    EXPECT_STRNE(fj_status_string(s), "unknown status code") << s;
  }
  EXPECT_EQ(fj_abi_version(), FJ_ABI_VERSION);
}

TEST(CtrlApi, SizeAndInitInCallerMemory) {
  size_t bytes = 0, align = 0;
  ASSERT_EQ(fj_ctrl_size(&bytes, &align), FJ_OK);
  EXPECT_GT(bytes, 0u);
  EXPECT_LE(bytes, static_cast<size_t>(FJ_CTRL_STORAGE_BYTES));
  EXPECT_LE(align, static_cast<size_t>(FJ_CTRL_STORAGE_ALIGN));
  EXPECT_EQ(fj_ctrl_size(nullptr, nullptr), FJ_OK);
  alignas(FJ_CTRL_STORAGE_ALIGN) static unsigned char mem[FJ_CTRL_STORAGE_BYTES + FJ_CTRL_STORAGE_ALIGN];
  const fj_config cfg = corrected();
  fj_ctrl* c = nullptr;
  char err[256] = {0};
  EXPECT_EQ(fj_ctrl_init(mem, bytes - 1, &cfg, sizeof(cfg), &c, err, sizeof(err)), FJ_ERR_BAD_LENGTH);
  EXPECT_EQ(c, nullptr);
  EXPECT_NE(std::string(err).find("fj_ctrl_size"), std::string::npos) << err;
  if (align > 1) {
    EXPECT_EQ(fj_ctrl_init(mem + 1, bytes + 8, &cfg, sizeof(cfg), &c, err, sizeof(err)), FJ_ERR_OUT_OF_RANGE);
    EXPECT_NE(std::string(err).find("aligned"), std::string::npos) << err;
  }
  EXPECT_EQ(fj_ctrl_init(nullptr, bytes, &cfg, sizeof(cfg), &c, err, sizeof(err)), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_ctrl_init(mem, bytes, nullptr, sizeof(cfg), &c, err, sizeof(err)), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_ctrl_init(mem, bytes, &cfg, sizeof(cfg) - 8, &c, err, sizeof(err)), FJ_ERR_ABI_MISMATCH);
  EXPECT_EQ(fj_ctrl_init(mem, bytes, &cfg, sizeof(cfg), nullptr, err, sizeof(err)), FJ_ERR_NULL_POINTER);
  fj_config bad = cfg;
  bad.controller_kind = FJ_CONTROLLER_OPEN_LOOP;
  EXPECT_EQ(fj_ctrl_init(mem, bytes, &bad, sizeof(bad), &c, err, sizeof(err)), FJ_ERR_BAD_KIND);
  EXPECT_NE(std::string(err).find("open-loop"), std::string::npos) << err;
  bad = cfg;
  bad.simulation_dt = 0.01;  // tau = 5 ms below dt
  EXPECT_EQ(fj_ctrl_init(mem, bytes, &bad, sizeof(bad), &c, err, sizeof(err)), FJ_ERR_TAU_BELOW_DT);
  EXPECT_NE(std::string(err).find("controller.filter_time_constants[0]"), std::string::npos) << err;
  EXPECT_EQ(c, nullptr);
  // Use of a failed buffer is refused.
  EXPECT_EQ(fj_ctrl_reset(reinterpret_cast<fj_ctrl*>(mem)), FJ_ERR_BAD_HANDLE);

  ASSERT_EQ(fj_ctrl_init(mem, bytes, &cfg, sizeof(cfg), &c, err, sizeof(err)), FJ_OK) << err;
  EXPECT_EQ(static_cast<void*>(c), static_cast<void*>(mem));
  fj_ctrl_input in = input(0);
  fj_ctrl_output out;
  EXPECT_EQ(fj_ctrl_step(c, &in, sizeof(in), &out, sizeof(out)), FJ_OK);
  EXPECT_EQ(fj_ctrl_destroy(c), FJ_OK);  // placed: invalidated, memory untouched otherwise
  EXPECT_EQ(fj_ctrl_step(c, &in, sizeof(in), &out, sizeof(out)), FJ_ERR_BAD_HANDLE);
  EXPECT_STREQ(fj_ctrl_last_error(c), "not a live controller (destroyed or never initialized)");
  EXPECT_EQ(fj_ctrl_destroy(c), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_ctrl_destroy(nullptr), FJ_OK);
  // The buffer can be reused.
  ASSERT_EQ(fj_ctrl_init(mem, bytes, &cfg, sizeof(cfg), &c, err, sizeof(err)), FJ_OK) << err;
  EXPECT_EQ(fj_ctrl_destroy(c), FJ_OK);
}

TEST(CtrlApi, CallerMemoryConfigureAndHundredThousandStepsDoNotAllocate) {
  if (!flexjoint::testing::allocation_counting_available()) GTEST_SKIP() << "no allocation counting under sanitizers";
  alignas(FJ_CTRL_STORAGE_ALIGN) static unsigned char mem[FJ_CTRL_STORAGE_BYTES];
  for (int32_t kind : {FJ_CONTROLLER_ADSC, FJ_CONTROLLER_DSC, FJ_CONTROLLER_BACKSTEPPING, FJ_CONTROLLER_LQG}) {
    fj_config cfg = corrected();
    cfg.controller_kind = kind;
    for (double& tau : cfg.controller_filter_time_constants) tau = 0.01;
    fj_config changed = cfg;
    changed.controller_surface_gains[0] = 12.0;
    changed.controller_observer_gains[0] = 12.0;
    fj_ctrl* c = nullptr;
    char err[256] = {0};
    double checksum = 0.0;
    std::vector<double> state(FJ_CTRL_MAX_STATE);
    size_t n_state = 0;
    std::size_t allocations = 0;
    {
      flexjoint::testing::AllocationGuard guard;
      ASSERT_EQ(fj_ctrl_init(mem, sizeof(mem), &cfg, sizeof(cfg), &c, err, sizeof(err)), FJ_OK) << err;
      ASSERT_EQ(fj_ctrl_configure(c, &changed, sizeof(changed)), FJ_OK);
      fj_ctrl_output out;
      for (int k = 0; k < 100000; ++k) {
        fj_ctrl_input in = input(k);
        if (k % 1000 == 7) in.y = in.x[0] = kNan;  // rejections too
        const int32_t s = fj_ctrl_step(c, &in, sizeof(in), &out, sizeof(out));
        if (s != FJ_OK && s != FJ_MEASUREMENT_REJECTED) break;
        checksum += out.u;
      }
      (void)fj_ctrl_state_size(c, &n_state);
      (void)fj_ctrl_get_state(c, state.data(), n_state);
      (void)fj_ctrl_set_state(c, state.data(), n_state);
      (void)fj_ctrl_reset(c);
      allocations = guard.count();
    }
    EXPECT_EQ(allocations, 0u) << "kind " << kind;
    EXPECT_TRUE(std::isfinite(checksum));
    EXPECT_EQ(fj_ctrl_destroy(c), FJ_OK);
  }
}

TEST(CtrlApi, ConfigureIsValidateThenCommit) {
  Ctrl c(corrected());
  for (int k = 0; k < 50; ++k) {
    fj_ctrl_input in = input(k);
    fj_ctrl_output out;
    ASSERT_EQ(fj_ctrl_step(c.h, &in, sizeof(in), &out, sizeof(out)), FJ_OK);
  }
  const std::vector<double> before = state_of(c.h);
  fj_config active, after;
  ASSERT_EQ(fj_ctrl_get_config(c.h, &active, sizeof(active)), FJ_OK);
  fj_config bad = active;
  bad.controller_observer_gains[3] = 1e9;  // not Hurwitz
  EXPECT_EQ(fj_ctrl_configure(c.h, &bad, sizeof(bad)), FJ_ERR_NOT_HURWITZ);
  EXPECT_NE(std::string(fj_ctrl_last_error(c.h)).find("controller.observer_gains"), std::string::npos);
  bad = active;
  bad.plant_K = -1.0;
  EXPECT_EQ(fj_ctrl_configure(c.h, &bad, sizeof(bad)), FJ_ERR_NON_POSITIVE);
  bad = active;
  bad.controller_max_measurement_step = kNan;
  EXPECT_EQ(fj_ctrl_configure(c.h, &bad, sizeof(bad)), FJ_ERR_NOT_FINITE);
  bad = active;
  bad.controller_kind = 7;  // no such kind
  EXPECT_EQ(fj_ctrl_configure(c.h, &bad, sizeof(bad)), FJ_ERR_BAD_KIND);
  EXPECT_EQ(fj_ctrl_configure(c.h, nullptr, sizeof(bad)), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_ctrl_configure(c.h, &bad, 3), FJ_ERR_ABI_MISMATCH);
  EXPECT_EQ(fj_ctrl_configure(nullptr, &bad, sizeof(bad)), FJ_ERR_NULL_POINTER);
  ASSERT_EQ(fj_ctrl_get_config(c.h, &after, sizeof(after)), FJ_OK);
  EXPECT_EQ(std::memcmp(&active, &after, sizeof(after)), 0);
  EXPECT_EQ(state_of(c.h), before);
  EXPECT_EQ(fj_ctrl_get_config(c.h, &after, 1), FJ_ERR_ABI_MISMATCH);
  EXPECT_EQ(fj_ctrl_get_config(c.h, nullptr, sizeof(after)), FJ_ERR_NULL_POINTER);
  // A valid change commits and clears the message.
  fj_config good = active;
  good.controller_surface_gains[1] = 8.0;
  EXPECT_EQ(fj_ctrl_configure(c.h, &good, sizeof(good)), FJ_OK);
  EXPECT_STREQ(fj_ctrl_last_error(c.h), "");
}

TEST(CtrlApi, CreateBadInputs) {
  fj_ctrl* c = reinterpret_cast<fj_ctrl*>(0x1);
  char err[128] = {0};
  const fj_config cfg = corrected();
  EXPECT_EQ(fj_ctrl_create(&cfg, sizeof(cfg), nullptr, err, sizeof(err)), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_ctrl_create(nullptr, sizeof(cfg), &c, err, sizeof(err)), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(c, nullptr);
  EXPECT_EQ(fj_ctrl_create(&cfg, sizeof(cfg) + 1, &c, err, sizeof(err)), FJ_ERR_ABI_MISMATCH);
  fj_config bad = cfg;
  bad.controller_max_rejections = 0;
  EXPECT_EQ(fj_ctrl_create(&bad, sizeof(bad), &c, err, sizeof(err)), FJ_ERR_OUT_OF_RANGE);
  EXPECT_NE(std::string(err).find("controller.max_rejections"), std::string::npos) << err;
  EXPECT_EQ(fj_ctrl_create(&bad, sizeof(bad), &c, nullptr, 0), FJ_ERR_OUT_OF_RANGE);  // err optional
  EXPECT_EQ(fj_config_default(nullptr, sizeof(bad)), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_config_default(&bad, 8), FJ_ERR_ABI_MISMATCH);
}

TEST(CtrlApi, StepBadInputsAndStatuses) {
  Ctrl c(corrected());
  fj_ctrl_input in = input(0);
  fj_ctrl_output out;
  EXPECT_EQ(fj_ctrl_step(c.h, nullptr, sizeof(in), &out, sizeof(out)), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_ctrl_step(c.h, &in, sizeof(in), nullptr, sizeof(out)), FJ_ERR_NULL_POINTER);
  // Sizes of a known minor are accepted (8.0's input ends before y_motor); any other is refused.
  EXPECT_EQ(fj_ctrl_step(c.h, &in, offsetof(fj_ctrl_input, y_motor), &out, sizeof(out)), FJ_OK);
  EXPECT_EQ(fj_ctrl_step(c.h, &in, offsetof(fj_ctrl_input, y_motor) - 8, &out, sizeof(out)), FJ_ERR_ABI_MISMATCH);
  EXPECT_EQ(fj_ctrl_step(c.h, &in, sizeof(in) + 8, &out, sizeof(out)), FJ_ERR_ABI_MISMATCH);
  ASSERT_EQ(fj_ctrl_reset(c.h), FJ_OK);
  EXPECT_EQ(fj_ctrl_step(c.h, &in, sizeof(in), &out, sizeof(out) + 8), FJ_ERR_ABI_MISMATCH);
  EXPECT_EQ(fj_ctrl_step(nullptr, &in, sizeof(in), &out, sizeof(out)), FJ_ERR_NULL_POINTER);
  ASSERT_EQ(fj_ctrl_step(c.h, &in, sizeof(in), &out, sizeof(out)), FJ_OK);
  EXPECT_EQ(out.status, FJ_OK);
  const double u0 = out.u;
  in = input(1);
  in.y = kNan;
  EXPECT_EQ(fj_ctrl_step(c.h, &in, sizeof(in), &out, sizeof(out)), FJ_MEASUREMENT_REJECTED);
  EXPECT_EQ(out.status, FJ_MEASUREMENT_REJECTED);
  EXPECT_EQ(out.flags, FJ_FLAG_REJECTED);
  EXPECT_EQ(out.u, u0);
  in = input(2);
  in.y_ref[1] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(fj_ctrl_step(c.h, &in, sizeof(in), &out, sizeof(out)), FJ_ERR_NOT_FINITE);
  EXPECT_NE(std::string(fj_ctrl_last_error(c.h)).find("y_ref"), std::string::npos);
  EXPECT_TRUE(std::isfinite(out.u));
  int32_t order = -1;
  EXPECT_EQ(fj_ctrl_reference_order(c.h, &order), FJ_OK);
  EXPECT_EQ(order, 1);
  EXPECT_EQ(fj_ctrl_reference_order(c.h, nullptr), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_ctrl_reference_order(nullptr, &order), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_ctrl_reset(nullptr), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_ctrl_reset(c.h), FJ_OK);
  EXPECT_STREQ(fj_ctrl_last_error(nullptr), "NULL handle");
}

TEST(CtrlApi, RunEqualsStepsAndChecksItsArrays) {
  for (int32_t kind : {FJ_CONTROLLER_ADSC, FJ_CONTROLLER_DSC, FJ_CONTROLLER_BACKSTEPPING, FJ_CONTROLLER_LQG}) {
    fj_config cfg = corrected();
    cfg.controller_kind = kind;
    for (double& tau : cfg.controller_filter_time_constants) tau = 0.01;
    Ctrl a(cfg), b(cfg);
    const size_t n = 2000;
    std::vector<double> y(n), x(4 * n), ref(5 * n), u(n), th(4 * n), zh(4 * n), sf(4 * n);
    std::vector<int32_t> st(n), fl(n);
    std::vector<double> u_step(n);
    for (size_t i = 0; i < n; ++i) {
      fj_ctrl_input in = input(static_cast<int>(i));
      if (i == 500) in.y = in.x[0] = kNan;
      y[i] = in.y;
      for (int j = 0; j < 4; ++j) x[4 * i + static_cast<size_t>(j)] = in.x[j];
      for (int m = 0; m < 5; ++m) ref[5 * i + static_cast<size_t>(m)] = in.y_ref[m];
      fj_ctrl_output out;
      const int32_t s = fj_ctrl_step(a.h, &in, sizeof(in), &out, sizeof(out));
      ASSERT_TRUE(s == FJ_OK || s == FJ_MEASUREMENT_REJECTED);
      u_step[i] = out.u;
    }
    fj_ctrl_run_buffers rb;
    std::memset(&rb, 0, sizeof(rb));
    rb.y = y.data();
    rb.y_len = y.size();
    rb.x = x.data();
    rb.x_len = x.size();
    rb.y_ref = ref.data();
    rb.y_ref_len = ref.size();
    rb.y_ref_order = 4;
    rb.u = u.data();
    rb.u_len = u.size();
    rb.status = st.data();
    rb.status_len = st.size();
    rb.flags = fl.data();
    rb.flags_len = fl.size();
    rb.theta_hat = th.data();
    rb.theta_hat_len = th.size();
    rb.z_hat = zh.data();
    rb.z_hat_len = zh.size();
    rb.surfaces = sf.data();
    rb.surfaces_len = sf.size();
    const std::vector<double> fresh = state_of(b.h);
    // Bad arrays: rejected before any step.
    fj_ctrl_run_buffers bad = rb;
    bad.u_len = n - 1;
    EXPECT_EQ(fj_ctrl_run(b.h, n, &bad, sizeof(bad), nullptr), FJ_ERR_BAD_LENGTH);
    EXPECT_NE(std::string(fj_ctrl_last_error(b.h)).find("u holds"), std::string::npos);
    bad = rb;
    bad.y_ref_order = kind == FJ_CONTROLLER_BACKSTEPPING || kind == FJ_CONTROLLER_LQG ? 3 : 0;
    EXPECT_EQ(fj_ctrl_run(b.h, n, &bad, sizeof(bad), nullptr), FJ_ERR_OUT_OF_RANGE);
    bad = rb;
    ref[5 * 1234 + 1] = kNan;
    EXPECT_EQ(fj_ctrl_run(b.h, n, &bad, sizeof(bad), nullptr), FJ_ERR_NOT_FINITE);
    ref[5 * 1234 + 1] = std::cos(1.234);
    bad = rb;
    if (kind == FJ_CONTROLLER_ADSC || kind == FJ_CONTROLLER_LQG) {
      bad.y = nullptr;
      bad.y_len = 0;
    } else {
      bad.x = nullptr;
      bad.x_len = 0;
    }
    EXPECT_EQ(fj_ctrl_run(b.h, n, &bad, sizeof(bad), nullptr), FJ_ERR_NULL_POINTER);
    bad = rb;
    bad.theta_hat = nullptr;  // length not 0
    EXPECT_EQ(fj_ctrl_run(b.h, n, &bad, sizeof(bad), nullptr), FJ_ERR_NULL_POINTER);
    EXPECT_EQ(fj_ctrl_run(b.h, n, nullptr, sizeof(rb), nullptr), FJ_ERR_NULL_POINTER);
    EXPECT_EQ(fj_ctrl_run(b.h, n, &rb, sizeof(rb) - 8, nullptr), FJ_ERR_ABI_MISMATCH);
    EXPECT_EQ(fj_ctrl_run(nullptr, n, &rb, sizeof(rb), nullptr), FJ_ERR_NULL_POINTER);
    EXPECT_EQ(state_of(b.h), fresh);
    size_t done = 0;
    EXPECT_EQ(fj_ctrl_run(b.h, n, &rb, sizeof(rb), &done), FJ_MEASUREMENT_REJECTED);
    EXPECT_EQ(done, n);
    for (size_t i = 0; i < n; ++i) ASSERT_EQ(u[i], u_step[i]) << "kind " << kind << " sample " << i;
    EXPECT_EQ(st[500], FJ_MEASUREMENT_REJECTED);
    EXPECT_EQ(fl[500] & FJ_FLAG_REJECTED, FJ_FLAG_REJECTED);
    EXPECT_EQ(st[499], FJ_OK);
    EXPECT_EQ(state_of(a.h), state_of(b.h));
    if (kind == FJ_CONTROLLER_ADSC) {
      EXPECT_TRUE(std::isfinite(th[4 * (n - 1)]) && std::isfinite(zh[4 * (n - 1)]));
    } else if (kind == FJ_CONTROLLER_LQG) {  // Kalman estimate in z, no theta
      EXPECT_TRUE(std::isnan(th[4 * (n - 1)]) && std::isfinite(zh[4 * (n - 1)]));
    } else {
      EXPECT_TRUE(std::isnan(th[4 * (n - 1)]));
    }
    EXPECT_TRUE(std::isfinite(sf[4 * (n - 1) + 3]));
    // n = 0 is a no-op.
    EXPECT_EQ(fj_ctrl_run(b.h, 0, &rb, sizeof(rb), &done), FJ_OK);
    EXPECT_EQ(done, 0u);
  }
}

TEST(CtrlApi, StateRoundTripAndBadStates) {
  Ctrl a(corrected()), b(corrected());
  for (int k = 0; k < 700; ++k) {
    fj_ctrl_input in = input(k);
    fj_ctrl_output out;
    (void)fj_ctrl_step(a.h, &in, sizeof(in), &out, sizeof(out));
  }
  std::vector<double> s = state_of(a.h);
  EXPECT_LE(s.size(), static_cast<size_t>(FJ_CTRL_MAX_STATE));
  ASSERT_EQ(fj_ctrl_set_state(b.h, s.data(), s.size()), FJ_OK) << fj_ctrl_last_error(b.h);
  for (int k = 700; k < 1500; ++k) {
    fj_ctrl_input in = input(k);
    fj_ctrl_output oa, ob;
    fj_ctrl_step(a.h, &in, sizeof(in), &oa, sizeof(oa));
    fj_ctrl_step(b.h, &in, sizeof(in), &ob, sizeof(ob));
    ASSERT_EQ(oa.u, ob.u) << k;
    ASSERT_EQ(0, std::memcmp(oa.theta_hat, ob.theta_hat, sizeof(oa.theta_hat)));
  }
  const std::vector<double> kept = state_of(b.h);
  EXPECT_EQ(fj_ctrl_set_state(b.h, s.data(), s.size() - 1), FJ_ERR_BAD_LENGTH);
  EXPECT_NE(std::string(fj_ctrl_last_error(b.h)).find("expected"), std::string::npos);
  EXPECT_EQ(fj_ctrl_set_state(b.h, nullptr, s.size()), FJ_ERR_NULL_POINTER);
  s[12] = kNan;
  EXPECT_EQ(fj_ctrl_set_state(b.h, s.data(), s.size()), FJ_ERR_NOT_FINITE);
  EXPECT_EQ(state_of(b.h), kept);
  EXPECT_EQ(fj_ctrl_get_state(b.h, s.data(), s.size() + 1), FJ_ERR_BAD_LENGTH);
  EXPECT_EQ(fj_ctrl_get_state(b.h, nullptr, s.size()), FJ_ERR_NULL_POINTER);
  size_t n = 0;
  EXPECT_EQ(fj_ctrl_state_size(nullptr, &n), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_ctrl_state_size(b.h, nullptr), FJ_ERR_NULL_POINTER);
  // A DSC state does not fit an ADSC controller.
  fj_config dsc = corrected();
  dsc.controller_kind = FJ_CONTROLLER_DSC;
  for (double& tau : dsc.controller_filter_time_constants) tau = 0.01;
  Ctrl d(dsc);
  std::vector<double> ds = state_of(d.h);
  EXPECT_NE(fj_ctrl_set_state(b.h, ds.data(), ds.size()), FJ_OK);
}

// flexjoint.h, "Interrupts": an interrupt handler may step one handle while the code it interrupted is inside
// a call on another. A POSIX signal (SIGALRM every 50 us) stands in for the interrupt: the handler steps lqg
// handle B, the main code steps adsc handle A in a loop until B has made its steps; both sequences of u are
// bit-identical to runs of the same handles without the signal, and many of B's steps landed inside a step of A.
namespace {
namespace isr {
constexpr int kSteps = 2000;
fj_ctrl* b = nullptr;
volatile std::sig_atomic_t k = 0;        // B's steps done (written by the handler only)
volatile std::sig_atomic_t inside_a = 0;  // the main code is inside fj_ctrl_step(A)
volatile std::sig_atomic_t hits = 0;      // B's steps taken while inside_a
double u[kSteps];
int32_t status[kSteps];
void on_alarm(int) {
  if (k >= kSteps) return;
  const int i = k;
  const fj_ctrl_input in = input(i + 500);
  fj_ctrl_output out;
  status[i] = fj_ctrl_step(b, &in, sizeof in, &out, sizeof out);
  u[i] = out.u;
  if (inside_a) hits = hits + 1;
  k = i + 1;
}
}  // namespace isr
}  // namespace

TEST(CtrlApi, StepInAnInterruptOnAnotherHandleIsBitIdentical) {
  alignas(FJ_CTRL_STORAGE_ALIGN) static unsigned char mem_a[FJ_CTRL_STORAGE_BYTES], mem_b[FJ_CTRL_STORAGE_BYTES];
  fj_config cfg_a = corrected(), cfg_b = corrected();
  cfg_b.controller_kind = FJ_CONTROLLER_LQG;
  char err[256] = {0};
  fj_ctrl *a = nullptr, *b = nullptr;
  ASSERT_EQ(fj_ctrl_init(mem_a, sizeof mem_a, &cfg_a, sizeof cfg_a, &a, err, sizeof err), FJ_OK) << err;
  ASSERT_EQ(fj_ctrl_init(mem_b, sizeof mem_b, &cfg_b, sizeof cfg_b, &b, err, sizeof err), FJ_OK) << err;
  isr::b = b;
  isr::k = 0;
  isr::hits = 0;
  std::vector<double> ua;
  ua.reserve(4000000);
  struct sigaction act, old_act;
  std::memset(&act, 0, sizeof act);
  act.sa_handler = isr::on_alarm;
  sigemptyset(&act.sa_mask);
  ASSERT_EQ(sigaction(SIGALRM, &act, &old_act), 0);
  itimerval every{{0, 50}, {0, 50}}, off{{0, 0}, {0, 0}};
  ASSERT_EQ(setitimer(ITIMER_REAL, &every, nullptr), 0);
  fj_ctrl_output out;
  while (isr::k < isr::kSteps && ua.size() < ua.capacity()) {
    fj_ctrl_input in = input(static_cast<int>(ua.size() % 100000));
    if (ua.size() % 1000 == 7) in.y = in.x[0] = kNan;  // rejections too
    isr::inside_a = 1;
    const int32_t s = fj_ctrl_step(a, &in, sizeof in, &out, sizeof out);
    isr::inside_a = 0;
    ASSERT_TRUE(s == FJ_OK || s == FJ_MEASUREMENT_REJECTED) << s;
    ua.push_back(out.u);
  }
  setitimer(ITIMER_REAL, &off, nullptr);
  sigaction(SIGALRM, &old_act, nullptr);
  ASSERT_EQ(isr::k, isr::kSteps) << "the timer delivered " << isr::k << " signals in " << ua.size() << " steps of A";
  // a tenth at least (774 of 2000 measured on x86-64, the library -O3, this loop -O0: the rest landed in input())
  EXPECT_GT(isr::hits, isr::kSteps / 10) << "B's steps that interrupted a step of A";

  // The same handles' runs without the signal.
  ASSERT_EQ(fj_ctrl_reset(a), FJ_OK);
  ASSERT_EQ(fj_ctrl_reset(b), FJ_OK);
  for (std::size_t j = 0; j < ua.size(); ++j) {
    fj_ctrl_input in = input(static_cast<int>(j % 100000));
    if (j % 1000 == 7) in.y = in.x[0] = kNan;
    (void)fj_ctrl_step(a, &in, sizeof in, &out, sizeof out);
    ASSERT_EQ(std::memcmp(&out.u, &ua[j], sizeof(double)), 0) << "A, step " << j;
  }
  for (int i = 0; i < isr::kSteps; ++i) {
    const fj_ctrl_input in = input(i + 500);
    EXPECT_EQ(fj_ctrl_step(b, &in, sizeof in, &out, sizeof out), isr::status[i]);
    ASSERT_EQ(std::memcmp(&out.u, &isr::u[i], sizeof(double)), 0) << "B, step " << i;
  }
  EXPECT_EQ(fj_ctrl_destroy(a), FJ_OK);
  EXPECT_EQ(fj_ctrl_destroy(b), FJ_OK);
}
