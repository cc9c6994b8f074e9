// Bit-identity of a refactor (bench/before_after_bits.sh): this program, compiled once with the headers
// of revision REV and once with the working tree's, prints one hash per run; the two outputs must be
// equal. Runs: every controller kind on the shipped hardware scenario (cpp/tests/hardware_config.hpp)
// at theta_hat(0) = 0.7, 1.0, 1.3 x the nominal, without and with friction and torque lag, 12 s in the
// closed loop, hashing u, q1 and the flags of every sample and the whole controller state
// (get_state, set_state of it and of a corrupted copy) every 997 samples; then the measurement
// guard: 6 s of readings with NaN, jumps, a frozen run, a long gap and a non-finite reference.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <cmath>
#include "flexjoint/closed_loop.hpp"
#include "hardware_config.hpp"
using namespace flexjoint;
static std::uint64_t mix(std::uint64_t h, double v) {
  std::uint64_t b; std::memcpy(&b, &v, 8); h ^= b + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2); return h;
}
int main() {
  const ControllerKind kinds[] = {ControllerKind::adsc, ControllerKind::aof, ControllerKind::lqg, ControllerKind::dsc,
                                  ControllerKind::backstepping, ControllerKind::dob};
  for (double scale : {0.7, 1.0, 1.3})
  for (int fr = 0; fr < 2; ++fr)
  for (ControllerKind k : kinds) {
    SimConfig cfg = flexjoint_test::hardware_config(scale);
    cfg.controller.kind = k;
    if (fr) { cfg.plant.motor_coulomb_friction = 0.2; cfg.plant.motor_viscous_friction = 0.1; cfg.plant.torque_lag = 1e-3; }

    ClosedLoop loop; Diagnostic d;
    Status s = loop.configure(cfg, &d);
    if (s != Status::ok) { std::printf("kind %d scale %g fr %d: configure %d %s\n", static_cast<int>(k), scale, fr, static_cast<int>(s), d.message); continue; }
    std::uint64_t h = 1469598103934665603ull; int n = 0, bad = 0;
    Sample smp; double st[400];
    while (true) {
      Status r = loop.step(&smp);
      if (r != Status::ok) { ++bad; if (bad > 100000) break; }
      h = mix(h, smp.u); h = mix(h, smp.x(0)); h = mix(h, static_cast<double>(smp.flags));
      if (++n % 997 == 0) {
        const Controller& c = loop.controller();
        c.get_state(st);
        for (int i = 0; i < c.state_size(); ++i) h = mix(h, st[i]);
        Controller c2 = c; Diagnostic d2;
        Status ss = c2.set_state(st, c.state_size(), &d2);
        h = mix(h, static_cast<double>(ss));
        st[1] = 0.5; h = mix(h, static_cast<double>(c2.set_state(st, c.state_size(), &d2)));
      }
      if (n >= 12000) break;
    }
    std::printf("kind %d scale %g fr %d: n %d bad %d hash %016llx\n", static_cast<int>(k), scale, fr, n, bad, static_cast<unsigned long long>(h));
    // the measurement guard: NaN, jumps, frozen runs, a long gap, a non-finite reference
    Controller c = loop.controller();
    c.reset();
    std::uint64_t g = 1;
    for (int i = 0; i < 6000; ++i) {
      ControllerInput in;
      const double t = 1e-3 * i;
      in.y = 0.3 * std::sin(t);
      if (i % 50 == 7) in.y = std::nan("");
      if (i % 300 == 11) in.y += 0.5;
      if (i >= 2000 && i < 2400) in.y = 0.123;
      if (i >= 3000 && i < 3200) in.y = std::nan("");
      in.y_motor = in.y;
      in.x = Vec4(in.y, 0.3 * std::cos(t), in.y, 0.3 * std::cos(t));
      in.yd[0] = 0.3 * std::sin(t + 0.01); in.yd[1] = 0.3 * std::cos(t); in.yd[2] = -in.yd[0];
      if (i == 4500) in.yd[1] = std::nan("");
      ControllerOutput o;
      Status st2 = c.step(in, &o);
      g = mix(g, o.u); g = mix(g, static_cast<double>(o.flags)); g = mix(g, static_cast<double>(st2)); g = mix(g, static_cast<double>(c.rejections()));
    }
    std::printf("   guard hash %016llx\n", static_cast<unsigned long long>(g));
  }
}
