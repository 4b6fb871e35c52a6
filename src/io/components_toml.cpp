#include "fgmcal/components_toml.h"

#include <toml++/toml.h>

#include <cmath>

#include "fgmcal/cal_file.h"
#include "fgmcal/iso_time.h"

namespace fgmcal {
namespace {

struct Ctx {
  const toml::table* root;
  std::string name;
  std::string err;
};

bool is_missing(const toml::node* n) {
  if (!n) return true;
  if (const auto* s = n->as_string()) return s->get().rfind("missing", 0) == 0;
  return false;
}

std::string missing_msg(Ctx& c, const std::string& key) {
  const toml::node* n = c.root->at_path(key).node();
  std::string why;
  if (n && n->is_string()) why = " (" + n->as_string()->get() + ")";
  return c.name + ": " + key + " is missing" + why + "; supply it with --set " + key + "=VALUE or an overlay";
}

bool get_number(Ctx& c, const std::string& key, double* out) {
  const toml::node* n = c.root->at_path(key).node();
  if (is_missing(n)) {
    c.err = missing_msg(c, key);
    return false;
  }
  if (auto v = n->value<double>()) {
    if (!std::isfinite(*v)) {
      c.err = c.name + ": " + key + " is not finite";
      return false;
    }
    *out = *v;
    return true;
  }
  c.err = c.name + ": " + key + " must be a number";
  return false;
}

bool number_array(Ctx& c, const std::string& key, const toml::array* a, double* out, size_t n) {
  if (!a || a->size() != n) {
    c.err = c.name + ": " + key + " must be an array of " + std::to_string(n) + " numbers";
    return false;
  }
  for (size_t i = 0; i < n; ++i) {
    auto v = (*a)[i].value<double>();
    if (!v || !std::isfinite(*v)) {
      c.err = c.name + ": " + key + "[" + std::to_string(i) + "] is not a finite number";
      return false;
    }
    out[i] = *v;
  }
  return true;
}

bool get_vector(Ctx& c, const std::string& key, Eigen::Vector3d* out) {
  const toml::node* n = c.root->at_path(key).node();
  if (is_missing(n)) {
    c.err = missing_msg(c, key);
    return false;
  }
  double v[3];
  if (!number_array(c, key, n->as_array(), v, 3)) return false;
  *out = Eigen::Vector3d(v[0], v[1], v[2]);
  return true;
}

bool get_matrix(Ctx& c, const std::string& key, Eigen::Matrix3d* out) {
  const toml::node* n = c.root->at_path(key).node();
  if (is_missing(n)) {
    c.err = missing_msg(c, key);
    return false;
  }
  const toml::array* rows = n->as_array();
  if (!rows || rows->size() != 3) {
    c.err = c.name + ": " + key + " must be 3 rows of 3 numbers";
    return false;
  }
  for (size_t r = 0; r < 3; ++r) {
    double v[3];
    if (!number_array(c, key + "[" + std::to_string(r) + "]", (*rows)[r].as_array(), v, 3)) return false;
    for (int k = 0; k < 3; ++k) (*out)(static_cast<int>(r), k) = v[k];
  }
  return true;
}

void merge(toml::table& dst, const toml::table& src) {
  for (const auto& [k, v] : src) {
    if (v.is_table() && dst.contains(k) && dst[k].is_table()) {
      merge(*dst[k].as_table(), *v.as_table());
    } else {
      dst.insert_or_assign(k, v);
    }
  }
}

Status apply_set(toml::table& root, const std::string& set) {
  const size_t eq = set.find('=');
  if (eq == std::string::npos || eq == 0) return Status::invalid_argument("--set '" + set + "': expected KEY=VALUE");
  const std::string key = set.substr(0, eq);
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + set.substr(eq + 1));
  } catch (const toml::parse_error& e) {
    return Status::invalid_argument("--set '" + set + "': value is not a TOML value (" + std::string(e.description()) +
                                    ")");
  }
  toml::table* t = &root;
  size_t start = 0;
  while (true) {
    const size_t dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) return Status::invalid_argument("--set '" + set + "': empty key part");
    if (dot == std::string::npos) {
      t->insert_or_assign(part, *parsed.get("v"));
      return Status::ok();
    }
    if (!t->contains(part) || !(*t)[part].is_table()) t->insert_or_assign(part, toml::table{});
    t = (*t)[part].as_table();
    start = dot + 1;
  }
}

Result<toml::table> parse_file(const std::string& path) {
  try {
    return toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    return Status::parse_error(path + ":" + std::to_string(b.line) + ":" + std::to_string(b.column) + ": " +
                               std::string(e.description()));
  }
}

}  // namespace

Result<LoadedComponents> load_components(const ComponentSources& src) {
  auto base = parse_file(src.path);
  if (!base.is_ok()) return base.status();
  toml::table root = std::move(base.value());
  LoadedComponents out;
  for (const std::string& ov : src.overlays) {
    auto t = parse_file(ov);
    if (!t.is_ok()) return t.status();
    merge(root, t.value());
    out.provenance.push_back("overlay " + ov);
  }
  for (const std::string& s : src.sets) {
    Status st = apply_set(root, s);
    if (!st.is_ok()) return st;
    out.provenance.push_back("set " + s);
  }
  Ctx c{&root, src.path, {}};
  CalComponents& k = out.components;
  const char* boom = src.boom == Boom::kDeployed ? "deployed" : "stowed";
  out.probe = root["probe"].value_or(std::string("?"));
  bool ok = get_number(c, "ofgm.x", &k.ofgm[0]) && get_number(c, "ofgm.y", &k.ofgm[1]) &&
            get_number(c, "ofgm.z", &k.ofgm[2]) && get_number(c, "ort.a_xy", &k.alpha[0]) &&
            get_number(c, "ort.a_xz", &k.alpha[1]) && get_number(c, "ort.a_yz", &k.alpha[2]) &&
            get_number(c, "unit.beta_xy_deg", &k.beta_deg[0]) && get_number(c, "unit.beta_xz_deg", &k.beta_deg[1]) &&
            get_number(c, "unit.beta_yz_deg", &k.beta_deg[2]) &&
            get_number(c, "unit.z_rotation_deg", &k.unit_z_rotation_deg) &&
            get_matrix(c, std::string("mprobe.") + boom, &k.mprobe) && get_matrix(c, "spin.matrix", &k.mspin) &&
            get_matrix(c, "scale.matrix", &k.mscale) && get_vector(c, std::string("sc_offset.") + boom, &k.osc) &&
            get_number(c, std::string("sun.phi_") + boom + "_deg", &k.phi_sun_deg) &&
            get_matrix(c, "phase.matrix", &k.mphase) && get_number(c, "spin_period", &k.spin_period);
  if (!ok) return Status::invalid_argument(c.err);
  if (!(k.spin_period > 0.0)) return Status::invalid_argument(src.path + ": spin_period must be > 0");
  if (const toml::array* order = root.at_path("unit.order").as_array()) {
    if (order->size() != 3) return Status::invalid_argument(src.path + ": unit.order must list xy, xz, yz once each");
    bool seen[3] = {false, false, false};
    for (size_t i = 0; i < 3; ++i) {
      const std::string s = (*order)[i].value_or(std::string());
      int idx = s == "xy" ? 0 : s == "xz" ? 1 : s == "yz" ? 2 : -1;
      if (idx < 0 || seen[idx])
        return Status::invalid_argument(src.path + ": unit.order must list xy, xz, yz once each");
      seen[idx] = true;
      k.beta_order[i] = static_cast<BetaAxis>(idx);
    }
  }
  if (src.has_time) {
    k.time = src.time;
  } else {
    const std::string ts = root["time"].value_or(std::string());
    const auto t = parse_iso_time(ts);
    if (!t) return Status::invalid_argument(src.path + ": time '" + ts + "' is not an ISO time (or pass --time)");
    k.time = *t;
  }
  return out;
}

Result<std::string> built_cal_record_text(const ComponentSources& src, const std::string& generated_by) {
  auto loaded = load_components(src);
  if (!loaded.is_ok()) return loaded.status();
  const CalRecord rec = build_record(loaded.value().components);
  std::string text = "# " + loaded.value().probe + " cal record built by " + generated_by + " from " + src.path +
                     " (boom " + (src.boom == Boom::kStowed ? "stowed" : "deployed") + ")\n";
  for (const std::string& p : loaded.value().provenance) text += "#   " + p + "\n";
  text += format_cal_record(rec) + "\n";
  auto back = CalFile::parse(text, "<built record>");
  if (!back.is_ok()) return Status::parse_error("built record does not parse back: " + back.status().message());
  return text;
}

}  // namespace fgmcal
