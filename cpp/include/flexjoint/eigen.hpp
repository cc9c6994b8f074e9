// flexjoint: the core's one include of Eigen (Core, LU), and how Eigen finds its stack buffers.
//
// Eigen's temporary buffers (ei_declare_aligned_stack_constructed_variable: the blocked triangular
// solve in lqg's discrete Riccati solution, among others) live on the stack through EIGEN_ALLOCA, and
// on the heap (aligned_malloc) where Eigen finds no alloca. newlib's <cstdlib> declares alloca under
// -std=gnu++17 but not under -std=c++17, so a strict-dialect bare-metal image linked malloc and _sbrk
// (never called; scripts/ci/fw_link_check.sh fails on the symbols; measured 2026-12-21: the lqg
// images under -std=c++17). GCC and Clang have the builtin that glibc's alloca expands to, so it is
// named here: the same code as before on the host, no heap reference on the MCU for any dialect.
// A translation unit that includes Eigen before any flexjoint header decides this itself (define
// EIGEN_ALLOCA=__builtin_alloca for it). Eigen drops EIGEN_ALLOCA for Clang in Thumb mode (an LLVM
// bug it works around); the firmware builds here use GCC.
#ifndef FLEXJOINT_EIGEN_HPP
#define FLEXJOINT_EIGEN_HPP

#if !defined(EIGEN_ALLOCA) && (defined(__GNUC__) || defined(__clang__))
#define EIGEN_ALLOCA __builtin_alloca
#endif

#include <Eigen/Core>
#include <Eigen/LU>

#endif  // FLEXJOINT_EIGEN_HPP
