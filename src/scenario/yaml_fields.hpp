// Private helpers: strict, field-naming readers on top of yaml-cpp. Every failure throws
// ScenarioError(file, field, reason).
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <initializer_list>
#include <map>
#include <string>
#include <vector>

#include "dln/scenario/scenario.hpp"

namespace dln::scenario::detail {

[[noreturn]] void fail(const std::string& file, const std::string& field, const std::string& reason);

// Shortest text that parses back to exactly `v` ("0.1", "90", "1e-300").
std::string formatDouble(double v);

// "a list", "a mapping", "null", "the string '…'" — for "expected X, got Y" messages.
std::string describe(const YAML::Node& node);

// Whole file as text; failures become ScenarioError(path, "file", ...).
std::string readTextFile(const std::string& path);

// Parses YAML text; syntax errors become ScenarioError(file, "yaml", ...).
YAML::Node parseYaml(const std::string& text, const std::string& file);

double readDouble(const YAML::Node& node, const std::string& file, const std::string& field);
int64_t readInt(const YAML::Node& node, const std::string& file, const std::string& field);
uint64_t readUint(const YAML::Node& node, const std::string& file, const std::string& field);
bool readBool(const YAML::Node& node, const std::string& file, const std::string& field);
std::string readString(const YAML::Node& node, const std::string& file, const std::string& field);
// A flow or block list of exactly `count` finite numbers; `shape` (e.g. "[x, y]") goes
// into the message. Element errors name "<field>[i]".
std::vector<double> readNumbers(const YAML::Node& node, const std::string& file,
                                const std::string& field, size_t count, const char* shape);
Point2D readPoint(const YAML::Node& node, const std::string& file, const std::string& field);

// A YAML mapping whose keys are checked against an allowed set (unknown and duplicate
// keys are errors, reported in document order).
class Fields {
 public:
  // `allowed_text` replaces the list of allowed keys in the "unknown field" message.
  Fields(const YAML::Node& node, std::string file, std::string prefix,
         std::initializer_list<const char*> allowed, const std::string& allowed_text = "");
  bool has(const std::string& key) const { return values_.count(key) != 0; }
  // The value of a key that must be present.
  const YAML::Node& required(const std::string& key) const;
  // Full field name: "<prefix>.<key>" or "<key>".
  std::string name(const std::string& key) const;
  const YAML::Node& get(const std::string& key) const { return values_.at(key); }
  const std::string& file() const { return file_; }
  // Fails with "<prefix>.<key>: unknown field ..." for the first present key from `keys`.
  void forbid(std::initializer_list<const char*> keys, const std::string& why) const;

 private:
  std::string file_;
  std::string prefix_;
  std::map<std::string, YAML::Node> values_;
};

}  // namespace dln::scenario::detail
