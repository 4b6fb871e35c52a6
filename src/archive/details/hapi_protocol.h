// The HAPI 3.3 protocol as the server speaks it: status codes, the dataset's
// parameters, a parsed data request, and the formatting helpers every
// endpoint shares. Section numbers are those of
// hapi-3.3.0/HAPI-data-access-spec-3.3.0.md. Private to the archive.
#pragma once

#include <httplib.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>

#include "details/http_date.h"
#include "fgmcal/archive.h"
#include "fgmcal/hapi.h"

namespace fgmcal::details {

inline constexpr const char* kHapiVersion = "3.3";

// Section 4.2 (and the appendix 8.3 object): code, HTTP status, message.
struct HapiStatus {
  int code, http;
  const char* message;
};
constexpr HapiStatus kOk{1200, 200, "OK"};
constexpr HapiStatus kNoData{1201, 200, "OK - no data for time range"};
constexpr HapiStatus kUserError{1400, 400, "Bad request - user input error"};
constexpr HapiStatus kUnknownParam{1401, 400, "Bad request - unknown API parameter name"};
constexpr HapiStatus kBadStart{1402, 400, "Bad request - syntax error in start time"};
constexpr HapiStatus kBadStop{1403, 400, "Bad request - syntax error in stop time"};
constexpr HapiStatus kStartNotBeforeStop{1404, 400, "Bad request - start equal to or after stop"};
constexpr HapiStatus kOutsideDates{1405, 400, "Bad request - start < startDate and/or stop > stopDate"};
constexpr HapiStatus kUnknownDataset{1406, 404, "Bad request - unknown dataset id"};
constexpr HapiStatus kUnknownParameter{1407, 404, "Bad request - unknown dataset parameter"};
constexpr HapiStatus kTooMuch{1408, 400, "Bad request - too much time or data requested"};
constexpr HapiStatus kBadFormat{1409, 400, "Bad request - unsupported output format"};
constexpr HapiStatus kBadInclude{1410, 400, "Bad request - unsupported include value"};
constexpr HapiStatus kOrder{1411, 400, "Bad request - out-of-order or duplicate parameters"};
constexpr HapiStatus kBadResolve{1412, 400, "Bad request - unsupported resolve_references value"};
constexpr HapiStatus kBadDepth{1413, 400, "Bad request - unsupported depth value"};
constexpr HapiStatus kInternal{1500, 500, "Internal server error"};

// The dataset parameters, in the order of every info response.
enum Param { kTime = 0, kB = 1, kFlags = 2, kCalVersion = 3, kNumParams = 4 };
constexpr const char* kParamNames[kNumParams] = {"Time", "B", "flags", "cal_version"};

std::string status_json(const HapiStatus& s, const std::string& detail = {});

// Every string we put in JSON is ours (never a request's text, section 5.2),
// but escape anyway so a cal-file name with a quote cannot break a response.
std::string json_str(std::string_view s);

std::string iso(double unix_s);

// ISO 8601 duration of `s` seconds, exact for a sample period (a power of two).
std::string duration(double s);

const char* probe_title(const std::string& probe);

std::string upper(std::string s);

void cors(httplib::Response& res);

void send_status(httplib::Response& res, const HapiStatus& s, const std::string& detail = {});

// One JSON number: shortest round-trip digits; NaN (the fill) as null, since
// JSON has no NaN and a browser's JSON.parse would refuse the literal.
void put_json_double(std::string& o, double v);

// One CSV number at p: shortest round-trip digits, the fill as NaN (section 3.6.9).
// REQUIRES: kMaxDoubleChars bytes at p. Returns the end.
char* put_csv_double(char* p, double v);

void put_int(std::string& o, int64_t v);

double load_double(const unsigned char* p, uint32_t i);

enum class Format { kCsv, kBinary, kJson };

struct DataRequest {
  DatasetInfo ds;
  int64_t start_us = 0, stop_us = 0;
  bool want[kNumParams] = {true, true, true, true};
  Format format = Format::kCsv;
  bool header = false;
  // The archive as the request found it (begin_snapshot): counted and sent
  // from the same state.
  std::shared_ptr<ArchiveReader> reader;
};

// Bytes of one binary record (section 3.7.4) of the parameters `rq` wants:
// the time's characters, 3 doubles for B, an int32 each for flags and cal_version.
size_t binary_record_bytes(const DataRequest& rq);

}  // namespace fgmcal::details
