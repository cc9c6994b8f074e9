// flexjoint: the bits of the flags a sample and a controller step carry (u clamped, theta_hat
// projected, reading rejected, ...). One list, flags.def, gives these constants, the C API's
// FJ_FLAG_* and the Python names; every class's kFlag* constant is one of them.
#pragma once

#include <cstdint>

#include "flexjoint/flags.def"

namespace flexjoint {
namespace flag {

#define FJ_X(C, name, bit, doc) inline constexpr std::int32_t name = bit;
FJ_FLAG_LIST(FJ_X)
#undef FJ_X

}  // namespace flag
}  // namespace flexjoint
