#include "fgmcal/l2_tree.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "fgmcal/iso_time.h"
#include "fgmcal/l2_day.h"
#include "fgmcal/thread_pool.h"

extern char** environ;

namespace fgmcal {
namespace {

namespace fs = std::filesystem;

// YYYYMMDD of a day (days since 1970-01-01, UTC).
std::string yyyymmdd(int64_t day) {
  const CivilDate d = civil_from_days(day);
  char s[48];  // room for any year gcc can imagine; a real one gives 8 characters
  std::snprintf(s, sizeof s, "%04lld%02u%02u", d.year, d.month % 100u, d.day % 100u);
  return s;
}

bool is_file(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// The newest version present of `stem` + suffix: `_v09` .. `_v01`, then (for
// state files) no version at all.
std::string newest(const std::string& dir, const std::string& stem, bool unversioned_too) {
  for (int v = 9; v >= 1; --v) {
    const std::string p = dir + "/" + stem + "_v0" + std::to_string(v) + ".cdf";
    if (is_file(p)) return p;
  }
  if (unversioned_too && is_file(dir + "/" + stem + ".cdf")) return dir + "/" + stem + ".cdf";
  return {};
}

std::string state_of(const std::string& tree, const std::string& probe, int64_t day) {
  const std::string d = yyyymmdd(day);
  return newest(tree + "/" + probe + "/l1/state/" + d.substr(0, 4), probe + "_l1_state_" + d, true);
}

struct timespec mtime_of(const std::string& p) {
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return {0, 0};
  return st.st_mtim;
}

bool newer(const struct timespec& a, const struct timespec& b) {
  return a.tv_sec > b.tv_sec || (a.tv_sec == b.tv_sec && a.tv_nsec > b.tv_nsec);
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

// The reason a day failed: the last line its process wrote on stderr.
std::string last_line(const std::string& path) {
  std::ifstream f(path);
  std::string line, last;
  while (std::getline(f, line))
    if (!line.empty()) last = line;
  const std::string prefix = "fgmcal: error: ";
  if (last.compare(0, prefix.size(), prefix) == 0) last = last.substr(prefix.size());
  return last.empty() ? "no message" : last;
}

std::string iso_day(const std::string& d) {
  return d.substr(0, 4) + "-" + d.substr(4, 2) + "-" + d.substr(6, 2);
}

// The days being written: their processes and where their stderr goes.
struct Child {
  L2DayPlan plan;
  std::string log;
};

}  // namespace

L2DayPlan plan_l2_day(const std::string& tree, const std::string& out_tree, const std::string& probe, int64_t day) {
  L2DayPlan p;
  p.probe = probe;
  p.day = yyyymmdd(day);
  p.l1 = newest(tree + "/" + probe + "/l1/fgm/" + p.day.substr(0, 4), probe + "_l1_fgm_" + p.day, false);
  for (int64_t d = day - 1; d <= day + 1; ++d) {
    const std::string s = state_of(tree, probe, d);
    if (s.empty()) continue;
    p.state.push_back(s);
    if (d == day) p.day_state = s;
  }
  p.cal = tree + "/" + probe + "/l1/fgm/0000/" + probe + "_fgmcal.txt";
  const std::string sc = tree + "/" + probe + "/l1/fgm/0000/spin_cal";
  std::error_code ec;
  if (fs::is_directory(sc, ec)) p.spin_cal = sc;
  p.out = l2_day_path(out_tree, probe, p.day);
  return p;
}

bool l2_day_up_to_date(const L2DayPlan& p) {
  const struct timespec out = mtime_of(p.out);
  if (out.tv_sec == 0 && out.tv_nsec == 0) return false;
  std::vector<std::string> inputs = p.state;
  inputs.push_back(p.l1);
  inputs.push_back(p.cal);
  if (!p.spin_cal.empty()) {
    inputs.push_back(p.spin_cal);
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(p.spin_cal, ec)) inputs.push_back(e.path().string());
  }
  for (const std::string& in : inputs)
    if (!newer(out, mtime_of(in))) return false;
  return true;
}

namespace {

// glibc (2.35 and later) madvises its heap and mmap'd chunks for transparent huge
// pages with this tunable, which it reads only at exec. A day's process touches
// about 300 MB once; in 4 KiB pages that is 75,000 faults and a third of its time
// in the kernel (measured: docs/PERFORMANCE.md, issue 36 step 6). Kept off when
// the caller set glibc.malloc.hugetlb itself.
constexpr const char* kTunables = "GLIBC_TUNABLES=";
constexpr const char* kHugePages = "glibc.malloc.hugetlb=1";

std::string with_huge_pages(const char* tunables) {
  if (!tunables || !*tunables) return std::string(kTunables) + kHugePages;
  if (std::strstr(tunables, "glibc.malloc.hugetlb=")) return std::string(kTunables) + tunables;
  return std::string(kTunables) + tunables + ":" + kHugePages;
}

// The day processes' environment: this one's, with each its share of the CPUs
// (ThreadPool::width_for) unless FGMCAL_THREADS is set: -j processes of the
// full width would each split work the others need; and huge pages (above).
std::vector<std::string> child_environment(unsigned jobs) {
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, "FGMCAL_THREADS=", 15) != 0 && std::strncmp(*e, kTunables, 15) != 0)
      env.emplace_back(*e);
  env.push_back(with_huge_pages(std::getenv("GLIBC_TUNABLES")));
  const char* threads = std::getenv("FGMCAL_THREADS");
  env.push_back(std::string("FGMCAL_THREADS=") +
                (threads && *threads
                     ? threads
                     : std::to_string(std::clamp(ThreadPool::available_cpus() / std::max(1u, jobs), 1u, 4u))));
  return env;
}

// Starts one day's process, its stderr into `log` (a mkstemp template, filled in).
Result<pid_t> spawn_day(std::vector<std::string>& args, std::vector<char*>& env, char* log) {
  const int fd = ::mkstemp(log);
  if (fd < 0) return Status::io_error(std::string("/tmp: cannot create a log file: ") + std::strerror(errno));
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, fd, 2);
  std::vector<char*> argv;
  for (std::string& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), env.data());
  posix_spawn_file_actions_destroy(&fa);
  ::close(fd);
  if (rc != 0) {
    std::remove(log);
    return Status::io_error(args[0] + ": cannot start: " + std::strerror(rc));
  }
  return pid;
}

}  // namespace

Result<L2TreeStats> run_l2_tree(const L2TreeArgs& a) {
  std::error_code ec;
  if (!fs::is_directory(a.tree, ec)) return Status::not_found(a.tree + ": not a directory (the L1 tree)");
  if (a.to < a.from) return Status::invalid_argument("--to is before --from");
  L2TreeStats st;
  std::map<pid_t, Child> running;
  std::set<std::string> said_no_tables;
  const uint64_t total = static_cast<uint64_t>(a.to - a.from + 1) * a.probes.size();
  uint64_t done = 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto last = t0;
  const auto progress = [&](bool force) {
    if (!a.progress) return;
    const auto now = std::chrono::steady_clock::now();
    if (!force && now - last < std::chrono::milliseconds(250)) return;
    last = now;
    const double secs = std::chrono::duration<double>(now - t0).count();
    const double rate = secs > 0 ? static_cast<double>(done) / secs : 0.0;
    std::fprintf(stderr, "\rfgmcal l2: %llu/%llu days, %.2f days/s, %.0f s left   ",
                 static_cast<unsigned long long>(done), static_cast<unsigned long long>(total), rate,
                 rate > 0 ? static_cast<double>(total - done) / rate : 0.0);
  };
  const auto reap = [&](bool block) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, block ? 0 : WNOHANG);
    if (pid <= 0) return false;
    auto it = running.find(pid);
    if (it == running.end()) return true;
    const Child& c = it->second;
    ++done;
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
      ++st.written;
    } else {
      ++st.failed;
      std::fprintf(stderr, "%sfgmcal l2: %s %s failed (%s): %s\n", a.progress ? "\r" : "", c.plan.probe.c_str(),
                   iso_day(c.plan.day).c_str(), c.plan.l1.c_str(), last_line(c.log).c_str());
    }
    std::remove(c.log.c_str());
    running.erase(it);
    progress(false);
    return true;
  };
  std::vector<std::string> env_text = child_environment(a.jobs);
  std::vector<char*> child_env;
  for (std::string& e : env_text) child_env.push_back(e.data());
  child_env.push_back(nullptr);
  for (const std::string& probe : a.probes) {
    for (int64_t day = a.from; day <= a.to; ++day) {
      L2DayPlan p = plan_l2_day(a.tree, a.out_tree, probe, day);
      if (p.l1.empty()) {
        ++st.no_l1, ++done;
        continue;
      }
      if (!a.force && l2_day_up_to_date(p)) {
        ++st.up_to_date, ++done;
        continue;
      }
      if (p.state.empty()) {  // no phase for any of its samples: nothing the mission would write
        ++st.failed, ++done;
        std::fprintf(stderr,
                     "%sfgmcal l2: %s %s failed (%s): no state file (th?_l1_state_YYYYMMDD.cdf) for the day "
                     "or its neighbours under %s/%s/l1/state\n",
                     a.progress ? "\r" : "", probe.c_str(), iso_day(p.day).c_str(), p.l1.c_str(), a.tree.c_str(),
                     probe.c_str());
        continue;
      }
      if (a.tables_from_tree && p.spin_cal.empty() && said_no_tables.insert(probe).second)
        std::fprintf(stderr,
                     "fgmcal l2: %s: no spin-harmonic tables in %s/%s/l1/fgm/0000/spin_cal: spin harmonics off\n",
                     probe.c_str(), a.tree.c_str(), probe.c_str());
      while (running.size() >= std::max(1u, a.jobs)) reap(true);
      std::vector<std::string> args = a.day_command;
      args.insert(args.end(), {"--cal", p.cal, "--in", p.l1, "--out-tree", a.out_tree});
      args.insert(args.end(), {"--state", join(p.state)});
      if (a.tables_from_tree && !p.spin_cal.empty()) args.insert(args.end(), {"--spin-harmonics", p.spin_cal});
      char log[] = "/tmp/fgmcal-l2-XXXXXX";
      auto pid = spawn_day(args, child_env, log);
      if (!pid.is_ok()) return pid.status();
      const pid_t pid_value = pid.value();
      running.emplace(pid_value, Child{std::move(p), log});
      while (reap(false)) {
      }
      progress(false);
    }
  }
  while (!running.empty()) reap(true);
  progress(true);
  if (a.progress) std::fputc('\n', stderr);
  return st;
}

}  // namespace fgmcal
