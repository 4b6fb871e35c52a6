#include <set>

#include "details/hapi_impl.h"

namespace fgmcal {

// Checks that only `allowed` request parameters appear, each at most once
// (section 3.1: unknown ones are an error, never ignored).
bool HapiServer::Impl::only(const httplib::Request& req, std::initializer_list<const char*> allowed,
                            httplib::Response& res) {
  std::set<std::string> seen;
  for (const auto& [k, v] : req.params) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || k == a;
    if (!ok) {
      send_status(res, kUnknownParam);
      return false;
    }
    if (!seen.insert(k).second) {
      send_status(res, kUserError, "a request parameter is given twice");
      return false;
    }
  }
  return true;
}

std::optional<std::string> HapiServer::Impl::param(const httplib::Request& req, const char* a, const char* b) {
  if (req.has_param(a)) return req.get_param_value(a);
  if (b && req.has_param(b)) return req.get_param_value(b);
  return std::nullopt;
}

// Section 3.6.1 "subsetting parameters": Time always; the rest in the
// dataset's order, no duplicates; empty means all.
bool HapiServer::Impl::parse_parameters(const std::optional<std::string>& list, bool want[kNumParams],
                                        httplib::Response& res) {
  if (!list || list->empty()) return true;
  for (int i = 0; i < kNumParams; ++i) want[i] = i == kTime;
  int last = -1;
  size_t pos = 0;
  while (pos <= list->size()) {
    const size_t comma = std::min(list->find(',', pos), list->size());
    const std::string name = list->substr(pos, comma - pos);
    int idx = -1;
    for (int i = 0; i < kNumParams; ++i)
      if (name == kParamNames[i]) idx = i;
    if (idx < 0) {
      send_status(res, kUnknownParameter);
      return false;
    }
    if (idx <= last) {
      send_status(res, kOrder);
      return false;
    }
    want[idx] = true;
    last = idx;
    pos = comma + 1;
  }
  return true;
}

}  // namespace fgmcal
