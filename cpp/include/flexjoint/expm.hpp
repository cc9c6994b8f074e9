// flexjoint: a heap-free matrix exponential for fixed-size matrices.
//
// Scaling and squaring with a diagonal Pade approximant, the algorithm of
// N. J. Higham, "The scaling and squaring method for the matrix exponential
// revisited", SIAM J. Matrix Anal. Appl. 26(4), 2005 (Algorithm 2.3), with the
// degrees and 1-norm thresholds theta_m of its Table 2.3 (double) and the
// single-precision ones of the same analysis (as Eigen's MatrixExponential
// uses them):
//   double: m = 3, 5, 7, 9 for ||A||_1 below theta_3..theta_9, else
//           A / 2^s with ||A / 2^s||_1 <= theta_13 = 5.37 and m = 13;
//   float:  m = 3, 5 below theta_3, theta_5, else scaling with theta_7 = 3.93
//           and m = 7.
// r_m(A) = (V - U)^-1 (U + V), U the odd and V the even part of the Pade
// numerator, solved by LU with partial pivoting; then s squarings.
// Everything lives in fixed-size Eigen matrices on the stack: no heap use
// (Eigen's unsupported MatrixExponential allocates), so it may run in
// configure of a controller placed in caller memory.
#pragma once

#include <cmath>
#include "flexjoint/eigen.hpp"

namespace flexjoint {

namespace detail {

template <typename Scalar>
struct ExpmCoefficients;

template <>
struct ExpmCoefficients<double> {
  static constexpr double theta3 = 1.495585217958292e-002;
  static constexpr double theta5 = 2.539398330063230e-001;
  static constexpr double theta7 = 9.504178996162932e-001;
  static constexpr double theta9 = 2.097847961257068e+000;
  static constexpr double theta_scaled = 5.371920351148152;  // theta13
};

template <>
struct ExpmCoefficients<float> {
  static constexpr float theta3 = 4.258730016922831e-001f;
  static constexpr float theta5 = 1.880152677804762e+000f;
  static constexpr float theta_scaled = 3.925724783138660f;  // theta7
};

template <typename Mat>
void pade3(const Mat& a, Mat& u, Mat& v) noexcept {
  using S = typename Mat::Scalar;
  const S b[] = {S(120.0), S(60.0), S(12.0), S(1.0)};
  const Mat id = Mat::Identity();
  const Mat a2 = a * a;
  const Mat tmp = b[3] * a2 + b[1] * id;
  u.noalias() = a * tmp;
  v = b[2] * a2 + b[0] * id;
}

template <typename Mat>
void pade5(const Mat& a, Mat& u, Mat& v) noexcept {
  using S = typename Mat::Scalar;
  const S b[] = {S(30240.0), S(15120.0), S(3360.0), S(420.0), S(30.0), S(1.0)};
  const Mat id = Mat::Identity();
  const Mat a2 = a * a;
  const Mat a4 = a2 * a2;
  const Mat tmp = b[5] * a4 + b[3] * a2 + b[1] * id;
  u.noalias() = a * tmp;
  v = b[4] * a4 + b[2] * a2 + b[0] * id;
}

template <typename Mat>
void pade7(const Mat& a, Mat& u, Mat& v) noexcept {
  using S = typename Mat::Scalar;
  const S b[] = {S(17297280.0), S(8648640.0), S(1995840.0), S(277200.0), S(25200.0), S(1512.0), S(56.0), S(1.0)};
  const Mat id = Mat::Identity();
  const Mat a2 = a * a;
  const Mat a4 = a2 * a2;
  const Mat a6 = a4 * a2;
  const Mat tmp = b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * id;
  u.noalias() = a * tmp;
  v = b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * id;
}

template <typename Mat>
void pade9(const Mat& a, Mat& u, Mat& v) noexcept {
  using S = typename Mat::Scalar;
  const S b[] = {S(17643225600.0), S(8821612800.0), S(2075673600.0), S(302702400.0), S(30270240.0),
                 S(2162160.0),     S(110880.0),     S(3960.0),       S(90.0),        S(1.0)};
  const Mat id = Mat::Identity();
  const Mat a2 = a * a;
  const Mat a4 = a2 * a2;
  const Mat a6 = a4 * a2;
  const Mat a8 = a6 * a2;
  const Mat tmp = b[9] * a8 + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * id;
  u.noalias() = a * tmp;
  v = b[8] * a8 + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * id;
}

template <typename Mat>
void pade13(const Mat& a, Mat& u, Mat& v) noexcept {
  using S = typename Mat::Scalar;
  const S b[] = {S(64764752532480000.0), S(32382376266240000.0), S(7771770303897600.0), S(1187353796428800.0),
                 S(129060195264000.0),   S(10559470521600.0),    S(670442572800.0),     S(33522128640.0),
                 S(1323241920.0),        S(40840800.0),          S(960960.0),           S(16380.0),
                 S(182.0),               S(1.0)};
  const Mat id = Mat::Identity();
  const Mat a2 = a * a;
  const Mat a4 = a2 * a2;
  const Mat a6 = a4 * a2;
  Mat w = b[13] * a6 + b[11] * a4 + b[9] * a2;
  Mat tmp;
  tmp.noalias() = a6 * w;
  tmp += b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * id;
  u.noalias() = a * tmp;
  w = b[12] * a6 + b[10] * a4 + b[8] * a2;
  v.noalias() = a6 * w;
  v += b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * id;
}

// U, V of the Pade approximant for `arg` and the number of squarings.
template <typename Mat>
void expm_uv(const Mat& arg, Mat& u, Mat& v, int& squarings, double) noexcept {
  using C = ExpmCoefficients<double>;
  const double l1 = arg.cwiseAbs().colwise().sum().maxCoeff();
  squarings = 0;
  if (l1 < C::theta3) {
    pade3(arg, u, v);
  } else if (l1 < C::theta5) {
    pade5(arg, u, v);
  } else if (l1 < C::theta7) {
    pade7(arg, u, v);
  } else if (l1 < C::theta9) {
    pade9(arg, u, v);
  } else {
    (void)std::frexp(l1 / C::theta_scaled, &squarings);
    if (squarings < 0) squarings = 0;
    const Mat a = arg.unaryExpr([s = squarings](double x) { return std::ldexp(x, -s); });
    pade13(a, u, v);
  }
}

template <typename Mat>
void expm_uv(const Mat& arg, Mat& u, Mat& v, int& squarings, float) noexcept {
  using C = ExpmCoefficients<float>;
  const float l1 = arg.cwiseAbs().colwise().sum().maxCoeff();
  squarings = 0;
  if (l1 < C::theta3) {
    pade3(arg, u, v);
  } else if (l1 < C::theta5) {
    pade5(arg, u, v);
  } else {
    (void)std::frexp(l1 / C::theta_scaled, &squarings);
    if (squarings < 0) squarings = 0;
    const Mat a = arg.unaryExpr([s = squarings](float x) { return std::ldexp(x, -s); });
    pade7(a, u, v);
  }
}

}  // namespace detail

/// e^A for a fixed-size square matrix (Scalar double or float). No heap use,
/// noexcept; a non-finite A gives a non-finite result (the caller checks).
template <typename Scalar, int N>
Eigen::Matrix<Scalar, N, N> expm(const Eigen::Matrix<Scalar, N, N>& a) noexcept {
  static_assert(N > 0, "expm needs a fixed-size square matrix");
  using Mat = Eigen::Matrix<Scalar, N, N>;
  Mat u, v;
  int squarings = 0;
  detail::expm_uv(a, u, v, squarings, Scalar{});
  const Mat numer = u + v;
  const Mat denom = v - u;
#if defined(EIGEN_NO_MALLOC)
  // Builds that forbid the heap (the firmware: firmware/cortex-m, flexjoint::firmware): the
  // substitutions by hand. Eigen's solve with a matrix right-hand side goes through its blocked
  // triangular_solve_matrix when it is not inlined (the aof's 15 x 15 on arm-none-eabi -O3), and that
  // references malloc and free for its workspace (never called for these sizes, but linked).
  const Eigen::PartialPivLU<Mat> lu(denom);
  Mat result = lu.permutationP() * numer;
  const Mat& f = lu.matrixLU();
  for (int j = 0; j < N; ++j) {
    for (int i = 1; i < N; ++i) {  // L y = P numer, L unit lower triangular
      Scalar acc = result(i, j);
      for (int k = 0; k < i; ++k) acc -= f(i, k) * result(k, j);
      result(i, j) = acc;
    }
    for (int i = N - 1; i >= 0; --i) {  // U x = y
      Scalar acc = result(i, j);
      for (int k = i + 1; k < N; ++k) acc -= f(i, k) * result(k, j);
      result(i, j) = acc / f(i, i);
    }
  }
#else
  Mat result = denom.partialPivLu().solve(numer);
#endif
  for (int i = 0; i < squarings; ++i) {
    const Mat sq = result * result;
    result = sq;
  }
  return result;
}

}  // namespace flexjoint
