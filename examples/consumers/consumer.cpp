// A tiny C++ consumer of the header-only core (flexjoint::core, Eigen): the
// canonical-form map of eq. (9) and its inverse, no shared library involved.
#include <cmath>
#include <cstdio>

#include "flexjoint/flexjoint.hpp"

int main() {
    const flexjoint::PlantParams p{};
    const flexjoint::Vec4 x(0.5, 0.1, -0.2, 0.3);
    const flexjoint::Vec4 back = flexjoint::z_to_x(flexjoint::x_to_z(x, p), p);
    const double err = (back - x).cwiseAbs().maxCoeff();
    std::printf("consumer (C++ core): flexjoint %s, |T^-1 T x - x| = %.1e\n", flexjoint::kVersion, err);
    return err < 1e-12 ? 0 : 1;
}
