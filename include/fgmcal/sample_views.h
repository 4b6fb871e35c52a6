// Views of a batch of samples in structure-of-arrays form: the raw counts
// going into the calibration and the nT coming out. The calibrator's
// interface and the kernel's; no ownership (spans over the caller's buffers).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace fgmcal {

struct CountsView {
  std::span<const int32_t> b1, b2, b3;  // REQUIRES: equal sizes
  size_t size() const { return b1.size(); }
  CountsView subview(size_t off, size_t n) const {
    return {b1.subspan(off, n), b2.subspan(off, n), b3.subspan(off, n)};
  }
};

struct SslView {
  std::span<double> x, y, z;  // REQUIRES: equal sizes
  size_t size() const { return x.size(); }
  SslView subview(size_t off, size_t n) const { return {x.subspan(off, n), y.subspan(off, n), z.subspan(off, n)}; }
};

}  // namespace fgmcal
