#include "details/hapi_protocol.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <map>

#include "fgmcal/shortest_double.h"

namespace fgmcal::details {

std::string status_json(const HapiStatus& s, const std::string& detail) {
  // Errors lead with "HAPI error <code>", the text clients and the verifier look for (section 4.2).
  std::string m = s.code >= 1400 ? "HAPI error " + std::to_string(s.code) + ": " + s.message : std::string(s.message);
  if (!detail.empty()) m += ": " + detail;
  return std::string("{\"code\": ") + std::to_string(s.code) + ", \"message\": \"" + m + "\"}";
}

std::string json_str(std::string_view s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else {
      o += c;
    }
  }
  return o + "\"";
}

std::string iso(double unix_s) {
  char b[HapiTimeFormatter::kLength];
  HapiTimeFormatter f;
  f.format(std::llround(unix_s * 1e6), b);
  return std::string(b, sizeof b);
}

std::string duration(double s) {
  char b[64];
  auto r = std::to_chars(b, b + sizeof b, s);
  return "PT" + std::string(b, r.ptr) + "S";
}

const char* probe_title(const std::string& probe) {
  static const std::map<std::string, const char*> kNames = {{"tha", "THEMIS-A (P5)"},
                                                            {"thb", "THEMIS-B (P1)"},
                                                            {"thc", "THEMIS-C (P2)"},
                                                            {"thd", "THEMIS-D (P3)"},
                                                            {"the", "THEMIS-E (P4)"}};
  auto it = kNames.find(probe);
  return it == kNames.end() ? "THEMIS" : it->second;
}

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

void cors(httplib::Response& res) {
  // Section 5.1.
  res.set_header("Access-Control-Allow-Origin", "*");
  res.set_header("Access-Control-Allow-Methods", "GET");
  res.set_header("Access-Control-Allow-Headers", "Content-Type");
}

void send_status(httplib::Response& res, const HapiStatus& s, const std::string& detail) {
  // Section 4.2: a JSON header with only the status, even when the request
  // was for CSV or binary; the HTTP code matches the HAPI code.
  res.status = s.http;
  // Section 4.2: the HAPI code and message in the HTTP status message too
  // (constants only: a detail could carry anything into the status line).
  res.reason = std::string(s.http == 200   ? "OK"
                           : s.http == 404 ? "Not Found"
                           : s.http == 500 ? "Internal Server Error"
                                           : "Bad Request") +
               " - HAPI " + std::to_string(s.code) + " " + s.message;
  res.set_content(
      std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(s, detail) + "\n}\n",
      "application/json");
}

void put_json_double(std::string& o, double v) {
  if (std::isnan(v) || std::isinf(v)) {
    o += "null";
    return;
  }
  char b[kMaxDoubleChars];
  o.append(b, write_double(b, v));
}

char* put_csv_double(char* p, double v) {
  if (std::isnan(v)) {
    std::memcpy(p, "NaN", 3);  // section 3.6.9: fill "NaN" appears as NaN in CSV
    return p + 3;
  }
  return write_double(p, v);  // std::to_chars' text ("inf", "-inf" included)
}

void put_int(std::string& o, int64_t v) {
  char b[24];
  auto r = std::to_chars(b, b + sizeof b, v);
  o.append(b, r.ptr);
}

double load_double(const unsigned char* p, uint32_t i) {
  double v;
  std::memcpy(&v, p + size_t{i} * sizeof(double), sizeof v);
  return v;
}

size_t binary_record_bytes(const DataRequest& rq) {
  return HapiTimeFormatter::kLength + (rq.want[kB] ? 3 * sizeof(double) : 0) + (rq.want[kFlags] ? 4 : 0) +
         (rq.want[kCalVersion] ? 4 : 0);
}

}  // namespace fgmcal::details
