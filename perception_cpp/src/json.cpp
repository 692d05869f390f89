#include "unoperception/json.hpp"

#include <cmath>

namespace unop::json {

namespace {

constexpr int kMaxDepth = 64;

// nlohmann's what() is "[json.exception.parse_error.101] parse error at ...": keep the part after the tag.
std::string without_tag(const char* what) {
  std::string s(what);
  auto end = s.find("] ");
  return end == std::string::npos ? s : s.substr(end + 2);
}

void make_finite(Json& v) {
  if (v.is_number_float()) {
    if (!std::isfinite(v.get<double>())) v = 0.0;
  } else if (v.is_structured()) {
    for (auto& item : v) make_finite(item);
  }
}

}  // namespace

Json parse(const std::string& text) {
  // Overflowing numbers already throw (out_of_range.406); the finiteness check is the policy stated
  // once more so that a future nlohmann that parsed them to inf would still be refused.
  auto policy = [](int depth, Json::parse_event_t event, Json& parsed) {
    if (depth > kMaxDepth) throw JsonError("invalid JSON: nesting deeper than " + std::to_string(kMaxDepth));
    if (event == Json::parse_event_t::value && parsed.is_number_float() && !std::isfinite(parsed.get<double>()))
      throw JsonError("invalid JSON: number out of range");
    return true;
  };
  try {
    return Json::parse(text, policy);
  } catch (const Json::exception& e) {  // parse_error (with line and column) or out_of_range (overflow)
    throw JsonError("invalid JSON: " + without_tag(e.what()));
  }
}

std::string dump(Json value) {
  make_finite(value);
  return value.dump(-1, ' ', false, Json::error_handler_t::replace);
}

const Json* find(const Json& value, std::string_view key) {
  if (!value.is_object()) return nullptr;
  auto it = value.find(key);
  return it == value.end() ? nullptr : &*it;
}

}  // namespace unop::json
