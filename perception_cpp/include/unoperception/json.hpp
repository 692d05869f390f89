// A minimal JSON reader/writer: enough for the UNO Push messages (objects, arrays, numbers, strings,
// booleans, null). Parsing throws JsonError; NaN/Infinity literals are refused like the Python side.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace unop::json {

struct JsonError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Value {
  enum class Type { Null, Bool, Number, String, Array, Object };
  Type type = Type::Null;
  bool boolean = false;
  double number = 0.0;
  bool integral = false;  // the literal had no fraction/exponent
  std::string string;
  std::vector<Value> array;
  std::vector<std::pair<std::string, Value>> object;

  bool is_null() const { return type == Type::Null; }
  bool is_bool() const { return type == Type::Bool; }
  bool is_number() const { return type == Type::Number; }
  bool is_string() const { return type == Type::String; }
  bool is_array() const { return type == Type::Array; }
  bool is_object() const { return type == Type::Object; }
  // nullptr when absent or when this is not an object
  const Value* find(const std::string& key) const;
};

// Parse one JSON document (max nesting depth 64). Throws JsonError.
Value parse(const std::string& text);

// Escape and quote a string.
std::string quote(const std::string& s);
// A finite number in round-trip precision; non-finite values are written as 0 (never NaN on the wire).
std::string number(double v);

// Builds one JSON object, e.g. Obj().num("x", 1.0).str("a", "b").done()
class Obj {
 public:
  Obj& num(const std::string& key, double v);
  Obj& integer(const std::string& key, long long v);
  Obj& str(const std::string& key, const std::string& v);
  Obj& boolean(const std::string& key, bool v);
  Obj& raw(const std::string& key, const std::string& json);  // already serialised JSON
  std::string done() const { return body_ + "}"; }

 private:
  void key(const std::string& k);
  std::string body_ = "{";
  bool first_ = true;
};

}  // namespace unop::json
