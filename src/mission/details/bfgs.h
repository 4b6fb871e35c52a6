// The minimiser of the mission's chunk fits: Numerical Recipes' BFGS
// (dfpmin with the backtracking line search lnsrch, 2nd ed., sections 9.7
// and 10.7) with IDL's DFPMIN /DOUBLE defaults, over five parameters.
// Generic over the objective, which provides
//   double value(const Vec& p) const;  Vec gradient(const Vec& p) const;
// A header so that the objective's calls inline as they did before the
// split (the fits are the cost of the whole spin-tone removal).
// Thread-safety: pure functions.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace fgmcal::details {

// IDL's DFPMIN /DOUBLE defaults: EPS the machine precision, TOLX = 4 EPS,
// ITMAX 200, STEPMAX 100; lnsrch's ALF = 1e-4 (Numerical Recipes in C, 2nd
// ed., section 9.7 and 10.7). TOLX is the one keyword IDL exposes for the
// convergence on X, used by both routines.
constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kTolX = 4.0 * kEps;
constexpr int kItMax = 200;
constexpr double kStepMax = 100.0;
constexpr double kAlf = 1.0e-4;
// The mission passes gtol as the single-precision literal 1.0E-8.
constexpr double kGtol = static_cast<double>(1.0e-8f);

constexpr size_t kN = 5;
using Vec = std::array<double, kN>;

enum class SearchResult { kOk, kUphill };

// Backtracking line search along `dir` from xold (lnsrch). On a step below
// the X tolerance it returns xold with *f the value of the last trial point,
// as the routine does.
template <typename Objective>
SearchResult line_search(const Objective& obj, const Vec& xold, double fold, const Vec& g, Vec& dir, Vec* x, double* f,
                         double stpmax) {
  double sum = 0.0;
  for (double d : dir) sum += d * d;
  sum = std::sqrt(sum);
  if (sum > stpmax)
    for (double& d : dir) d *= stpmax / sum;
  double slope = 0.0;
  for (size_t i = 0; i < kN; ++i) slope += g[i] * dir[i];
  if (slope >= 0.0) return SearchResult::kUphill;
  double test = 0.0;
  for (size_t i = 0; i < kN; ++i) test = std::max(test, std::fabs(dir[i]) / std::max(std::fabs(xold[i]), 1.0));
  const double alamin = kTolX / test;
  double alam = 1.0, alam2 = 0.0, f2 = 0.0;
  while (true) {
    for (size_t i = 0; i < kN; ++i) (*x)[i] = xold[i] + alam * dir[i];
    *f = obj.value(*x);
    if (alam < alamin) {
      *x = xold;
      return SearchResult::kOk;
    }
    if (*f <= fold + kAlf * alam * slope) return SearchResult::kOk;
    double tmplam;
    if (alam == 1.0) {
      tmplam = -slope / (2.0 * (*f - fold - slope));
    } else {
      const double rhs1 = *f - fold - alam * slope;
      const double rhs2 = f2 - fold - alam2 * slope;
      const double a = (rhs1 / (alam * alam) - rhs2 / (alam2 * alam2)) / (alam - alam2);
      const double b = (-alam2 * rhs1 / (alam * alam) + alam * rhs2 / (alam2 * alam2)) / (alam - alam2);
      if (a == 0.0) {
        tmplam = -slope / (2.0 * b);
      } else {
        const double disc = b * b - 3.0 * a * slope;
        if (disc < 0.0)
          tmplam = 0.5 * alam;
        else if (b <= 0.0)
          tmplam = (-b + std::sqrt(disc)) / (3.0 * a);
        else
          tmplam = -slope / (b + std::sqrt(disc));
      }
      if (tmplam > 0.5 * alam) tmplam = 0.5 * alam;
    }
    alam2 = alam;
    f2 = *f;
    alam = std::max(tmplam, 0.1 * alam);
  }
}

// BFGS (dfpmin). Returns false where IDL's routine raises an error.
template <typename Objective>
bool bfgs(const Objective& obj, Vec* pp, double* fret, int* iters) {
  Vec& p = *pp;
  double fp = obj.value(p);
  Vec g = obj.gradient(p);
  double h[kN][kN] = {};
  Vec xi{};
  double sum = 0.0;
  for (size_t i = 0; i < kN; ++i) {
    h[i][i] = 1.0;
    xi[i] = -g[i];
    sum += p[i] * p[i];
  }
  const double stpmax = kStepMax * std::max(std::sqrt(sum), static_cast<double>(kN));
  for (int its = 1; its <= kItMax; ++its) {
    *iters = its;
    Vec pnew{};
    if (line_search(obj, p, fp, g, xi, &pnew, fret, stpmax) != SearchResult::kOk) return false;
    fp = *fret;
    double test = 0.0;
    for (size_t i = 0; i < kN; ++i) {
      xi[i] = pnew[i] - p[i];
      p[i] = pnew[i];
    }
    for (size_t i = 0; i < kN; ++i) test = std::max(test, std::fabs(xi[i]) / std::max(std::fabs(p[i]), 1.0));
    if (test < kTolX) return true;
    Vec dg = g;
    g = obj.gradient(p);
    test = 0.0;
    const double den = std::max(*fret, 1.0);
    for (size_t i = 0; i < kN; ++i) test = std::max(test, std::fabs(g[i]) * std::max(std::fabs(p[i]), 1.0) / den);
    if (test < kGtol) return true;
    for (size_t i = 0; i < kN; ++i) dg[i] = g[i] - dg[i];
    Vec hdg{};
    for (size_t i = 0; i < kN; ++i)
      for (size_t j = 0; j < kN; ++j) hdg[i] += h[i][j] * dg[j];
    double fac = 0, fae = 0, sumdg = 0, sumxi = 0;
    for (size_t i = 0; i < kN; ++i) {
      fac += dg[i] * xi[i];
      fae += dg[i] * hdg[i];
      sumdg += dg[i] * dg[i];
      sumxi += xi[i] * xi[i];
    }
    // The update is skipped when it would not keep the matrix positive definite.
    if (fac > std::sqrt(kEps * sumdg * sumxi)) {
      fac = 1.0 / fac;
      const double fad = 1.0 / fae;
      for (size_t i = 0; i < kN; ++i) dg[i] = fac * xi[i] - fad * hdg[i];
      for (size_t i = 0; i < kN; ++i)
        for (size_t j = i; j < kN; ++j) {
          h[i][j] += fac * xi[i] * xi[j] - fad * hdg[i] * hdg[j] + fae * dg[i] * dg[j];
          h[j][i] = h[i][j];
        }
    }
    for (size_t i = 0; i < kN; ++i) {
      xi[i] = 0.0;
      for (size_t j = 0; j < kN; ++j) xi[i] -= h[i][j] * g[j];
    }
  }
  return false;  // "too many iterations": the mission's handler skips the chunk
}

}  // namespace fgmcal::details
