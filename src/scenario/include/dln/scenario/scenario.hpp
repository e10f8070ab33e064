// Scenario files (YAML) and occupancy maps (map_server YAML + PGM): loading and
// validation. ROS-free. Every error names the file and the field.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace dln::scenario {

struct Point2D {
  double x = 0.0;  // m
  double y = 0.0;  // m
};

struct Pose2D {
  double x = 0.0;    // m
  double y = 0.0;    // m
  double yaw = 0.0;  // rad
};

// One sample of a recorded trajectory.
struct TimedPoint {
  double t = 0.0;  // s of episode time
  double x = 0.0;  // m, map frame
  double y = 0.0;  // m
};

enum class ObstacleShape { Box, Cylinder };

// A static geometric obstacle standing on the floor (paper: 0.5-0.75 m boxes and cylinders).
struct Obstacle {
  ObstacleShape shape = ObstacleShape::Box;
  Point2D center;         // m, map frame
  double yaw = 0.0;       // rad (box only)
  double size_x = 0.6;    // m (box only)
  double size_y = 0.6;    // m (box only)
  double height = 0.6;    // m (box: size[2]; cylinder: height)
  double radius = 0.3;    // m (cylinder only)
};

// One pedestrian. A static person stands at `start`; a walking one visits its
// waypoints in order, from `start`, and starts over from the first when `loop`. A recorded
// person (docs/scenarios.md#recorded-crowds) follows `trajectory`: it appears at its first
// sample's time and leaves the world after its last; its `start` is the first sample's
// position and it has no waypoints, speed, loop or group.
struct PersonSpec {
  Point2D start;
  std::vector<Point2D> waypoints;
  double speed = 0.0;     // m/s desired speed; 0 means "draw from the model's distribution"
  bool is_static = false;
  bool loop = false;
  int group = -1;         // static people sharing a group id stand together (facing its centre); -1 = none
  // Recorded samples: >= 2, times >= 0 s and strictly increasing, every number finite.
  std::vector<TimedPoint> trajectory;
  bool recorded() const { return !trajectory.empty(); }
};

// How recorded people move: replay walks each one along its recorded path exactly, blind to
// the robot; react has the social force model walk it towards its recorded position of the
// moment, so it makes way for the robot and for the others.
enum class RecordedMode { Replay, React };

struct Scenario {
  std::string source_path;    // file it was read from ("" when built in code)
  std::string name;           // optional, defaults to the file stem
  std::string suite;          // optional, e.g. "E4"
  std::string map;            // map name (worlds/maps/<map>.yaml) or a path to a map YAML
  uint64_t seed = 0;
  double time_limit = 90.0;   // s of simulated time
  Pose2D start;
  Point2D goal;
  std::vector<Obstacle> obstacles;
  std::vector<PersonSpec> people;
  RecordedMode recorded_mode = RecordedMode::Replay;  // YAML recorded_mode: replay (default) or react
};

// Occupancy grid as ROS uses it: row 0 is the bottom of the image (lowest y).
struct OccupancyMap {
  static constexpr int8_t kFree = 0;
  static constexpr int8_t kOccupied = 100;
  static constexpr int8_t kUnknown = -1;

  std::string yaml_path;
  std::string image_path;
  double resolution = 0.05;   // m per cell
  double origin_x = 0.0;      // m, world position of cell (0,0)'s lower-left corner
  double origin_y = 0.0;
  double origin_yaw = 0.0;    // rad (must be 0 for this project; checked by the loader)
  int width = 0;              // cells along x
  int height = 0;             // cells along y
  std::vector<int8_t> data;   // width*height, index = row*width + col

  int8_t at(int col, int row) const { return data[static_cast<size_t>(row) * width + col]; }
  bool inGrid(int col, int row) const { return col >= 0 && row >= 0 && col < width && row < height; }
  // World point -> cell; returns false when outside the grid.
  bool worldToCell(double x, double y, int* col, int* row) const;
  // Centre of a cell in world coordinates.
  Point2D cellCenter(int col, int row) const;
  // Inside the grid's extent (in metres).
  bool containsWorld(double x, double y) const;
  // True when the cell holding (x, y) is occupied or unknown, or (x, y) is outside the grid.
  bool blockedWorld(double x, double y) const;
};

// Thrown for every problem with a scenario or map file. what() is one line:
// "<file>: <field>: <reason>".
class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(std::string file, std::string field, const std::string& reason);
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }

 private:
  std::string file_;
  std::string field_;
};

// map_server format: image, resolution, origin, negate, occupied_thresh, free_thresh
// (mode: trinary only). The image path is relative to the YAML's folder.
OccupancyMap loadMap(const std::string& yaml_path);

// Distance (m) from p to the obstacle's footprint: a rectangle size_x by size_y rotated by
// yaw for a box, a circle of `radius` for a cylinder. 0 when p is on or inside it.
double distanceToObstacle(const Obstacle& obstacle, Point2D p);

// The range and consistency rules of the schema (finite numbers, sizes, speeds, walking
// people need waypoints, groups only for static people...) applied to an in-memory
// scenario, e.g. one built by a generator. parseScenario and scenarioToYaml call it.
// Errors name scenario.source_path (or "<scenario>") and the field as in the YAML.
void validateScenario(const Scenario& scenario);

// Parses and validates the schema (unknown or missing fields, types, ranges). Does not
// look at the map.
Scenario loadScenario(const std::string& path);
Scenario parseScenario(const std::string& yaml_text, const std::string& source_name);
// YAML text that parseScenario reads back to an equal Scenario (numbers are written with
// the shortest exact representation). Runs validateScenario first; omits empty name/suite.
std::string scenarioToYaml(const Scenario& scenario);

// Finds the map YAML a scenario names: an existing path (absolute or relative to the
// scenario's folder), else <dir>/<map>.yaml beside the scenario, else
// <dir>/<map>.yaml for each search dir. Throws ScenarioError(field "map").
std::string resolveMapPath(const Scenario& scenario, const std::vector<std::string>& map_dirs);

// Checks the scenario against its map: start, goal, people and obstacles inside the map;
// start and goal not inside a wall or obstacle (with the robot's radius for start,
// goal_clearance for the goal, to walls and the map's edge); the goal outside the global
// planner's lethal zone (src/planning/cost_grid.cpp: its cell's centre at least robot_radius
// from every occupied or unknown cell's centre) and at least robot_radius from the
// scenario's obstacles, so that a scenario that validates can be planned to; people not
// inside walls. Throws ScenarioError.
void validateAgainstMap(const Scenario& scenario, const OccupancyMap& map, double robot_radius,
                        double goal_clearance = 0.2);

}  // namespace dln::scenario
