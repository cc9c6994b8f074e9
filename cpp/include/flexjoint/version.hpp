// flexjoint: library version.
#pragma once

namespace flexjoint {

inline constexpr const char* kVersion = "0.1.0";

}  // namespace flexjoint
