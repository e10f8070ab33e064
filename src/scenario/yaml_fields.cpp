#include "yaml_fields.hpp"

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <set>

namespace dln::scenario::detail {

void fail(const std::string& file, const std::string& field, const std::string& reason) {
  throw ScenarioError(file, field, reason);
}

std::string formatDouble(double v) {
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

namespace {

bool isQuoted(const YAML::Node& node) { return node.Tag() == "!"; }

std::string clip(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (out.size() >= 40) {
      out += "...";
      break;
    }
    out += (c == '\n' || c == '\r' || c == '\t') ? ' ' : c;
  }
  return out;
}

bool allDigits(const std::string& s, size_t from) {
  if (from >= s.size()) return false;
  for (size_t i = from; i < s.size(); ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
  }
  return true;
}

const YAML::Node& scalarOrFail(const YAML::Node& node, const std::string& file,
                               const std::string& field, const char* what) {
  if (!node.IsScalar() || isQuoted(node)) {
    fail(file, field, std::string("expected ") + what + ", got " + describe(node));
  }
  return node;
}

}  // namespace

std::string describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Undefined:
      return "nothing";
    case YAML::NodeType::Null:
      return "null";
    case YAML::NodeType::Sequence:
      return "a list of " + std::to_string(node.size()) + " element" + (node.size() == 1 ? "" : "s");
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Scalar:
      return (isQuoted(node) ? "the string '" : "'") + clip(node.Scalar()) + "'";
  }
  return "something else";
}

YAML::Node parseYaml(const std::string& text, const std::string& file) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    fail(file, "yaml",
         "syntax error at line " + std::to_string(e.mark.line + 1) + ", column " +
             std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
}

double readDouble(const YAML::Node& node, const std::string& file, const std::string& field) {
  const std::string& s = scalarOrFail(node, file, field, "a number").Scalar();
  std::string lower;
  for (char c : s) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == ".nan" || lower == ".inf" || lower == "+.inf" || lower == "-.inf") {
    fail(file, field, "must be a finite number, got '" + s + "'");
  }
  const bool hex = lower.find('x') != std::string::npos;
  errno = 0;
  char* end = nullptr;
  const double v = s.empty() || hex ? 0.0 : std::strtod(s.c_str(), &end);
  if (s.empty() || hex || end != s.c_str() + s.size()) {
    fail(file, field, "expected a number, got " + describe(node));
  }
  if (!std::isfinite(v)) fail(file, field, "must be a finite number, got '" + s + "'");
  return v;
}

int64_t readInt(const YAML::Node& node, const std::string& file, const std::string& field) {
  const std::string& s = scalarOrFail(node, file, field, "an integer").Scalar();
  const size_t digits_from = (!s.empty() && (s[0] == '-' || s[0] == '+')) ? 1 : 0;
  if (!allDigits(s, digits_from)) fail(file, field, "expected an integer, got " + describe(node));
  errno = 0;
  const long long v = std::strtoll(s.c_str(), nullptr, 10);
  if (errno == ERANGE) fail(file, field, "integer out of range: " + s);
  return static_cast<int64_t>(v);
}

uint64_t readUint(const YAML::Node& node, const std::string& file, const std::string& field) {
  const std::string& s = scalarOrFail(node, file, field, "an integer >= 0").Scalar();
  if (!s.empty() && s[0] == '-' && allDigits(s, 1)) {
    fail(file, field, "must be an integer >= 0, got " + s);
  }
  const size_t digits_from = (!s.empty() && s[0] == '+') ? 1 : 0;
  if (!allDigits(s, digits_from)) {
    fail(file, field, "expected an integer >= 0, got " + describe(node));
  }
  errno = 0;
  const unsigned long long v = std::strtoull(s.c_str() + digits_from, nullptr, 10);
  if (errno == ERANGE) fail(file, field, "integer out of range: " + s);
  return static_cast<uint64_t>(v);
}

bool readBool(const YAML::Node& node, const std::string& file, const std::string& field) {
  scalarOrFail(node, file, field, "true or false");
  bool v = false;
  if (!YAML::convert<bool>::decode(node, v)) {
    fail(file, field, "expected true or false, got " + describe(node));
  }
  return v;
}

std::string readString(const YAML::Node& node, const std::string& file, const std::string& field) {
  if (!node.IsScalar()) fail(file, field, "expected a string, got " + describe(node));
  return node.Scalar();
}

std::vector<double> readNumbers(const YAML::Node& node, const std::string& file,
                                const std::string& field, size_t count, const char* shape) {
  if (!node.IsSequence() || node.size() != count) {
    fail(file, field,
         "expected a list of " + std::to_string(count) + " numbers " + shape + ", got " +
             describe(node));
  }
  std::vector<double> out;
  out.reserve(count);
  for (size_t i = 0; i < count; ++i) {
    out.push_back(readDouble(node[i], file, field + "[" + std::to_string(i) + "]"));
  }
  return out;
}

Point2D readPoint(const YAML::Node& node, const std::string& file, const std::string& field) {
  const auto v = readNumbers(node, file, field, 2, "[x, y]");
  return Point2D{v[0], v[1]};
}

Fields::Fields(const YAML::Node& node, std::string file, std::string prefix,
               std::initializer_list<const char*> allowed, const std::string& allowed_text)
    : file_(std::move(file)), prefix_(std::move(prefix)) {
  if (!node.IsMap()) {
    fail(file_, prefix_.empty() ? "yaml" : prefix_,
         std::string("expected a mapping") + (prefix_.empty() ? " at the top level" : "") +
             ", got " + describe(node));
  }
  const std::set<std::string> ok(allowed.begin(), allowed.end());
  std::string allowed_list;
  for (const char* a : allowed) allowed_list += std::string(allowed_list.empty() ? "" : ", ") + a;
  if (!allowed_text.empty()) allowed_list = allowed_text;
  for (auto it = node.begin(); it != node.end(); ++it) {
    if (!it->first.IsScalar()) {
      fail(file_, prefix_.empty() ? "yaml" : prefix_,
           "field names must be plain strings, got " + describe(it->first));
    }
    const std::string key = it->first.Scalar();
    if (!ok.count(key)) fail(file_, name(key), "unknown field (allowed: " + allowed_list + ")");
    if (values_.count(key)) fail(file_, name(key), "duplicate field");
    values_.emplace(key, it->second);
  }
}

const YAML::Node& Fields::required(const std::string& key) const {
  auto it = values_.find(key);
  if (it == values_.end()) fail(file_, name(key), "missing required field");
  return it->second;
}

std::string Fields::name(const std::string& key) const {
  return prefix_.empty() ? key : prefix_ + "." + key;
}

void Fields::forbid(std::initializer_list<const char*> keys, const std::string& why) const {
  for (const char* k : keys) {
    if (has(k)) fail(file_, name(k), "unknown field " + why);
  }
}

}  // namespace dln::scenario::detail
