// The sun direction, GEI -> GSE and GSE -> GSM of cotrans_lib.pro
// (csundir_vect, the gei2gse matrix, cdipdir, tgsegsm_vect), in double
// precision, and DSL -> GSE of dsl2gse.pro.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "fgmcal/coordinates.h"
#include "fgmcal/iso_time.h"

namespace fgmcal {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// time_struct.pro: the day number, then hour, minute and second by floor,
// the fraction of the second rounded to 1e-9 s; Gregorian year and day of year.
struct UtTime {
  int year, doy, hour, minute;
  double second;
};
UtTime decompose(double t) {
  const double dn = std::floor(t / 86400.0);
  const double sod = t - dn * 86400.0;
  UtTime u{};
  u.hour = static_cast<int>(std::floor(sod / 3600.0));
  u.minute = static_cast<int>(std::floor((sod - 3600.0 * u.hour) / 60.0));
  const double sec = sod - 3600.0 * u.hour - 60.0 * u.minute;
  const double whole = std::floor(sec);
  u.second = whole + std::round((sec - whole) * 1e9) / 1e9;
  const long long day = static_cast<long long>(dn);
  const long long y = civil_from_days(day).year;
  u.year = static_cast<int>(y);
  u.doy = static_cast<int>(day - days_from_civil(y, 1, 1) + 1);
  return u;
}

// IGRF-14 g10, g11, h11 (nT) at the epochs 1965..2025 and the secular
// variation after 2025 (cotrans_lib.pro cdipdir).
constexpr double kIgrf[13][3] = {
    {-30334, -2119, 5776},          {-30220, -2068, 5737},          {-30100, -2013, 5675},
    {-29992, -1956, 5604},          {-29873, -1905, 5500},          {-29775, -1848, 5406},
    {-29692, -1784, 5306},          {-29619.4, -1728.2, 5186.1},    {-29554.63, -1669.05, 5077.99},
    {-29496.57, -1586.42, 4944.26}, {-29441.46, -1501.77, 4795.99}, {-29403.41, -1451.37, 4653.35},
    {-29350.00, -1410.30, 4545.50}};
constexpr double kIgrfSv[3] = {12.60, 10.00, -21.50};

}  // namespace

Vec3 dipole_direction_geo(int year, int doy) {
  const int y = std::clamp(year, 1965, 2030);
  const double frac = static_cast<double>(y) + static_cast<double>(doy - 1) / 365.25;
  double g[3];
  if (y < 2025) {
    const int e = (y - 1965) / 5;
    const double f2 = (frac - (1965.0 + 5.0 * e)) / 5.0;
    for (int i = 0; i < 3; ++i) g[i] = kIgrf[e][i] * (1.0 - f2) + kIgrf[e + 1][i] * f2;
  } else {
    const double dt = frac - 2025.0;
    for (int i = 0; i < 3; ++i) g[i] = kIgrf[12][i] + kIgrfSv[i] * dt;
  }
  const double g10 = -g[0], g11 = g[1], h11 = g[2];
  const double sq = g11 * g11 + h11 * h11, sqq = std::sqrt(sq), sqr = std::sqrt(g10 * g10 + sq);
  return {-(sqq / sqr) * (g11 / sqq), -(sqq / sqr) * (h11 / sqq), g10 / sqr};
}

GeoFrame geo_frame(double t) {
  return geo_frame(t, t);
}

GeoFrame geo_frame(double t, double dipole_day) {
  // Beyond the year 5000 (and for a non-finite t) there is no calendar to
  // decompose: NaN, which makes every GSE/GSM value NaN.
  if (!(std::fabs(t) < 1e11)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    GeoFrame f;
    f.gei_to_gse = {Vec3{nan, nan, nan}, Vec3{nan, nan, nan}, Vec3{nan, nan, nan}};
    f.gsm_cos = f.gsm_sin = f.gst_deg = nan;
    return f;
  }
  const UtTime u = decompose(t);
  const double fday = (u.hour * 3600.0 + u.minute * 60.0 + u.second) / 86400.0;
  const double jj = 365.0 * (u.year - 1900) + static_cast<double>((u.year - 1901) / 4) + u.doy;
  const double dj = (jj - 0.5) + fday;
  const double gst = std::fmod(279.690983 + 0.9856473354 * dj + 360.0 * fday + 180.0, 360.0);
  const double vl = std::fmod(279.696678 + 0.9856473354 * dj, 360.0);
  const double tc = dj / 36525.0;
  const double g = std::fmod(358.475845 + 0.985600267 * dj, 360.0) * kDeg;
  const double slong = vl + (1.91946 - 0.004789 * tc) * std::sin(g) + 0.020094 * std::sin(2.0 * g);
  const double obliq = (23.45229 - 0.0130125 * tc) * kDeg;
  const double pre = 0.005686 - 0.025e-4 * tc;
  const double slp = (slong - pre) * kDeg;
  const double sind = std::sin(obliq) * std::sin(slp);
  const double cosd = std::sqrt(1.0 - sind * sind);
  const double sdec = std::atan(sind / cosd);
  const double sra =
      std::numbers::pi - std::atan2((std::cos(obliq) / std::sin(obliq)) * (sind / cosd), -std::cos(slp) / cosd);
  GeoFrame f;
  const Vec3 gs{std::cos(sra) * std::cos(sdec), std::sin(sra) * std::cos(sdec), std::sin(sdec)};
  const Vec3 ge{0.0, -std::sin(obliq), std::cos(obliq)};
  f.gei_to_gse = {gs, cross(ge, gs), ge};
  f.gst_deg = gst;
  const UtTime ud = dipole_day == t ? u : decompose(dipole_day);
  const Vec3 d = dipole_direction_geo(ud.year, ud.doy);
  const double cg = std::cos(gst * kDeg), sg = std::sin(gst * kDeg);
  const Vec3 gm{d[0] * cg - d[1] * sg, d[0] * sg + d[1] * cg, d[2]};
  const Vec3 gmgs = cross(gm, gs);
  const double r = std::sqrt(dot(gmgs, gmgs));
  f.gsm_cos = dot(ge, gm) / r;
  f.gsm_sin = dot(ge, gmgs) / r;
  return f;
}

Vec3 dsl_to_gse(const GeoFrame& g, double ra_deg, double dec_deg, const Vec3& b) {
  const double spla = (90.0 - dec_deg) * kDeg, splo = ra_deg * kDeg;
  const Vec3 zgei{std::sin(spla) * std::cos(splo), std::sin(spla) * std::sin(splo), std::cos(spla)};
  const auto& m = g.gei_to_gse;
  const Vec3 z{dot(m[0], zgei), dot(m[1], zgei), dot(m[2], zgei)};  // not renormalised, as dsl2gse
  Vec3 y = cross(z, Vec3{1.0, 0.0, 0.0});
  const double ny = std::sqrt(dot(y, y));
  for (double& v : y) v /= ny;
  const Vec3 x = cross(y, z);
  return {b[0] * x[0] + b[1] * y[0] + b[2] * z[0], b[0] * x[1] + b[1] * y[1] + b[2] * z[1],
          b[0] * x[2] + b[1] * y[2] + b[2] * z[2]};
}

GeoTransform geo_transform(const Attitude& att, double t) {
  return geo_transform(att, t, t);
}

GeoTransform geo_transform(const Attitude& att, double t, double dipole_day) {
  const GeoFrame g = geo_frame(t, dipole_day);
  const auto [ra, dec] = att.at(t);
  GeoTransform x;
  for (size_t k = 0; k < 3; ++k) {
    Vec3 unit{};
    unit[k] = 1.0;
    x.axes[k] = dsl_to_gse(g, ra, dec, unit);
  }
  x.gsm_cos = g.gsm_cos;
  x.gsm_sin = g.gsm_sin;
  return x;
}

}  // namespace fgmcal
