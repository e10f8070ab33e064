// scenario_check [--map-dir DIR]... FILE...
// Loads each scenario, resolves and loads its map, validates it against the map (the robot's
// circumscribed radius of config/robot.yaml, also the global planner's lethal zone around
// the goal) and prints "OK <file>"; errors go to stderr, one line each. Exit status:
// 0 all valid, 1 some file invalid, 2 usage. Without --map-dir, the directories in the
// environment variable DLN_MAP_DIR (':'-separated) are searched.
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "dln/robot_description.hpp"
#include "dln/scenario/scenario.hpp"

namespace {

constexpr double kRobotRadius = dln::robot::kCircumscribedRadius;

int usage(std::ostream& os, int rc) {
  os << "usage: scenario_check [--map-dir DIR]... FILE...\n"
        "  Validates scenario YAML files against their maps (robot radius " << kRobotRadius << " m).\n"
        "  Maps are looked up beside each scenario, then in each --map-dir\n"
        "  (default: the ':'-separated directories in $DLN_MAP_DIR).\n";
  return rc;
}

std::vector<std::string> splitPathList(const std::string& s) {
  std::vector<std::string> out;
  size_t from = 0;
  while (from <= s.size()) {
    const size_t to = s.find(':', from);
    const std::string part = s.substr(from, to == std::string::npos ? std::string::npos : to - from);
    if (!part.empty()) out.push_back(part);
    if (to == std::string::npos) break;
    from = to + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  namespace sc = dln::scenario;
  std::vector<std::string> map_dirs;
  std::vector<std::string> files;
  bool options_done = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (options_done) {
      files.push_back(arg);
    } else if (arg == "--") {
      options_done = true;
    } else if (arg == "-h" || arg == "--help") {
      return usage(std::cout, 0);
    } else if (arg == "--map-dir") {
      if (i + 1 >= argc) {
        std::cerr << "scenario_check: --map-dir needs a directory\n";
        return usage(std::cerr, 2);
      }
      map_dirs.push_back(argv[++i]);
    } else if (arg.rfind("--map-dir=", 0) == 0) {
      map_dirs.push_back(arg.substr(std::strlen("--map-dir=")));
    } else if (arg.size() > 1 && arg[0] == '-') {
      std::cerr << "scenario_check: unknown option " << arg << "\n";
      return usage(std::cerr, 2);
    } else {
      files.push_back(arg);
    }
  }
  if (files.empty()) return usage(std::cerr, 2);
  if (map_dirs.empty()) {
    if (const char* env = std::getenv("DLN_MAP_DIR")) map_dirs = splitPathList(env);
  }

  std::map<std::string, sc::OccupancyMap> maps;  // by resolved path: suites share maps
  int rc = 0;
  for (const std::string& file : files) {
    try {
      const sc::Scenario s = sc::loadScenario(file);
      const std::string map_path = sc::resolveMapPath(s, map_dirs);
      auto it = maps.find(map_path);
      if (it == maps.end()) it = maps.emplace(map_path, sc::loadMap(map_path)).first;
      sc::validateAgainstMap(s, it->second, kRobotRadius);
      std::cout << "OK " << file << "\n";
    } catch (const std::exception& e) {
      std::cout.flush();
      std::cerr << e.what() << "\n";
      rc = 1;
    }
  }
  return rc;
}
