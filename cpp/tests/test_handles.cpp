// Heap handles that survive misuse (issue 25 item 11): an fj_sim or an fj_ctrl from fj_ctrl_create
// destroyed twice, or used after destroy, or passed as the other kind, is refused with
// FJ_ERR_BAD_HANDLE: never a double free, never a read of freed memory. ctest runs this under the
// ASan+UBSan build and scripts/ci/harden.sh under valgrind, which would report either.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "flexjoint/c/flexjoint.h"

namespace {

fj_config defaults() {
  fj_config c;
  EXPECT_EQ(fj_config_default(&c, sizeof c), FJ_OK);
  for (double& tau : c.controller_filter_time_constants) tau = 0.005;
  return c;
}

fj_sim* new_sim() {
  const fj_config c = defaults();
  fj_sim* s = nullptr;
  char err[256] = {0};
  EXPECT_EQ(fj_sim_create(&c, sizeof c, &s, err, sizeof err), FJ_OK) << err;
  return s;
}

fj_ctrl* new_ctrl() {
  const fj_config c = defaults();
  fj_ctrl* h = nullptr;
  char err[256] = {0};
  EXPECT_EQ(fj_ctrl_create(&c, sizeof c, &h, err, sizeof err), FJ_OK) << err;
  return h;
}

}  // namespace

TEST(Handles, SimulationDestroyedTwiceOrUsedAfterDestroyIsRefused) {
  fj_sim* s = new_sim();
  fj_sample sample;
  ASSERT_EQ(fj_sim_step(s, &sample, sizeof sample), FJ_OK);
  ASSERT_EQ(fj_sim_destroy(s), FJ_OK);
  EXPECT_EQ(fj_sim_destroy(s), FJ_ERR_BAD_HANDLE);  // was a double free (ASan abort, valgrind "Invalid free")
  EXPECT_EQ(fj_sim_step(s, &sample, sizeof sample), FJ_ERR_BAD_HANDLE);  // was a read of freed memory
  EXPECT_EQ(fj_sim_reset(s), FJ_ERR_BAD_HANDLE);
  double t = 0;
  EXPECT_EQ(fj_sim_time(s, &t), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_sim_stopped_at(s, &t), FJ_ERR_BAD_HANDLE);
  const double p[4] = {1, 1, 40, 5};
  EXPECT_EQ(fj_sim_set_plant_params(s, p, 4), FJ_ERR_BAD_HANDLE);
  fj_config c = defaults();
  EXPECT_EQ(fj_sim_configure(s, &c, sizeof c), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_sim_get_config(s, &c, sizeof c), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_sim_set_controller(s, &c, sizeof c), FJ_ERR_BAD_HANDLE);
  fj_run_buffers b;
  std::memset(&b, 0, sizeof b);
  size_t n = 7;
  EXPECT_EQ(fj_sim_run(s, 10, &b, sizeof b, &n), FJ_ERR_BAD_HANDLE);
  EXPECT_STREQ(fj_sim_last_error(s), "not a live simulation handle (destroyed or never created)");
  EXPECT_EQ(fj_sim_destroy(nullptr), FJ_OK);
  EXPECT_EQ(fj_sim_step(nullptr, nullptr, 0), FJ_ERR_NULL_POINTER);
  // A pointer that never was a handle (even, odd) is refused without being read.
  EXPECT_EQ(fj_sim_reset(reinterpret_cast<fj_sim*>(&c)), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_sim_reset(reinterpret_cast<fj_sim*>(uintptr_t{0x12345})), FJ_ERR_BAD_HANDLE);
}

TEST(Handles, HeapControllerDestroyedTwiceOrUsedAfterDestroyIsRefused) {
  fj_ctrl* h = new_ctrl();
  fj_ctrl_input in;
  std::memset(&in, 0, sizeof in);
  fj_ctrl_output out;
  ASSERT_EQ(fj_ctrl_step(h, &in, sizeof in, &out, sizeof out), FJ_OK);
  ASSERT_EQ(fj_ctrl_destroy(h), FJ_OK);
  EXPECT_EQ(fj_ctrl_destroy(h), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_ctrl_step(h, &in, sizeof in, &out, sizeof out), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_ctrl_reset(h), FJ_ERR_BAD_HANDLE);
  fj_config c = defaults();
  EXPECT_EQ(fj_ctrl_configure(h, &c, sizeof c), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_ctrl_get_config(h, &c, sizeof c), FJ_ERR_BAD_HANDLE);
  int32_t order = 0;
  EXPECT_EQ(fj_ctrl_reference_order(h, &order), FJ_ERR_BAD_HANDLE);
  size_t n = 0;
  EXPECT_EQ(fj_ctrl_state_size(h, &n), FJ_ERR_BAD_HANDLE);
  double state[FJ_CTRL_MAX_STATE];
  EXPECT_EQ(fj_ctrl_get_state(h, state, 1), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_ctrl_set_state(h, state, 1), FJ_ERR_BAD_HANDLE);
  fj_ctrl_run_buffers rb;
  std::memset(&rb, 0, sizeof rb);
  EXPECT_EQ(fj_ctrl_run(h, 0, &rb, sizeof rb, nullptr), FJ_ERR_BAD_HANDLE);
  EXPECT_STREQ(fj_ctrl_last_error(h), "not a live controller (destroyed or never initialized)");
}

TEST(Handles, AHandleOfOneKindIsRefusedByTheOther) {
  fj_sim* s = new_sim();
  fj_ctrl* h = new_ctrl();
  fj_ctrl_input in;
  std::memset(&in, 0, sizeof in);
  fj_ctrl_output out;
  EXPECT_EQ(fj_ctrl_step(reinterpret_cast<fj_ctrl*>(s), &in, sizeof in, &out, sizeof out), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_ctrl_destroy(reinterpret_cast<fj_ctrl*>(s)), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_sim_step(reinterpret_cast<fj_sim*>(h), nullptr, 0), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_sim_destroy(reinterpret_cast<fj_sim*>(h)), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_sim_step(s, nullptr, 0), FJ_OK);  // both still live
  EXPECT_EQ(fj_ctrl_step(h, &in, sizeof in, &out, sizeof out), FJ_OK);
  EXPECT_EQ(fj_sim_destroy(s), FJ_OK);
  EXPECT_EQ(fj_ctrl_destroy(h), FJ_OK);
}

TEST(Handles, AStaleHandleDoesNotAliasTheSlotsNextHandle) {
  // Destroy, create: the new handle reuses the slot with a new generation; the old one stays dead.
  std::vector<fj_sim*> stale;
  for (int i = 0; i < 50; ++i) {
    fj_sim* s = new_sim();
    for (fj_sim* old : stale) {
      ASSERT_NE(old, s);
      ASSERT_EQ(fj_sim_reset(old), FJ_ERR_BAD_HANDLE);
    }
    ASSERT_EQ(fj_sim_reset(s), FJ_OK);
    ASSERT_EQ(fj_sim_destroy(s), FJ_OK);
    stale.push_back(s);
  }
}

TEST(Handles, ManyLiveHandlesAndConcurrentCreateDestroy) {
  // More live handles than one chunk of the table (4096), then four threads creating, stepping and
  // destroying their own handles while the others do the same (the table's lock, lock-free lookups).
  std::vector<fj_ctrl*> live;
  for (int i = 0; i < 5000; ++i) live.push_back(new_ctrl());
  fj_ctrl_input in;
  std::memset(&in, 0, sizeof in);
  fj_ctrl_output out;
  for (fj_ctrl* h : live) ASSERT_EQ(fj_ctrl_step(h, &in, sizeof in, &out, sizeof out), FJ_OK);
  std::vector<std::thread> threads;
  std::vector<int> bad(4, 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([t, &bad]() {
      fj_ctrl_input tin;
      std::memset(&tin, 0, sizeof tin);
      fj_ctrl_output tout;
      for (int i = 0; i < 200; ++i) {
        const fj_config c = defaults();
        fj_ctrl* h = nullptr;
        if (fj_ctrl_create(&c, sizeof c, &h, nullptr, 0) != FJ_OK) ++bad[static_cast<size_t>(t)];
        if (fj_ctrl_step(h, &tin, sizeof tin, &tout, sizeof tout) != FJ_OK) ++bad[static_cast<size_t>(t)];
        if (fj_ctrl_destroy(h) != FJ_OK) ++bad[static_cast<size_t>(t)];
        if (fj_ctrl_destroy(h) != FJ_ERR_BAD_HANDLE) ++bad[static_cast<size_t>(t)];
      }
    });
  }
  for (std::thread& th : threads) th.join();
  for (int b : bad) EXPECT_EQ(b, 0);
  for (fj_ctrl* h : live) ASSERT_EQ(fj_ctrl_destroy(h), FJ_OK);
  for (fj_ctrl* h : live) ASSERT_EQ(fj_ctrl_destroy(h), FJ_ERR_BAD_HANDLE);
}

TEST(Handles, PlacedControllersKeepTheirMagicWordCheck) {
  alignas(FJ_CTRL_STORAGE_ALIGN) static unsigned char mem[FJ_CTRL_STORAGE_BYTES];
  const fj_config c = defaults();
  fj_ctrl* h = nullptr;
  char err[256] = {0};
  ASSERT_EQ(fj_ctrl_init(mem, sizeof mem, &c, sizeof c, &h, err, sizeof err), FJ_OK) << err;
  EXPECT_EQ(static_cast<void*>(h), static_cast<void*>(mem));  // a placed controller is its memory
  EXPECT_EQ(fj_ctrl_destroy(h), FJ_OK);
  EXPECT_EQ(fj_ctrl_destroy(h), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_ctrl_reset(h), FJ_ERR_BAD_HANDLE);
}
