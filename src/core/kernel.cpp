#include "kernel.h"

#include <limits>

namespace fgmcal {
namespace {

// One body for every target: the compiler vectorises the loop as 8 (AVX-512)
// or 4 (AVX2) doubles a step: vcvtdq2pd, 9 mul + 6 add + 3 sub per sample.
// Coefficients are copied to locals so the compiler knows they do not alias
// the outputs and keeps them in registers.
inline void affine_body(const Affine3& f, const int32_t* __restrict b1, const int32_t* __restrict b2,
                        const int32_t* __restrict b3, size_t n, double* __restrict x, double* __restrict y,
                        double* __restrict z) {
  const double m0 = f.m[0], m1 = f.m[1], m2 = f.m[2], m3 = f.m[3], m4 = f.m[4], m5 = f.m[5], m6 = f.m[6], m7 = f.m[7],
               m8 = f.m[8], o0 = f.o[0], o1 = f.o[1], o2 = f.o[2];
  for (size_t i = 0; i < n; ++i) {
    const double c1 = static_cast<double>(b1[i]);
    const double c2 = static_cast<double>(b2[i]);
    const double c3 = static_cast<double>(b3[i]);
    x[i] = m0 * c1 + m1 * c2 + m2 * c3 - o0;
    y[i] = m3 * c1 + m4 * c2 + m5 * c3 - o1;
    z[i] = m6 * c1 + m7 * c2 + m8 * c3 - o2;
  }
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FGMCAL_NO_CLONES)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void affine_simd(const Affine3& f, const int32_t* b1, const int32_t* b2, const int32_t* b3, size_t n, double* x,
                 double* y, double* z) {
  affine_body(f, b1, b2, b3, n, x, y, z);
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FGMCAL_NO_CLONES)
#define FGMCAL_HAVE_ISA_VARIANTS 1
__attribute__((target("avx512f"))) void affine_avx512(const Affine3& f, const int32_t* b1, const int32_t* b2,
                                                      const int32_t* b3, size_t n, double* x, double* y, double* z) {
  affine_body(f, b1, b2, b3, n, x, y, z);
}
__attribute__((target("avx2"))) void affine_avx2(const Affine3& f, const int32_t* b1, const int32_t* b2,
                                                 const int32_t* b3, size_t n, double* x, double* y, double* z) {
  affine_body(f, b1, b2, b3, n, x, y, z);
}
#endif
void affine_baseline(const Affine3& f, const int32_t* b1, const int32_t* b2, const int32_t* b3, size_t n, double* x,
                     double* y, double* z) {
  affine_body(f, b1, b2, b3, n, x, y, z);
}

}  // namespace

bool apply_affine_isa(KernelIsa isa, const Affine3& f, const CountsView& in, const SslView& out) {
  const size_t n = in.size();
  switch (isa) {
    case KernelIsa::kBaseline:
      affine_baseline(f, in.b1.data(), in.b2.data(), in.b3.data(), n, out.x.data(), out.y.data(), out.z.data());
      return true;
    case KernelIsa::kAvx2:
#if FGMCAL_HAVE_ISA_VARIANTS
      if (!__builtin_cpu_supports("avx2")) return false;
      affine_avx2(f, in.b1.data(), in.b2.data(), in.b3.data(), n, out.x.data(), out.y.data(), out.z.data());
      return true;
#else
      return false;
#endif
    case KernelIsa::kAvx512:
#if FGMCAL_HAVE_ISA_VARIANTS
      if (!__builtin_cpu_supports("avx512f")) return false;
      affine_avx512(f, in.b1.data(), in.b2.data(), in.b3.data(), n, out.x.data(), out.y.data(), out.z.data());
      return true;
#else
      return false;
#endif
  }
  return false;
}

void apply_affine(const Affine3& f, const CountsView& in, const SslView& out) {
  affine_simd(f, in.b1.data(), in.b2.data(), in.b3.data(), in.size(), out.x.data(), out.y.data(), out.z.data());
}

// The oracle: same arithmetic, vectorisation disabled.
#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("no-tree-vectorize")))
#endif
void apply_affine_scalar(const Affine3& f, const CountsView& in, const SslView& out) {
  const size_t n = in.size();
  for (size_t i = 0; i < n; ++i) {
    const double c1 = static_cast<double>(in.b1[i]);
    const double c2 = static_cast<double>(in.b2[i]);
    const double c3 = static_cast<double>(in.b3[i]);
    out.x[i] = f.m[0] * c1 + f.m[1] * c2 + f.m[2] * c3 - f.o[0];
    out.y[i] = f.m[3] * c1 + f.m[4] * c2 + f.m[5] * c3 - f.o[1];
    out.z[i] = f.m[6] * c1 + f.m[7] * c2 + f.m[8] * c3 - f.o[2];
  }
}

void fill_nan(const SslView& out, size_t n) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (size_t i = 0; i < n; ++i) out.x[i] = out.y[i] = out.z[i] = nan;
}

}  // namespace fgmcal
