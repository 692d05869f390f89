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
  json::Value v;
  try {
    v = json::parse(text);
  } catch (const json::JsonError& e) {
    return std::string("tags: ") + e.what();
  }
  if (!v.is_object()) return "tags: not a JSON object";
  const json::Value* schema = v.find("schema");
  if (!schema || !schema->is_number() || schema->number != 1) return "tags: schema must be 1";
  TagConfig cfg;
  if (const json::Value* f = v.find("family"); f) {
    if (!f->is_string()) return "tags: family must be a string";
    cfg.family = f->string;
  }
  const json::Value* tags = v.find("tags");
  if (!tags || !tags->is_array() || tags->array.empty()) return "tags: 'tags' must be a non-empty list";
  std::set<int> seen;
  for (size_t i = 0; i < tags->array.size(); ++i) {
    const json::Value& t = tags->array[i];
    std::string where = "tags[" + std::to_string(i) + "]";
    if (!t.is_object()) return where + ": not an object";
    TagSpec s;
    const json::Value* id = t.find("id");
    if (!id || !id->is_number() || !id->integral || id->number < 0) return where + ".id must be an integer >= 0";
    s.id = static_cast<int>(id->number);
    if (!seen.insert(s.id).second) return where + ": duplicate id " + std::to_string(s.id);
    if (const json::Value* o = t.find("object"); o && o->is_string()) s.object = o->string;
    else return where + ".object must be a string";
    auto num = [&](const char* k, double& dst, bool required) -> std::string {
      const json::Value* f = t.find(k);
      if (!f) return required ? where + "." + k + " missing" : "";
      if (!f->is_number() || !std::isfinite(f->number)) return where + "." + k + " must be a number";
      dst = f->number;
      return "";
    };
    for (auto r : {num("size_m", s.size_m, true), num("height_m", s.height_m, false), num("yaw_rad", s.yaw_rad, false)})
      if (!r.empty()) return r;
    if (!(s.size_m > 0) || s.size_m > 2.0) return where + ".size_m must be in (0, 2]";
    if (const json::Value* off = t.find("offset_xy_m"); off) {
      if (!off->is_array() || off->array.size() != 2 || !off->array[0].is_number() || !off->array[1].is_number())
        return where + ".offset_xy_m must be [x, y]";
      s.offset_x = off->array[0].number;
      s.offset_y = off->array[1].number;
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
