#include "fgmcal/spin_harmonic_source.h"

#include <dirent.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

#include "fgmcal/iso_time.h"
#include "fgmcal/probe.h"

namespace fgmcal {
namespace {

Result<std::string> slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::not_found(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Status::io_error(path + ": read failed");
  return ss.str();
}

bool is_dir(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

bool is_file(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

}  // namespace

Result<SpinHarmonicTable> load_spin_harmonic_table(const std::string& path) {
  auto text = slurp(path);
  if (!text.is_ok()) return text.status();
  return SpinHarmonicTable::parse(text.value(), path);
}

Result<ShadowIntervals> load_shadow_intervals(const std::string& path) {
  auto text = slurp(path);
  if (!text.is_ok()) return text.status();
  return ShadowIntervals::parse(text.value(), path);
}

std::string spin_harmonic_month_file(size_t probe, int year, int month) {
  char b[64];
  std::snprintf(b, sizeof b, "%s_%04d%02d01_%04d%02d%02d_avgdist.txt", kProbeNames[probe], year, month, year, month,
                static_cast<int>(days_in_month(year, static_cast<unsigned>(month))));
  return b;
}

std::string spin_harmonic_default_file(size_t probe) {
  return std::string(kProbeNames[probe]) + "_default_avgdist.txt";
}

SpinHarmonicSource::SpinHarmonicSource(std::string path) : path_(std::move(path)), is_dir_(is_dir(path_)) {}

Status SpinHarmonicSource::preload() {
  if (!is_dir_) return table_for(0, 0.0).status();
  for (size_t p = 0; p < kNumProbes; ++p) {
    for (const std::string& dir : {path_ + "/", path_ + "/" + kProbeNames[p] + "/l1/fgm/0000/spin_cal/"}) {
      DIR* d = ::opendir(dir.c_str());
      if (!d) continue;
      std::vector<std::string> names;
      while (const dirent* e = ::readdir(d)) {
        const std::string name = e->d_name;
        if (name.rfind(kProbeNames[p], 0) == 0 && name.size() > 12 &&
            name.compare(name.size() - 12, 12, "_avgdist.txt") == 0)
          names.push_back(name);
      }
      ::closedir(d);
      for (const std::string& name : names)
        if (auto r = load_once(dir + name); !r.is_ok()) return r.status();
    }
  }
  preloaded_ = true;
  return Status::ok();
}

Result<const SpinHarmonicTable*> SpinHarmonicSource::load_once(const std::string& file) {
  auto it = files_.find(file);
  if (it == files_.end() && preloaded_) return static_cast<const SpinHarmonicTable*>(nullptr);  // no I/O once preloaded
  if (it == files_.end()) {
    std::shared_ptr<const SpinHarmonicTable> t;
    if (is_file(file)) {
      auto r = load_spin_harmonic_table(file);
      if (!r.is_ok()) return r.status();  // a bad table is an error, not a fallback
      t = std::make_shared<const SpinHarmonicTable>(std::move(r.value()));
    }
    it = files_.emplace(file, std::move(t)).first;
  }
  return it->second.get();
}

Result<const SpinHarmonicTable*> SpinHarmonicSource::table_for(size_t probe, double t) {
  if (!is_dir_) {
    if (!single_) {
      auto r = load_spin_harmonic_table(path_);
      if (!r.is_ok()) return r.status();
      single_ = std::make_shared<const SpinHarmonicTable>(std::move(r.value()));
    }
    return single_.get();
  }
  // The month of the previous call: most samples ask for it again (a frame, a batch of rows).
  if (last_ && probe == last_probe_ && t >= last_lo_ && t < last_hi_) return answer(*last_);
  if (!(std::fabs(t) < 1e11)) {
    // Made once: a frame of such times asks per sample (a Status copy allocates nothing).
    static const Status kBeyond = Status::invalid_argument("spin harmonics: a time beyond any calendar month");
    return kBeyond;
  }
  // The UTC calendar month of t: first-of-month 00:00 <= t < the next first.
  const long long secs = static_cast<long long>(std::floor(t));
  const CivilDate date = civil_from_days(secs / 86400 - (secs % 86400 < 0 ? 1 : 0));
  const int year = static_cast<int>(date.year), month = static_cast<int>(date.month);
  const auto key = std::make_pair(probe, year * 12 + month - 1);
  auto m = months_.find(key);
  if (m == months_.end()) {
    auto found = find_month(probe, year, month);
    if (!found.is_ok()) return found.status();  // a bad table: an error, not remembered as a miss
    m = months_.emplace(key, std::move(found.value())).first;
  }
  last_probe_ = probe;
  last_lo_ = 86400.0 * static_cast<double>(days_from_civil(year, static_cast<unsigned>(month), 1));
  last_hi_ = last_lo_ + 86400.0 * days_in_month(year, static_cast<unsigned>(month));
  last_ = &m->second;
  return answer(m->second);
}

Result<SpinHarmonicSource::Month> SpinHarmonicSource::find_month(size_t probe, int year, int month) {
  const std::string deep = path_ + "/" + kProbeNames[probe] + "/l1/fgm/0000/spin_cal/";
  std::vector<std::string> looked;
  for (const std::string& name : {spin_harmonic_month_file(probe, year, month), spin_harmonic_default_file(probe)}) {
    for (const std::string& dir : {path_ + "/", deep}) {
      looked.push_back(dir + name);
      auto r = load_once(dir + name);
      if (!r.is_ok()) return r.status();
      if (r.value()) return Month{r.value(), Status::ok()};
    }
  }
  char ym[32];
  std::snprintf(ym, sizeof ym, "%04d-%02d", year, month);
  std::string msg = std::string("spin harmonics: no table for ") + kProbeNames[probe] + " in " + ym + " (looked for";
  for (const std::string& l : looked) msg += " " + l;
  return Month{nullptr, Status::not_found(msg + ")")};
}

Result<const SpinHarmonicTable*> SpinHarmonicSource::answer(const Month& m) {
  if (m.table) return m.table;
  return m.missing;
}

}  // namespace fgmcal
