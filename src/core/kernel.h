// The apply kernel: out = A * counts - o over structure-of-arrays batches.
//
// apply_affine is compiled for AVX-512, AVX2 and baseline x86-64 and picked at
// load time (GCC target_clones); apply_affine_scalar is the plain loop kept as
// the test oracle. The project builds with -ffp-contract=off, so every clone
// performs the same IEEE operations in the same order as the scalar loop and
// the results are bit-identical (no FMA contraction).
// Thread-safety: pure functions; no allocation.
// Core-private: the calibrator is its only user outside tests and benches.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "fgmcal/cal_math.h"
#include "fgmcal/sample_views.h"

namespace fgmcal {

// REQUIRES: out.size() >= in.size(); in and out do not overlap.
void apply_affine(const Affine3& f, const CountsView& in, const SslView& out);
void apply_affine_scalar(const Affine3& f, const CountsView& in, const SslView& out);

// The same body as apply_affine compiled for one named instruction set, so
// tests can run every clone against the oracle on one machine (the loader
// would only ever pick the best). Returns false iff this build or this CPU
// cannot run `isa` (nothing is written then).
enum class KernelIsa : uint8_t { kBaseline, kAvx2, kAvx512 };
bool apply_affine_isa(KernelIsa isa, const Affine3& f, const CountsView& in, const SslView& out);

// Writes quiet NaN to the first n elements of every component.
void fill_nan(const SslView& out, size_t n);

}  // namespace fgmcal
