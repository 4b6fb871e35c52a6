#include "fgmcal/spin_model_table.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "fgmcal/iso_time.h"
#include "fgmcal/line_fields.h"
#include "fgmcal/shortest_double.h"
#include "fgmcal/state_cdf.h"

namespace fgmcal {

Result<double> parse_time_arg(std::string_view text, const std::string& where) {
  const std::string_view s = details::trim_blanks(text);
  double v = 0.0;
  if (details::parse_double(s, &v)) {
    if (!std::isfinite(v)) return Status::invalid_argument(where + ": time '" + std::string(s) + "' is not finite");
    return v;
  }
  if (auto t = parse_iso_time(s)) return *t;
  return Status::invalid_argument(where + ": '" + std::string(s) +
                                  "' is neither unix seconds nor an ISO-8601 UTC time");
}

Result<std::vector<double>> read_times_csv(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Status::io_error(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  std::vector<double> out;
  size_t col = 0;
  bool header = true;
  Status st = details::for_each_line(text, [&](std::string_view line, size_t n) -> Status {
    const std::string where = path + ":" + std::to_string(n);
    if (details::trim_blanks(line).empty()) return Status::ok();
    size_t k = 0, from = 0;
    std::string_view field;
    bool found = false;
    // Comma-separated fields; the header names the column.
    for (size_t i = 0; i <= line.size(); ++i) {
      if (i < line.size() && line[i] != ',') continue;
      const std::string_view f_i = details::trim_blanks(line.substr(from, i - from));
      if (header && f_i == "time") {
        col = k;
        found = true;
      }
      if (!header && k == col) {
        field = f_i;
        found = true;
      }
      ++k;
      from = i + 1;
    }
    if (header) {
      header = false;
      return found ? Status::ok() : Status::parse_error(where + ": header lacks the column 'time'");
    }
    if (!found) return Status::parse_error(where + ": no field " + std::to_string(col + 1) + " (time)");
    auto t = parse_time_arg(field, where);
    if (!t.is_ok()) return Status::parse_error(t.status().message());
    out.push_back(t.value());
    return Status::ok();
  });
  if (!st.is_ok()) return st;
  if (header) return Status::parse_error(path + ": empty (no header with the column 'time')");
  return out;
}

Status write_spin_model_table(const SpinModel& model, const std::vector<double>& times, std::FILE* out) {
  std::string text = std::string(kSpinModelHeader) + "\n";
  for (double t : times) {
    const SpinModelAt a = model.at(t);
    for (double v : {t, a.phase, a.spin_period, a.last_pulse, a.spin_count}) text += format_double(v) + ",";
    text += std::to_string(a.segflags) + "," + format_double(a.eclipse_delta_phi) + "\n";
    if (text.size() > (1u << 16)) {
      if (std::fwrite(text.data(), 1, text.size(), out) != text.size())
        return Status::io_error(std::string("stdout: write failed: ") + std::strerror(errno));
      text.clear();
    }
  }
  if (std::fwrite(text.data(), 1, text.size(), out) != text.size() || std::fflush(out) != 0)
    return Status::io_error(std::string("stdout: write failed: ") + std::strerror(errno));
  return Status::ok();
}

std::vector<std::string> split_list_values(const std::vector<std::string>& values) {
  std::vector<std::string> out;
  for (const std::string& v : values) {
    size_t from = 0;
    for (size_t i = 0; i <= v.size(); ++i) {
      if (i < v.size() && v[i] != ',') continue;
      if (i > from) out.push_back(v.substr(from, i - from));
      from = i + 1;
    }
  }
  return out;
}

Status print_spin_model(const SpinModelRequest& r, std::FILE* out, std::FILE* err) {
  std::vector<double> times;
  for (const std::string& s : r.at) {
    auto t = parse_time_arg(s, "--at");
    if (!t.is_ok()) return t.status();
    times.push_back(t.value());
  }
  auto model = load_spin_model(split_list_values(r.state), r.opts);
  if (!model.is_ok()) return Status::parse_error(model.status().message());
  if (!r.times_csv.empty()) {
    auto t = read_times_csv(r.times_csv);
    if (!t.is_ok()) return Status::parse_error(t.status().message());
    times.insert(times.end(), t.value().begin(), t.value().end());
  }
  size_t far = 0;
  for (double t : times) far += model.value().far_outside(t) ? 1 : 0;
  if (far)
    std::fprintf(err,
                 "fgmcal spin-model: %zu of %zu times more than 1 h outside the model (%s .. %s): extrapolated as "
                 "SPEDAS does\n",
                 far, times.size(), format_iso_time(model.value().start_time()).c_str(),
                 format_iso_time(model.value().end_time()).c_str());
  return write_spin_model_table(model.value(), times, out);
}

}  // namespace fgmcal
