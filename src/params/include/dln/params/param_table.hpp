// A table of named parameters, each declared once with its type, unit/doc and bounds, bound
// to a field of a config struct. Values come from YAML parameter files (config/*.yaml) and
// from other sources the caller decodes (the ROS parameter server, in nodes/). Unknown
// names, wrong types and out-of-bounds values throw ParamError with one line naming the
// source (file or node) and the key. ROS-free.
#pragma once

#include <functional>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace dln::params {

class ParamError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Type { Bool, Int, Double, String };
const char* typeName(Type t);

class ParamTable {
 public:
  static constexpr double kInf = std::numeric_limits<double>::infinity();

  ParamTable& add(const std::string& name, bool* target, const std::string& doc);
  ParamTable& add(const std::string& name, int* target, const std::string& doc, int min = -2147483647 - 1,
                  int max = 2147483647);
  ParamTable& add(const std::string& name, double* target, const std::string& doc, double min = -kInf,
                  double max = kInf);
  ParamTable& add(const std::string& name, std::string* target, const std::string& doc,
                  std::vector<std::string> choices = {});
  // A double that sets several fields at once (e.g. one window size for width and height).
  ParamTable& addDoubleSetter(const std::string& name, std::function<void(double)> set, double current,
                              const std::string& doc, double min = -kInf, double max = kInf);

  bool has(const std::string& name) const { return entries_.count(name) != 0; }
  Type type(const std::string& name) const;
  std::vector<std::string> names() const;

  // A YAML mapping; nested mappings give "outer/inner" names. `prefix` is prepended to every
  // key (e.g. "expert/"). Throws ParamError("<path>: <key>: ...").
  void loadYamlFile(const std::string& path, const std::string& prefix = "");
  void loadYamlText(const std::string& text, const std::string& source, const std::string& prefix = "");

  // Typed values from another source; `source` names it in errors (e.g. "navstack_node ~").
  void setBool(const std::string& source, const std::string& name, bool v);
  void setInt(const std::string& source, const std::string& name, int v);  // also sets a double
  void setDouble(const std::string& source, const std::string& name, double v);
  void setString(const std::string& source, const std::string& name, const std::string& v);

  // name, type, current value, doc: one line each (for --help and the docs).
  std::string describe() const;

 private:
  struct Entry {
    Type type = Type::Double;
    std::string doc;
    double min = -kInf, max = kInf;
    std::vector<std::string> choices;
    bool* b = nullptr;
    int* i = nullptr;
    double* d = nullptr;
    std::string* s = nullptr;
    std::function<void(double)> setter;
    double setter_value = 0.0;
  };
  const Entry& entry(const std::string& source, const std::string& name) const;
  void declare(const std::string& name, Entry e);
  [[noreturn]] void fail(const std::string& source, const std::string& name, const std::string& why) const;
  void loadNode(const void* yaml_node, const std::string& source, const std::string& prefix);
  std::map<std::string, Entry> entries_;
};

}  // namespace dln::params
