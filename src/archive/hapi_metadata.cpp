#include <algorithm>
#include <cmath>
#include <set>

#include "details/hapi_impl.h"
#include "quicklook_page.h"

namespace fgmcal {
namespace {

const char* coordinates_title(const std::string& c) {
  if (c == "ssl") return " (spinning sun-sensor system)";
  if (c == "dsl") return " (despun sun-sensor system)";
  if (c == "gse") return " (geocentric solar ecliptic)";
  return " (geocentric solar magnetospheric, IGRF dipole)";
}

}  // namespace

// The parameter list of an info response, for the wanted parameters.
std::string HapiServer::Impl::parameters_json(const DatasetInfo& ds, const bool want[kNumParams]) const {
  std::vector<std::string> p;
  if (want[kTime]) {
    p.push_back("{\"name\": \"Time\", \"type\": \"isotime\", \"units\": \"UTC\", \"fill\": null, \"length\": " +
                std::to_string(HapiTimeFormatter::kLength) + ", \"description\": \"time of the sample (UTC)\"}");
  }
  if (want[kB]) {
    p.push_back(
        "{\"name\": \"B\", \"type\": \"double\", \"units\": \"nT\", \"fill\": \"NaN\", \"size\": [3], "
        "\"coordinateSystemName\": " +
        json_str(upper(ds.coordinates)) +
        ", \"vectorComponents\": [\"x\", \"y\", \"z\"], \"label\": [\"Bx\", \"By\", \"Bz\"], "
        "\"description\": " +
        json_str("calibrated magnetic field in " + upper(ds.coordinates) + coordinates_title(ds.coordinates) +
                 "; NaN where not calibratable (non-standard mode, no cal record)") +
        "}");
  }
  if (want[kFlags]) {
    p.push_back(
        "{\"name\": \"flags\", \"type\": \"integer\", \"units\": null, \"fill\": null, \"description\": "
        "\"fgmcal frame flags (bit 0 non-standard mode, 1 Mfilter applied, 2 before first cal record, 3 record "
        "change in frame, 4 probe-E Bz drift, 5 DAC correction, 6 probe-E Bz unavailable, 7 spin tone removed "
        "exact, 8 spin tone removed live)\"}");
  }
  if (want[kCalVersion]) {
    p.push_back(
        "{\"name\": \"cal_version\", \"type\": \"integer\", \"units\": null, \"fill\": null, \"description\": "
        "\"version of the probe's cal file in use (increments at each reload)\"}");
  }
  std::string o = "[\n";
  for (size_t i = 0; i < p.size(); ++i) o += "  " + p[i] + (i + 1 < p.size() ? ",\n" : "\n");
  return o + "]";
}

double HapiServer::Impl::advertised_stop(const DatasetInfo& ds, double now) {
  if (now - ds.modified > kLiveWindow) return ds.stop;
  return (std::floor(ds.stop / 86400.0) + 2.0) * 86400.0;
}

// The body of an info response without the braces: usable in info, in a
// data header and inside catalog?depth=all.
std::string HapiServer::Impl::info_fields(const DatasetInfo& ds, const bool want[kNumParams]) const {
  const double sample_stop = ds.stop, sample_start = std::max(ds.start, ds.stop - 600.0);
  std::string o;
  o += "\"startDate\": " + json_str(iso(ds.start)) + ",\n";
  o += "\"stopDate\": " + json_str(iso(advertised_stop(ds, wall_now()))) + ",\n";
  o += "\"sampleStartDate\": " + json_str(iso(sample_start)) + ",\n";
  o += "\"sampleStopDate\": " + json_str(iso(sample_stop)) + ",\n";
  if (ds.rate > 0) o += "\"cadence\": " + json_str(duration(1.0 / ds.rate)) + ",\n";
  o += "\"maxRequestDuration\": " + json_str(duration(opts.max_request_s)) + ",\n";
  o +=
      "\"description\": " +
      json_str(std::string(probe_title(ds.probe)) + " FGM " + upper(ds.datatype) +
               (ds.datatype == "fgs" ? " spin fits (one vector per spin, SPEDAS spinfit) in " : " magnetic field in ") +
               upper(ds.coordinates) + ", calibrated by fgmcald (THM-SOC-113 chain, cal files th?_fgmcal.txt)") +
      ",\n";
  o += "\"x_probe\": " + json_str(ds.probe) + ",\n\"x_datatype\": " + json_str(ds.datatype) + ",\n\"x_sampleRate\": ";
  put_json_double(o, ds.rate);
  o += ",\n\"parameters\": " + parameters_json(ds, want);
  return o;
}

Result<std::vector<DatasetInfo>> HapiServer::Impl::datasets() const {
  auto r = ArchiveReader::open(opts.db_path);
  if (!r.is_ok()) return r.status();
  return r.value().datasets();
}

const DatasetInfo* HapiServer::Impl::find(const std::vector<DatasetInfo>& all, const std::string& id) const {
  for (const auto& d : all)
    if (d.name == id) return &d;
  return nullptr;
}

double HapiServer::Impl::last_modified(const std::vector<DatasetInfo>& all, double fallback) {
  double m = fallback;
  for (const auto& d : all) m = std::max(m, d.modified);
  return m;
}

void HapiServer::Impl::about(const httplib::Request& req, httplib::Response& res) {
  if (!only(req, {}, res)) return;
  auto all = datasets();
  std::string o = std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(kOk) + ",\n";
  o += "\"id\": \"fgmcal/fgm-archive\",\n\"title\": \"THEMIS FGM calibrated field (fgmcal)\",\n";
  o += "\"contact\": " + json_str(opts.contact) + ",\n";
  o += "\"description\": \"THEMIS fluxgate magnetometer data calibrated in real time by fgmcald and kept by "
       "fgm-archive: nT in SSL and DSL, one dataset per probe, data type and coordinate system\"";
  if (all.is_ok() && !all.value().empty()) {
    const DatasetInfo& d = all.value().front();
    o += ",\n\"dataTest\": {\"name\": \"newest ten seconds\", \"query\": {\"dataset\": " + json_str(d.name) +
         ", \"parameters\": \"B\", \"start\": " + json_str(iso(std::max(d.start, d.stop - 10))) +
         ", \"stop\": " + json_str(iso(d.stop)) + "}}";
  }
  o += "\n}\n";
  res.set_header("Last-Modified", http_date(static_cast<int64_t>(started)));
  res.set_content(o, "application/json");
}

void HapiServer::Impl::capabilities(const httplib::Request& req, httplib::Response& res) {
  if (!only(req, {}, res)) return;
  res.set_header("Last-Modified", http_date(static_cast<int64_t>(started)));
  res.set_content(std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(kOk) +
                      ",\n\"outputFormats\": [\"csv\", \"binary\", \"json\"],\n"
                      "\"catalogDepthOptions\": [\"dataset\", \"all\"]\n}\n",
                  "application/json");
}

void HapiServer::Impl::catalog(const httplib::Request& req, httplib::Response& res) {
  if (!only(req, {"depth", "resolve_references"}, res)) return;
  const auto depth = param(req, "depth");
  if (depth && *depth != "dataset" && *depth != "all") return send_status(res, kBadDepth);
  const auto resolve = param(req, "resolve_references");
  if (resolve && *resolve != "true" && *resolve != "false") return send_status(res, kBadResolve);
  auto all = datasets();
  if (!all.is_ok()) return send_status(res, kInternal);
  const bool want[kNumParams] = {true, true, true, true};
  std::string o =
      std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(kOk) + ",\n\"catalog\": [\n";
  const auto& v = all.value();
  for (size_t i = 0; i < v.size(); ++i) {
    o +=
        "  {\"id\": " + json_str(v[i].name) + ", \"title\": " +
        json_str(std::string(probe_title(v[i].probe)) + " FGM " + upper(v[i].datatype) + " " + upper(v[i].coordinates));
    if (depth && *depth == "all") o += ",\n   \"info\": {\n" + info_fields(v[i], want) + "}";
    o += i + 1 < v.size() ? "},\n" : "}\n";
  }
  o += "]\n}\n";
  res.set_header("Last-Modified", http_date(static_cast<int64_t>(last_modified(v, started))));
  res.set_content(o, "application/json");
}

void HapiServer::Impl::info(const httplib::Request& req, httplib::Response& res) {
  if (!only(req, {"dataset", "id", "parameters", "resolve_references"}, res)) return;
  if (req.has_param("dataset") && req.has_param("id")) return send_status(res, kUserError, "dataset and id both given");
  const auto id = param(req, "dataset", "id");
  if (!id) return send_status(res, kUserError, "dataset is required");
  const auto resolve = param(req, "resolve_references");
  if (resolve && *resolve != "true" && *resolve != "false") return send_status(res, kBadResolve);
  auto all = datasets();
  if (!all.is_ok()) return send_status(res, kInternal);
  const DatasetInfo* ds = find(all.value(), *id);
  if (!ds) return send_status(res, kUnknownDataset);
  bool want[kNumParams] = {true, true, true, true};
  if (!parse_parameters(param(req, "parameters"), want, res)) return;
  res.set_header("Last-Modified", http_date(static_cast<int64_t>(ds->modified)));
  res.set_content(std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(kOk) + ",\n" +
                      info_fields(*ds, want) + "\n}\n",
                  "application/json");
}

void HapiServer::Impl::landing(httplib::Response& res) {
  auto all = datasets();
  std::string o =
      "<!doctype html><html><head><meta charset=\"utf-8\"><title>fgm-archive HAPI server</title></head><body>"
      "<h1>THEMIS FGM calibrated field: HAPI 3.3 server</h1><p>Endpoints: <a href=\"hapi/about\">about</a>, "
      "<a href=\"hapi/capabilities\">capabilities</a>, <a href=\"hapi/catalog\">catalog</a>, info, data "
      "(HAPI 3.3 specification). Live quicklook: <a href=\"/\">/</a>.</p><ul>";
  if (all.is_ok()) {
    for (const auto& d : all.value()) {
      const std::string q =
          "dataset=" + d.name + "&start=" + iso(std::max(d.start, d.stop - 60)) + "&stop=" + iso(d.stop);
      o += "<li>" + d.name + ": <a href=\"hapi/info?dataset=" + d.name + "\">info</a>, <a href=\"hapi/data?" + q +
           "\">last minute (CSV)</a></li>";
    }
  }
  o += "</ul></body></html>\n";
  res.set_content(o, "text/html; charset=utf-8");
}

}  // namespace fgmcal
