#include "dln/params/param_table.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace dln::params {

const char* typeName(Type t) {
  switch (t) {
    case Type::Bool: return "a bool";
    case Type::Int: return "an integer";
    case Type::Double: return "a number";
    case Type::String: return "a string";
  }
  return "?";
}

namespace {

std::string formatDouble(double v) {
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

bool parseInt(const std::string& s, long long* out) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = b + s.size();
  if (*b == '+') ++b;
  auto res = std::from_chars(b, e, *out);
  return res.ec == std::errc() && res.ptr == e;
}

bool parseDouble(const std::string& s, double* out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (errno != 0 || end != s.c_str() + s.size() || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

std::string describeNode(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null: return "null";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Map: return "a mapping";
    case YAML::NodeType::Scalar: return (n.Tag() == "!" ? "the string '" : "'") + n.Scalar() + "'";
    default: return "nothing";
  }
}

size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

void ParamTable::declare(const std::string& name, Entry e) {
  if (name.empty() || !entries_.emplace(name, std::move(e)).second)
    throw ParamError("parameter table: '" + name + "' declared twice or empty");
}

ParamTable& ParamTable::add(const std::string& name, bool* target, const std::string& doc) {
  Entry e;
  e.type = Type::Bool;
  e.doc = doc;
  e.b = target;
  declare(name, std::move(e));
  return *this;
}

ParamTable& ParamTable::add(const std::string& name, int* target, const std::string& doc, int min, int max) {
  Entry e;
  e.type = Type::Int;
  e.doc = doc;
  e.i = target;
  e.min = min;
  e.max = max;
  declare(name, std::move(e));
  return *this;
}

ParamTable& ParamTable::add(const std::string& name, double* target, const std::string& doc, double min,
                            double max) {
  Entry e;
  e.type = Type::Double;
  e.doc = doc;
  e.d = target;
  e.min = min;
  e.max = max;
  declare(name, std::move(e));
  return *this;
}

ParamTable& ParamTable::add(const std::string& name, std::string* target, const std::string& doc,
                            std::vector<std::string> choices) {
  Entry e;
  e.type = Type::String;
  e.doc = doc;
  e.s = target;
  e.choices = std::move(choices);
  declare(name, std::move(e));
  return *this;
}

ParamTable& ParamTable::addDoubleSetter(const std::string& name, std::function<void(double)> set, double current,
                                        const std::string& doc, double min, double max) {
  Entry e;
  e.type = Type::Double;
  e.doc = doc;
  e.setter = std::move(set);
  e.setter_value = current;
  e.min = min;
  e.max = max;
  declare(name, std::move(e));
  return *this;
}

Type ParamTable::type(const std::string& name) const { return entry("parameter table", name).type; }

std::vector<std::string> ParamTable::names() const {
  std::vector<std::string> out;
  for (const auto& kv : entries_) out.push_back(kv.first);
  return out;
}

void ParamTable::fail(const std::string& source, const std::string& name, const std::string& why) const {
  throw ParamError(source + ": " + name + ": " + why);
}

const ParamTable::Entry& ParamTable::entry(const std::string& source, const std::string& name) const {
  auto it = entries_.find(name);
  if (it == entries_.end()) {
    std::string best;
    size_t best_distance = 3;  // suggest a name at most 2 edits away
    for (const auto& kv : entries_) {
      const size_t d = editDistance(name, kv.first);
      if (d < best_distance) best_distance = d, best = kv.first;
    }
    if (!best.empty()) fail(source, name, "unknown parameter (did you mean " + best + "?)");
    // Else name the allowed keys of the same group (the part before the last '/').
    const auto slash = name.rfind('/');
    const std::string group = slash == std::string::npos ? "" : name.substr(0, slash + 1);
    std::string allowed;
    int n = 0;
    for (const auto& kv : entries_) {
      const std::string& k = kv.first;
      if (k.compare(0, group.size(), group) != 0 || k.find('/', group.size()) != std::string::npos) continue;
      if (n++ == 10) {
        allowed += ", ...";
        break;
      }
      allowed += (allowed.empty() ? "" : ", ") + k;
    }
    fail(source, name, "unknown parameter" + (allowed.empty() ? std::string() : " (allowed: " + allowed + ")"));
  }
  return it->second;
}

void ParamTable::setBool(const std::string& source, const std::string& name, bool v) {
  const Entry& e = entry(source, name);
  if (e.type != Type::Bool) fail(source, name, std::string("expected ") + typeName(e.type) + ", got a bool");
  *e.b = v;
}

void ParamTable::setInt(const std::string& source, const std::string& name, int v) {
  const Entry& e = entry(source, name);
  if (e.type == Type::Double) return setDouble(source, name, v);
  if (e.type != Type::Int) fail(source, name, std::string("expected ") + typeName(e.type) + ", got an integer");
  if (v < e.min || v > e.max)
    fail(source, name, std::to_string(v) + " is out of range [" + formatDouble(e.min) + ", " + formatDouble(e.max) + "]");
  *e.i = v;
}

void ParamTable::setDouble(const std::string& source, const std::string& name, double v) {
  const Entry& e = entry(source, name);
  if (e.type != Type::Double) fail(source, name, std::string("expected ") + typeName(e.type) + ", got a number");
  if (!std::isfinite(v) || v < e.min || v > e.max)
    fail(source, name, formatDouble(v) + " is out of range [" + formatDouble(e.min) + ", " + formatDouble(e.max) + "]");
  if (e.setter) {
    e.setter(v);
    entries_.at(name).setter_value = v;  // what describe() prints
  } else {
    *e.d = v;
  }
}

void ParamTable::setString(const std::string& source, const std::string& name, const std::string& v) {
  const Entry& e = entry(source, name);
  if (e.type != Type::String) fail(source, name, std::string("expected ") + typeName(e.type) + ", got a string");
  if (!e.choices.empty()) {
    bool ok = false;
    std::string list;
    for (const auto& c : e.choices) {
      ok = ok || c == v;
      list += (list.empty() ? "" : ", ") + c;
    }
    if (!ok) fail(source, name, "'" + v + "' is not one of " + list);
  }
  *e.s = v;
}

void ParamTable::loadNode(const void* yaml_node, const std::string& source, const std::string& prefix) {
  const YAML::Node& map = *static_cast<const YAML::Node*>(yaml_node);
  for (const auto& kv : map) {
    const std::string key = prefix + kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    if (v.IsMap() && !has(key)) {
      loadNode(&v, source, key + "/");
      continue;
    }
    const Entry& e = entry(source, key);
    const std::string expected = std::string("expected ") + typeName(e.type) + ", got " + describeNode(v);
    if (!v.IsScalar()) fail(source, key, expected);
    const bool quoted = v.Tag() == "!";
    const std::string& text = v.Scalar();
    long long iv = 0;
    double dv = 0.0;
    switch (e.type) {
      case Type::Bool:
        if (quoted || (text != "true" && text != "false")) fail(source, key, expected);
        setBool(source, key, text == "true");
        break;
      case Type::Int:
        if (quoted || !parseInt(text, &iv) || iv < -2147483648LL || iv > 2147483647LL) fail(source, key, expected);
        setInt(source, key, static_cast<int>(iv));
        break;
      case Type::Double:
        if (quoted || !parseDouble(text, &dv)) fail(source, key, expected);
        setDouble(source, key, dv);
        break;
      case Type::String:
        setString(source, key, text);
        break;
    }
  }
}

void ParamTable::loadYamlText(const std::string& text, const std::string& source, const std::string& prefix) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ParamError(source + ": yaml: syntax error at line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (root.IsNull()) return;  // an empty file sets nothing
  if (!root.IsMap()) throw ParamError(source + ": expected a mapping of parameter names to values");
  loadNode(&root, source, prefix);
}

void ParamTable::loadYamlFile(const std::string& path, const std::string& prefix) {
  std::ifstream in(path);
  if (!in) throw ParamError(path + ": cannot read the parameter file");
  std::stringstream ss;
  ss << in.rdbuf();
  loadYamlText(ss.str(), path, prefix);
}

std::string ParamTable::describe() const {
  std::ostringstream out;
  for (const auto& [name, e] : entries_) {
    out << name << " (" << typeName(e.type) << ") = ";
    switch (e.type) {
      case Type::Bool: out << (*e.b ? "true" : "false"); break;
      case Type::Int: out << *e.i; break;
      case Type::Double: out << formatDouble(e.setter ? e.setter_value : *e.d); break;
      case Type::String: out << "'" << *e.s << "'"; break;
    }
    out << ": " << e.doc << "\n";
  }
  return out.str();
}

}  // namespace dln::params
