#include "kernel.h"  // src/core (core-private)

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

namespace fgmcal {
namespace {

Affine3 random_affine(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Affine3 f;
  for (double& m : f.m) m = u(rng) * 3e-3;
  for (double& o : f.o) o = u(rng) * 50;
  return f;
}

TEST(Kernel, SimdIsBitIdenticalToScalarAtEveryLengthAndAlignment) {
  std::mt19937 rng(42);
  std::uniform_int_distribution<int32_t> c(INT32_MIN, INT32_MAX);
  for (size_t n : {0u, 1u, 3u, 7u, 8u, 9u, 15u, 16u, 17u, 31u, 64u, 127u, 1000u, 4099u}) {
    for (size_t off : {0u, 1u, 3u}) {
      std::vector<int32_t> b1(n + off), b2(n + off), b3(n + off);
      for (size_t i = 0; i < n + off; ++i) b1[i] = c(rng), b2[i] = c(rng), b3[i] = c(rng);
      std::vector<double> x(n + off), y(n + off), z(n + off), xs(n + off), ys(n + off), zs(n + off);
      const Affine3 f = random_affine(rng);
      const CountsView in{std::span<const int32_t>(b1).subspan(off), std::span<const int32_t>(b2).subspan(off),
                          std::span<const int32_t>(b3).subspan(off)};
      apply_affine(
          f, in,
          {std::span<double>(x).subspan(off), std::span<double>(y).subspan(off), std::span<double>(z).subspan(off)});
      apply_affine_scalar(
          f, in,
          {std::span<double>(xs).subspan(off), std::span<double>(ys).subspan(off), std::span<double>(zs).subspan(off)});
      if (x.empty()) continue;  // memcmp on a null vector buffer is undefined even for size 0
      ASSERT_EQ(0, std::memcmp(x.data(), xs.data(), x.size() * sizeof(double))) << n << "/" << off;
      ASSERT_EQ(0, std::memcmp(y.data(), ys.data(), y.size() * sizeof(double))) << n << "/" << off;
      ASSERT_EQ(0, std::memcmp(z.data(), zs.data(), z.size() * sizeof(double))) << n << "/" << off;
    }
  }
}

TEST(Kernel, EveryInstructionSetVariantIsBitIdenticalToScalar) {
  // This machine has AVX-512 and AVX2 (README); a build or CPU without them
  // skips only those variants, and says so.
  std::mt19937 rng(11);
  std::uniform_int_distribution<int32_t> c(-8000000, 8000000);
  Affine3 f{};
  for (int i = 0; i < 9; ++i) f.m[i] = std::uniform_real_distribution<double>(-1.2, 1.2)(rng) * 2.98e-3;
  for (int i = 0; i < 3; ++i) f.o[i] = std::uniform_real_distribution<double>(-50, 50)(rng);
  int ran = 0;
  for (KernelIsa isa : {KernelIsa::kBaseline, KernelIsa::kAvx2, KernelIsa::kAvx512}) {
    for (size_t n : {size_t{1}, size_t{7}, size_t{8}, size_t{15}, size_t{16}, size_t{17}, size_t{1000}}) {
      std::vector<int32_t> b1(n), b2(n), b3(n);
      for (size_t i = 0; i < n; ++i) b1[i] = c(rng), b2[i] = c(rng), b3[i] = c(rng);
      std::vector<double> x(n), y(n), z(n), xs(n), ys(n), zs(n);
      if (!apply_affine_isa(isa, f, {b1, b2, b3}, {x, y, z})) {
        std::fprintf(stderr, "kernel variant %d not available here: skipped\n", static_cast<int>(isa));
        break;
      }
      ++ran;
      apply_affine_scalar(f, {b1, b2, b3}, {xs, ys, zs});
      ASSERT_EQ(std::memcmp(x.data(), xs.data(), n * 8), 0) << static_cast<int>(isa) << " n " << n;
      ASSERT_EQ(std::memcmp(y.data(), ys.data(), n * 8), 0) << static_cast<int>(isa) << " n " << n;
      ASSERT_EQ(std::memcmp(z.data(), zs.data(), n * 8), 0) << static_cast<int>(isa) << " n " << n;
    }
  }
  EXPECT_GE(ran, 7);  // the baseline at least
}

TEST(Kernel, ComputesTheAffineMap) {
  Affine3 f{};
  f.m[0] = 2;   // x = 2 b1 - 1
  f.m[4] = -1;  // y = -b2 + 0.5
  f.m[6] = 1;
  f.m[8] = 1;  // z = b1 + b3 - 3
  f.o[0] = 1;
  f.o[1] = -0.5;
  f.o[2] = 3;
  const int32_t b1[] = {1, -4}, b2[] = {10, 20}, b3[] = {100, 200};
  double x[2], y[2], z[2];
  apply_affine(f, {b1, b2, b3}, {x, y, z});
  EXPECT_EQ(x[0], 1.0);
  EXPECT_EQ(x[1], -9.0);
  EXPECT_EQ(y[0], -9.5);
  EXPECT_EQ(y[1], -19.5);
  EXPECT_EQ(z[0], 98.0);
  EXPECT_EQ(z[1], 193.0);
}

TEST(Kernel, FillNan) {
  double x[3] = {1, 2, 3}, y[3] = {1, 2, 3}, z[3] = {1, 2, 3};
  fill_nan({x, y, z}, 2);
  EXPECT_TRUE(std::isnan(x[0]) && std::isnan(y[1]) && std::isnan(z[1]));
  EXPECT_EQ(x[2], 3.0);
}

}  // namespace
}  // namespace fgmcal
