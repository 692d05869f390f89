// JSON of the UNO Push messages: nlohmann::json (Debian's nlohmann-json3-dev) plus the contract's
// number policy, so that the sidecar refuses and writes what protocol.py does.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace unop::json {

// ordered: objects are written in the order their keys were set
using Json = nlohmann::ordered_json;

struct JsonError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Parse one JSON document. Throws JsonError ("invalid JSON ...") on a syntax error, on NaN/Infinity
// literals and numbers that overflow a double (protocol.decode refuses them too) and on nesting
// deeper than 64.
Json parse(const std::string& text);

// Compact JSON text. A non-finite number is written as 0.0, never NaN on the wire; invalid UTF-8 in a
// string is replaced by U+FFFD rather than thrown.
std::string dump(Json value);

// The member `key` of an object; nullptr when absent or when `value` is not an object.
const Json* find(const Json& value, std::string_view key);

}  // namespace unop::json
