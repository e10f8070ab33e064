// A node's parameters from its table (src/params): the defaults of the config structs, then
// the node's YAML file (~params_file, default $DLN_CONFIG_DIR/<file>), then its private ROS
// parameters. An unknown name, a wrong type or a value out of bounds throws ParamError with
// one line naming the file or "<node> ~" and the key.
#pragma once

#include <ros/ros.h>

#include <cstdlib>
#include <set>
#include <string>
#include <vector>

#include "dln/params/param_table.hpp"

#ifndef DLN_DEFAULT_CONFIG_DIR
#define DLN_DEFAULT_CONFIG_DIR "config"
#endif

namespace dln::nodes {

// $DLN_CONFIG_DIR (scripts/env sets it), else the source tree's config/ of this build.
inline std::string configDir() {
  const char* env = std::getenv("DLN_CONFIG_DIR");
  return env && *env ? env : DLN_DEFAULT_CONFIG_DIR;
}

// One parameter file of a node: the private parameter that names it, its file name in the
// config folder, and the prefix its keys get in the table (e.g. "expert/").
struct ParamFile {
  std::string param = "params_file";
  std::string default_file;
  std::string prefix;
};

// Applies one private ROS parameter (full name `full`, table name `name`) to the table.
inline void applyRosParam(ros::NodeHandle& pnh, params::ParamTable& table, const std::string& source,
                          const std::string& full, const std::string& name) {
  XmlRpc::XmlRpcValue v;
  if (!pnh.getParam(full, v)) return;
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean: table.setBool(source, name, static_cast<bool>(v)); break;
    case XmlRpc::XmlRpcValue::TypeInt: table.setInt(source, name, static_cast<int>(v)); break;
    case XmlRpc::XmlRpcValue::TypeDouble: table.setDouble(source, name, static_cast<double>(v)); break;
    case XmlRpc::XmlRpcValue::TypeString: table.setString(source, name, static_cast<std::string>(v)); break;
    default:
      throw params::ParamError(source + ": " + name + ": expected " +
                               (table.has(name) ? params::typeName(table.type(name)) : "a scalar") +
                               ", got a list or mapping");
  }
}

// Loads the YAML files (an empty ~<param> skips one), then the private ROS parameters, into
// `table`.
inline void loadNodeParams(ros::NodeHandle& pnh, params::ParamTable& table, const std::vector<ParamFile>& files) {
  std::set<std::string> loader_params;
  for (const auto& f : files) {
    std::string file = configDir() + "/" + f.default_file;
    pnh.getParam(f.param, file);
    if (!file.empty()) table.loadYamlFile(file, f.prefix);
    loader_params.insert(f.param);
  }
  const std::string ns = pnh.getNamespace() + "/";
  const std::string source = ros::this_node::getName() + " ~";
  std::vector<std::string> names;
  ros::param::getParamNames(names);
  for (const auto& full : names) {
    if (full.compare(0, ns.size(), ns) != 0) continue;
    const std::string name = full.substr(ns.size());
    if (loader_params.count(name)) continue;
    applyRosParam(pnh, table, source, full, name);
  }
}

inline void loadNodeParams(ros::NodeHandle& pnh, params::ParamTable& table, const std::string& default_file) {
  loadNodeParams(pnh, table, std::vector<ParamFile>{ParamFile{"params_file", default_file, ""}});
}

}  // namespace dln::nodes
