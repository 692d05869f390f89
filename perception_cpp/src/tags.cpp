#include "unoperception/tags.hpp"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "unoperception/json.hpp"

namespace unop {

const TagSpec* TagConfig::find(int id) const {
  for (const auto& t : tags)
    if (t.id == id) return &t;
  return nullptr;
}

std::string parse_tag_config(const std::string& text, TagConfig& out) {
  json::Json v;
  try {
    v = json::parse(text);
  } catch (const json::JsonError& e) {
    return std::string("tags: ") + e.what();
  }
  if (!v.is_object()) return "tags: not a JSON object";
  const json::Json* schema = json::find(v, "schema");
  if (!schema || !schema->is_number() || schema->get<double>() != 1) return "tags: schema must be 1";
  TagConfig cfg;
  if (const json::Json* f = json::find(v, "family"); f) {
    if (!f->is_string()) return "tags: family must be a string";
    cfg.family = f->get<std::string>();
  }
  const json::Json* tags = json::find(v, "tags");
  if (!tags || !tags->is_array() || tags->empty()) return "tags: 'tags' must be a non-empty list";
  std::set<int> seen;
  for (size_t i = 0; i < tags->size(); ++i) {
    const json::Json& t = (*tags)[i];
    std::string where = "tags[" + std::to_string(i) + "]";
    if (!t.is_object()) return where + ": not an object";
    TagSpec s;
    const json::Json* id = json::find(t, "id");
    if (!id || !id->is_number_integer() || id->get<double>() < 0) return where + ".id must be an integer >= 0";
    s.id = static_cast<int>(id->get<double>());
    if (!seen.insert(s.id).second) return where + ": duplicate id " + std::to_string(s.id);
    if (const json::Json* o = json::find(t, "object"); o && o->is_string()) s.object = o->get<std::string>();
    else return where + ".object must be a string";
    auto num = [&](const char* k, double& dst, bool required) -> std::string {
      const json::Json* f = json::find(t, k);
      if (!f) return required ? where + "." + k + " missing" : "";
      if (!f->is_number() || !std::isfinite(f->get<double>())) return where + "." + k + " must be a number";
      dst = f->get<double>();
      return "";
    };
    for (auto r : {num("size_m", s.size_m, true), num("height_m", s.height_m, false), num("yaw_rad", s.yaw_rad, false)})
      if (!r.empty()) return r;
    if (!(s.size_m > 0) || s.size_m > 2.0) return where + ".size_m must be in (0, 2]";
    if (const json::Json* off = json::find(t, "offset_xy_m"); off) {
      if (!off->is_array() || off->size() != 2 || !(*off)[0].is_number() || !(*off)[1].is_number())
        return where + ".offset_xy_m must be [x, y]";
      s.offset_x = (*off)[0].get<double>();
      s.offset_y = (*off)[1].get<double>();
    }
    cfg.tags.push_back(s);
  }
  out = std::move(cfg);
  return "";
}

std::string load_tag_config(const std::string& path, TagConfig& out) {
  std::ifstream f(path);
  if (!f) return "cannot read tags file " + path;
  std::stringstream ss;
  ss << f.rdbuf();
  std::string r = parse_tag_config(ss.str(), out);
  return r.empty() ? r : path + ": " + r;
}

}  // namespace unop
