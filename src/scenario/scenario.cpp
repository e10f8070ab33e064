// Scenario YAML: parsing, range checks, writing, map lookup and validation against a map.
#include "dln/scenario/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <sstream>

#include "yaml_fields.hpp"

namespace dln::scenario {

namespace fs = std::filesystem;
using detail::fail;
using detail::Fields;

namespace {

std::string oneLine(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return s;
}

std::string composeWhat(const std::string& file, const std::string& field, const std::string& reason) {
  std::string out = file + ": ";
  if (!field.empty()) out += field + ": ";
  return oneLine(out + reason);
}

// Short human-readable number for messages.
std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

std::string pointText(Point2D p) { return "(" + num(p.x) + ", " + num(p.y) + ")"; }

std::string idx(const std::string& base, size_t i) { return base + "[" + std::to_string(i) + "]"; }

std::string errorFile(const Scenario& s) {
  if (!s.source_path.empty()) return s.source_path;
  if (!s.name.empty()) return s.name;
  return "<scenario>";
}

// ---------------------------------------------------------------- range checks

void requireFinite(double v, const std::string& file, const std::string& field) {
  if (!std::isfinite(v)) fail(file, field, "must be a finite number, got " + num(v));
}

void requireFinite(Point2D p, const std::string& file, const std::string& field) {
  requireFinite(p.x, file, field + "[0]");
  requireFinite(p.y, file, field + "[1]");
}

void requireRange(double v, double lo, bool lo_open, double hi, const std::string& unit,
                  const std::string& file, const std::string& field) {
  requireFinite(v, file, field);
  const bool ok = (lo_open ? v > lo : v >= lo) && v <= hi;
  if (!ok) {
    fail(file, field,
         "must be in " + std::string(lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + "] " + unit +
             ", got " + num(v));
  }
}

// A recorded person: >= 2 finite samples, times >= 0 and strictly increasing, and nothing of a
// walker's (start is the first sample).
void checkRecorded(const PersonSpec& p, const std::string& file, const std::string& base) {
  const std::string field = base + ".trajectory";
  if (p.trajectory.size() < 2) {
    fail(file, field, "needs at least 2 samples [t, x, y], got " + std::to_string(p.trajectory.size()));
  }
  for (size_t j = 0; j < p.trajectory.size(); ++j) {
    const TimedPoint& q = p.trajectory[j];
    const std::string f = idx(field, j);
    requireFinite(q.t, file, f + "[0]");
    requireFinite(q.x, file, f + "[1]");
    requireFinite(q.y, file, f + "[2]");
    if (j == 0 && q.t < 0.0) fail(file, f + "[0]", "time must be >= 0 s, got " + num(q.t));
    if (j > 0 && !(q.t > p.trajectory[j - 1].t)) {
      fail(file, f + "[0]",
           "time " + num(q.t) + " s is not after the previous sample's " + num(p.trajectory[j - 1].t) +
               " s (times must increase)");
    }
  }
  if (p.start.x != p.trajectory[0].x || p.start.y != p.trajectory[0].y) {
    fail(file, base + ".start", "a recorded person starts at its first sample");
  }
  if (p.is_static || !p.waypoints.empty() || p.loop || p.speed != 0.0 || p.group != -1) {
    fail(file, field, "a recorded person has no static, waypoints, speed, loop or group");
  }
}

void checkScenario(const Scenario& s, const std::string& file) {
  if (s.map.empty()) fail(file, "map", "must not be empty");
  requireFinite(s.time_limit, file, "time_limit");
  if (!(s.time_limit > 0.0)) fail(file, "time_limit", "must be > 0 s, got " + num(s.time_limit));
  requireFinite(s.start.x, file, "start[0]");
  requireFinite(s.start.y, file, "start[1]");
  requireFinite(s.start.yaw, file, "start[2]");
  requireFinite(s.goal, file, "goal");

  for (size_t i = 0; i < s.obstacles.size(); ++i) {
    const Obstacle& o = s.obstacles[i];
    const std::string base = idx("obstacles", i);
    requireFinite(o.center, file, base + ".center");
    if (o.shape == ObstacleShape::Box) {
      requireRange(o.size_x, 0.0, true, 5.0, "m", file, base + ".size[0]");
      requireRange(o.size_y, 0.0, true, 5.0, "m", file, base + ".size[1]");
      requireRange(o.height, 0.0, true, 5.0, "m", file, base + ".size[2]");
      requireFinite(o.yaw, file, base + ".yaw");
    } else if (o.shape == ObstacleShape::Cylinder) {
      requireRange(o.radius, 0.0, true, 2.0, "m", file, base + ".radius");
      requireRange(o.height, 0.0, true, 5.0, "m", file, base + ".height");
    } else {
      fail(file, base + ".type", "unknown obstacle shape");
    }
  }

  if (s.recorded_mode != RecordedMode::Replay && s.recorded_mode != RecordedMode::React) {
    fail(file, "recorded_mode", "unknown mode");
  }
  for (size_t i = 0; i < s.people.size(); ++i) {
    const PersonSpec& p = s.people[i];
    const std::string base = idx("people", i);
    if (p.recorded()) {
      checkRecorded(p, file, base);
      continue;
    }
    requireFinite(p.start, file, base + ".start");
    for (size_t j = 0; j < p.waypoints.size(); ++j) {
      requireFinite(p.waypoints[j], file, idx(base + ".waypoints", j));
    }
    requireRange(p.speed, 0.0, false, 3.0, "m/s", file, base + ".speed");
    if (!p.is_static && p.waypoints.empty()) {
      fail(file, base + ".waypoints", "a walking person needs at least one waypoint (or set static: true)");
    }
    if (p.group < -1) fail(file, base + ".group", "must be >= 0 (or -1 for none in code)");
    if (!p.is_static && p.group != -1) {
      fail(file, base + ".group", "groups are only for static people");
    }
  }
}

// ---------------------------------------------------------------- parsing

Obstacle parseObstacle(const YAML::Node& node, const std::string& file, const std::string& base) {
  const Fields f(node, file, base, {"type", "center", "size", "yaw", "radius", "height"},
                 "type, center, size, yaw for a box; type, center, radius, height for a cylinder");
  const std::string type = detail::readString(f.required("type"), file, f.name("type"));
  Obstacle o;
  if (type == "box") {
    f.forbid({"radius", "height"}, "for a box (use size: [sx, sy, sz])");
    o.shape = ObstacleShape::Box;
    o.center = detail::readPoint(f.required("center"), file, f.name("center"));
    const auto size = detail::readNumbers(f.required("size"), file, f.name("size"), 3, "[sx, sy, sz]");
    o.size_x = size[0];
    o.size_y = size[1];
    o.height = size[2];
    o.yaw = f.has("yaw") ? detail::readDouble(f.get("yaw"), file, f.name("yaw")) : 0.0;
  } else if (type == "cylinder") {
    f.forbid({"size", "yaw"}, "for a cylinder (use radius and height)");
    o.shape = ObstacleShape::Cylinder;
    o.center = detail::readPoint(f.required("center"), file, f.name("center"));
    o.radius = detail::readDouble(f.required("radius"), file, f.name("radius"));
    o.height = detail::readDouble(f.required("height"), file, f.name("height"));
  } else {
    fail(file, f.name("type"), "unknown obstacle type '" + type + "' (expected box or cylinder)");
  }
  return o;
}

PersonSpec parsePerson(const YAML::Node& node, const std::string& file, const std::string& base) {
  const Fields f(node, file, base, {"start", "static", "group", "waypoints", "speed", "loop", "trajectory"});
  PersonSpec p;
  if (f.has("trajectory")) {
    f.forbid({"start", "static", "group", "waypoints", "speed", "loop"},
             "for a recorded person (it has only trajectory: [[t, x, y], ...])");
    const YAML::Node& t = f.get("trajectory");
    if (!t.IsSequence()) {
      fail(file, f.name("trajectory"), "expected a list of [t, x, y] samples, got " + detail::describe(t));
    }
    for (size_t j = 0; j < t.size(); ++j) {
      const auto v = detail::readNumbers(t[j], file, idx(f.name("trajectory"), j), 3, "[t, x, y]");
      p.trajectory.push_back(TimedPoint{v[0], v[1], v[2]});
    }
    if (p.trajectory.size() < 2) {
      fail(file, f.name("trajectory"),
           "needs at least 2 samples [t, x, y], got " + std::to_string(p.trajectory.size()));
    }
    p.start = Point2D{p.trajectory[0].x, p.trajectory[0].y};
    return p;
  }
  p.start = detail::readPoint(f.required("start"), file, f.name("start"));
  if (f.has("static")) p.is_static = detail::readBool(f.get("static"), file, f.name("static"));
  if (f.has("group")) {
    if (!p.is_static) fail(file, f.name("group"), "groups are only for static people (set static: true)");
    const int64_t g = detail::readInt(f.get("group"), file, f.name("group"));
    if (g < 0 || g > std::numeric_limits<int>::max()) {
      fail(file, f.name("group"), "must be an integer >= 0, got " + std::to_string(g));
    }
    p.group = static_cast<int>(g);
  }
  if (f.has("waypoints")) {
    const YAML::Node& w = f.get("waypoints");
    if (!w.IsSequence()) {
      fail(file, f.name("waypoints"), "expected a list of [x, y] points, got " + detail::describe(w));
    }
    for (size_t j = 0; j < w.size(); ++j) {
      p.waypoints.push_back(detail::readPoint(w[j], file, idx(f.name("waypoints"), j)));
    }
  } else if (!p.is_static) {
    fail(file, f.name("waypoints"), "missing required field for a walking person (or set static: true)");
  }
  if (f.has("speed")) p.speed = detail::readDouble(f.get("speed"), file, f.name("speed"));
  if (f.has("loop")) p.loop = detail::readBool(f.get("loop"), file, f.name("loop"));
  return p;
}

// ---------------------------------------------------------------- writing

std::string quote(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02X", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

std::string list(std::initializer_list<double> values) {
  std::string out = "[";
  for (double v : values) out += (out.size() > 1 ? ", " : "") + detail::formatDouble(v);
  return out + "]";
}

std::string list(Point2D p) { return list({p.x, p.y}); }

// ---------------------------------------------------------------- map checks

struct Blocked {
  double distance = std::numeric_limits<double>::infinity();
  std::string what;  // "occupied cell at (x, y)", ...
};

// Nearest non-free cell (occupied, unknown, or the region outside the grid) no farther
// than max_dist, measured to the cell's square.
Blocked nearestBlocked(const OccupancyMap& m, Point2D p, double max_dist) {
  Blocked best;
  const double x0 = m.origin_x;
  const double y0 = m.origin_y;
  const double x1 = x0 + m.width * m.resolution;
  const double y1 = y0 + m.height * m.resolution;
  const double to_edge = std::min({p.x - x0, x1 - p.x, p.y - y0, y1 - p.y});
  if (to_edge <= max_dist) {
    best.distance = std::max(to_edge, 0.0);
    best.what = "the edge of the map";
  }
  const auto clampIndex = [](double v, int n) {
    return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(n - 1)));
  };
  // one cell more on each side: a cell whose edge is max_dist away can fall outside the
  // window by rounding
  const int c0 = clampIndex(std::floor((p.x - max_dist - x0) / m.resolution) - 1, m.width);
  const int c1 = clampIndex(std::floor((p.x + max_dist - x0) / m.resolution) + 1, m.width);
  const int r0 = clampIndex(std::floor((p.y - max_dist - y0) / m.resolution) - 1, m.height);
  const int r1 = clampIndex(std::floor((p.y + max_dist - y0) / m.resolution) + 1, m.height);
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      const int8_t v = m.at(c, r);
      if (v == OccupancyMap::kFree) continue;
      const double cx0 = x0 + c * m.resolution;
      const double cy0 = y0 + r * m.resolution;
      const double dx = std::max({cx0 - p.x, 0.0, p.x - (cx0 + m.resolution)});
      const double dy = std::max({cy0 - p.y, 0.0, p.y - (cy0 + m.resolution)});
      const double d = std::hypot(dx, dy);
      if (d < best.distance) {
        best.distance = d;
        best.what = std::string(v == OccupancyMap::kOccupied ? "an occupied" : "an unknown") +
                    " cell at " + pointText(m.cellCenter(c, r));
      }
    }
  }
  return best;
}

void requireInside(const OccupancyMap& m, Point2D p, const std::string& file, const std::string& field) {
  if (!m.containsWorld(p.x, p.y)) {
    const double x1 = m.origin_x + m.width * m.resolution;
    const double y1 = m.origin_y + m.height * m.resolution;
    fail(file, field,
         pointText(p) + " is outside the map (x in [" + num(m.origin_x) + ", " + num(x1) +
             "), y in [" + num(m.origin_y) + ", " + num(y1) + "))");
  }
}

void requireNotInWall(const OccupancyMap& m, Point2D p, const std::string& file, const std::string& field) {
  int c = 0;
  int r = 0;
  if (m.worldToCell(p.x, p.y, &c, &r) && m.at(c, r) != OccupancyMap::kFree) {
    fail(file, field,
         pointText(p) + " is inside a wall (" +
             (m.at(c, r) == OccupancyMap::kOccupied ? "occupied" : "unknown") + " map cell)");
  }
}

// Position with `clearance` m of room: not in or near walls and obstacles.
void requireClear(const Scenario& s, const OccupancyMap& m, Point2D p, double clearance,
                  const std::string& clearance_name, const std::string& file, const std::string& field) {
  requireNotInWall(m, p, file, field);
  const Blocked b = nearestBlocked(m, p, clearance);
  if (b.distance < clearance) {
    fail(file, field,
         pointText(p) + " is " + num(b.distance) + " m from " + b.what + ", closer than the " +
             clearance_name + " " + num(clearance) + " m");
  }
  for (size_t i = 0; i < s.obstacles.size(); ++i) {
    const double d = distanceToObstacle(s.obstacles[i], p);
    if (d <= 0.0 || d < clearance) {
      fail(file, field,
           pointText(p) + (d <= 0.0 ? " is inside " : " is " + num(d) + " m from ") + idx("obstacles", i) +
               (d <= 0.0 ? "" : ", closer than the " + clearance_name + " " + num(clearance) + " m"));
    }
  }
}

// The goal with the global planner's rule (src/planning/cost_grid.cpp): its cell is lethal
// when the cell's centre is closer than robot_radius to the centre of a non-free cell
// (occupied or unknown), and the planner refuses such a goal. The distance is rounded as
// the planner's is (a float distance in cells times the map message's float resolution), so
// that a goal exactly robot_radius away gets the planner's verdict.
void requireGoalOutsideLethalZone(const OccupancyMap& m, Point2D g, double robot_radius, const std::string& file) {
  int gc = 0;
  int gr = 0;
  if (!m.worldToCell(g.x, g.y, &gc, &gr)) return;  // requireInside reports it
  const double resolution = static_cast<float>(m.resolution);
  const int reach = static_cast<int>(std::ceil(robot_radius / m.resolution)) + 1;
  double best = std::numeric_limits<double>::infinity();
  int best_c = 0;
  int best_r = 0;
  for (int r = std::max(gr - reach, 0); r <= std::min(gr + reach, m.height - 1); ++r) {
    for (int c = std::max(gc - reach, 0); c <= std::min(gc + reach, m.width - 1); ++c) {
      if (m.at(c, r) == OccupancyMap::kFree) continue;
      const double d = static_cast<float>(std::hypot(c - gc, r - gr)) * resolution;
      if (d < best) {
        best = d;
        best_c = c;
        best_r = r;
      }
    }
  }
  if (best < robot_radius) {
    fail(file, "goal",
         pointText(g) + " is in the global planner's lethal zone: its cell's centre is " + num(best) + " m from " +
             (m.at(best_c, best_r) == OccupancyMap::kOccupied ? "an occupied" : "an unknown") + " cell at " +
             pointText(m.cellCenter(best_c, best_r)) + ", closer than the robot radius " + num(robot_radius) + " m");
  }
}

// Scenario obstacles are not in the planner's map but in the robot's way all the same: the
// goal keeps robot_radius from their footprints.
void requireGoalClearOfObstacles(const Scenario& s, double robot_radius, const std::string& file) {
  for (size_t i = 0; i < s.obstacles.size(); ++i) {
    const double d = distanceToObstacle(s.obstacles[i], s.goal);
    if (d < robot_radius) {
      fail(file, "goal",
           pointText(s.goal) + (d <= 0.0 ? " is inside " : " is " + num(d) + " m from ") + idx("obstacles", i) +
               (d <= 0.0 ? "" : ", closer than the robot radius " + num(robot_radius) + " m"));
    }
  }
}

// A person's position: inside the map, not in a wall cell, not inside an obstacle.
void requirePersonPlace(const Scenario& s, const OccupancyMap& m, Point2D p, const std::string& file,
                        const std::string& field) {
  requireInside(m, p, file, field);
  requireNotInWall(m, p, file, field);
  for (size_t i = 0; i < s.obstacles.size(); ++i) {
    if (distanceToObstacle(s.obstacles[i], p) <= 0.0) {
      fail(file, field, pointText(p) + " is inside " + idx("obstacles", i));
    }
  }
}

}  // namespace

// ---------------------------------------------------------------- public API

ScenarioError::ScenarioError(std::string file, std::string field, const std::string& reason)
    : std::runtime_error(composeWhat(file, field, reason)), file_(std::move(file)), field_(std::move(field)) {}

double distanceToObstacle(const Obstacle& o, Point2D p) {
  const double dx = p.x - o.center.x;
  const double dy = p.y - o.center.y;
  if (o.shape == ObstacleShape::Cylinder) return std::max(std::hypot(dx, dy) - o.radius, 0.0);
  const double c = std::cos(o.yaw);
  const double sn = std::sin(o.yaw);
  const double lx = c * dx + sn * dy;  // point in the box frame
  const double ly = -sn * dx + c * dy;
  const double qx = std::max(std::abs(lx) - 0.5 * o.size_x, 0.0);
  const double qy = std::max(std::abs(ly) - 0.5 * o.size_y, 0.0);
  return std::hypot(qx, qy);
}

void validateScenario(const Scenario& scenario) { checkScenario(scenario, errorFile(scenario)); }

Scenario loadScenario(const std::string& path) {
  return parseScenario(detail::readTextFile(path), path);
}

Scenario parseScenario(const std::string& yaml_text, const std::string& source_name) {
  const std::string file = source_name.empty() ? "<scenario>" : source_name;
  const YAML::Node root = detail::parseYaml(yaml_text, file);
  if (!root.IsDefined() || root.IsNull()) fail(file, "yaml", "empty document");
  const Fields f(root, file, "",
                 {"name", "suite", "map", "seed", "time_limit", "start", "goal", "obstacles", "people",
                  "recorded_mode"});

  Scenario s;
  s.source_path = source_name;
  if (f.has("name")) {
    s.name = detail::readString(f.get("name"), file, "name");
    if (s.name.empty()) fail(file, "name", "must not be empty (leave it out to use the file name)");
  } else {
    s.name = fs::path(source_name).stem().string();
  }
  if (f.has("suite")) s.suite = detail::readString(f.get("suite"), file, "suite");
  s.map = detail::readString(f.required("map"), file, "map");
  if (s.map.empty()) fail(file, "map", "must not be empty");
  s.seed = detail::readUint(f.required("seed"), file, "seed");
  if (f.has("time_limit")) s.time_limit = detail::readDouble(f.get("time_limit"), file, "time_limit");
  const auto start = detail::readNumbers(f.required("start"), file, "start", 3, "[x, y, yaw]");
  s.start = Pose2D{start[0], start[1], start[2]};
  s.goal = detail::readPoint(f.required("goal"), file, "goal");

  if (f.has("obstacles")) {
    const YAML::Node& list = f.get("obstacles");
    if (!list.IsSequence()) fail(file, "obstacles", "expected a list, got " + detail::describe(list));
    for (size_t i = 0; i < list.size(); ++i) s.obstacles.push_back(parseObstacle(list[i], file, idx("obstacles", i)));
  }
  if (f.has("people")) {
    const YAML::Node& list = f.get("people");
    if (!list.IsSequence()) fail(file, "people", "expected a list, got " + detail::describe(list));
    for (size_t i = 0; i < list.size(); ++i) s.people.push_back(parsePerson(list[i], file, idx("people", i)));
  }
  if (f.has("recorded_mode")) {
    const std::string mode = detail::readString(f.get("recorded_mode"), file, "recorded_mode");
    if (mode == "replay") {
      s.recorded_mode = RecordedMode::Replay;
    } else if (mode == "react") {
      s.recorded_mode = RecordedMode::React;
    } else {
      fail(file, "recorded_mode", "unknown mode '" + mode + "' (expected replay or react)");
    }
  }
  checkScenario(s, file);
  return s;
}

std::string scenarioToYaml(const Scenario& s) {
  validateScenario(s);
  std::ostringstream out;
  if (!s.name.empty()) out << "name: " << quote(s.name) << "\n";
  if (!s.suite.empty()) out << "suite: " << quote(s.suite) << "\n";
  out << "map: " << quote(s.map) << "\n";
  out << "seed: " << s.seed << "\n";
  out << "time_limit: " << detail::formatDouble(s.time_limit) << "\n";
  out << "start: " << list({s.start.x, s.start.y, s.start.yaw}) << "\n";
  out << "goal: " << list(s.goal) << "\n";
  if (!s.obstacles.empty()) {
    out << "obstacles:\n";
    for (const Obstacle& o : s.obstacles) {
      if (o.shape == ObstacleShape::Box) {
        out << "  - type: box\n"
            << "    center: " << list(o.center) << "\n"
            << "    size: " << list({o.size_x, o.size_y, o.height}) << "\n"
            << "    yaw: " << detail::formatDouble(o.yaw) << "\n";
      } else {
        out << "  - type: cylinder\n"
            << "    center: " << list(o.center) << "\n"
            << "    radius: " << detail::formatDouble(o.radius) << "\n"
            << "    height: " << detail::formatDouble(o.height) << "\n";
      }
    }
  }
  const bool any_recorded =
      std::any_of(s.people.begin(), s.people.end(), [](const PersonSpec& p) { return p.recorded(); });
  if (any_recorded || s.recorded_mode != RecordedMode::Replay) {
    out << "recorded_mode: " << (s.recorded_mode == RecordedMode::React ? "react" : "replay") << "\n";
  }
  if (!s.people.empty()) {
    out << "people:\n";
    for (const PersonSpec& p : s.people) {
      if (p.recorded()) {
        out << "  - trajectory: [";
        for (size_t j = 0; j < p.trajectory.size(); ++j) {
          const TimedPoint& q = p.trajectory[j];
          out << (j ? ", " : "") << list({q.t, q.x, q.y});
        }
        out << "]\n";
        continue;
      }
      out << "  - start: " << list(p.start) << "\n";
      if (p.is_static) {
        out << "    static: true\n";
        if (p.group >= 0) out << "    group: " << p.group << "\n";
      }
      if (!p.waypoints.empty()) {
        out << "    waypoints: [";
        for (size_t j = 0; j < p.waypoints.size(); ++j) out << (j ? ", " : "") << list(p.waypoints[j]);
        out << "]\n";
      }
      if (!p.is_static || p.speed != 0.0) out << "    speed: " << detail::formatDouble(p.speed) << "\n";
      if (!p.is_static || p.loop) out << "    loop: " << (p.loop ? "true" : "false") << "\n";
    }
  }
  return out.str();
}

std::string resolveMapPath(const Scenario& s, const std::vector<std::string>& map_dirs) {
  const std::string file = errorFile(s);
  if (s.map.empty()) fail(file, "map", "must not be empty");
  const fs::path map(s.map);
  const fs::path scenario_dir = fs::path(s.source_path).parent_path();
  std::vector<std::string> tried;
  std::string found;
  const auto attempt = [&](const fs::path& candidate) {
    if (!found.empty()) return;
    const fs::path p = candidate.lexically_normal();
    tried.push_back(p.string());
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) found = p.string();
  };

  if (map.is_absolute()) {
    attempt(map);
  } else {
    attempt(scenario_dir / map);
    const std::string with_ext = s.map + ".yaml";
    attempt(scenario_dir / with_ext);
    for (const std::string& dir : map_dirs) {
      attempt(fs::path(dir) / with_ext);
      if (map.extension() == ".yaml" || map.extension() == ".yml") attempt(fs::path(dir) / map);
    }
  }
  if (!found.empty()) return found;
  std::string list;
  for (const std::string& t : tried) list += (list.empty() ? "" : ", ") + t;
  fail(file, "map",
       "cannot find map '" + s.map + "' (tried: " + list + ")" +
           (map_dirs.empty() && !map.is_absolute() ? "; no map directories given" : ""));
}

void validateAgainstMap(const Scenario& s, const OccupancyMap& m, double robot_radius, double goal_clearance) {
  const std::string file = errorFile(s);
  if (!std::isfinite(robot_radius) || robot_radius < 0.0) {
    fail(file, "robot_radius", "must be a finite number >= 0, got " + num(robot_radius));
  }
  if (!std::isfinite(goal_clearance) || goal_clearance < 0.0) {
    fail(file, "goal_clearance", "must be a finite number >= 0, got " + num(goal_clearance));
  }
  if (m.width <= 0 || m.height <= 0 || !(m.resolution > 0.0) ||
      m.data.size() != static_cast<size_t>(m.width) * m.height) {
    fail(m.yaml_path.empty() ? file : m.yaml_path, "map", "empty or inconsistent occupancy map");
  }
  checkScenario(s, file);

  const Point2D start{s.start.x, s.start.y};
  requireInside(m, start, file, "start");
  requireInside(m, s.goal, file, "goal");
  for (size_t i = 0; i < s.obstacles.size(); ++i) {
    requireInside(m, s.obstacles[i].center, file, idx("obstacles", i) + ".center");
  }
  requireClear(s, m, start, robot_radius, "robot radius", file, "start");
  requireNotInWall(m, s.goal, file, "goal");
  requireGoalOutsideLethalZone(m, s.goal, robot_radius, file);
  requireClear(s, m, s.goal, goal_clearance, "goal clearance", file, "goal");
  requireGoalClearOfObstacles(s, robot_radius, file);
  for (size_t i = 0; i < s.people.size(); ++i) {
    const PersonSpec& p = s.people[i];
    const std::string base = idx("people", i);
    if (p.recorded()) {
      for (size_t j = 0; j < p.trajectory.size(); ++j) {
        const TimedPoint& q = p.trajectory[j];
        requirePersonPlace(s, m, Point2D{q.x, q.y}, file, idx(base + ".trajectory", j));
      }
      continue;
    }
    requirePersonPlace(s, m, p.start, file, base + ".start");
    if (p.is_static) continue;  // waypoints of static people are ignored
    for (size_t j = 0; j < p.waypoints.size(); ++j) {
      requirePersonPlace(s, m, p.waypoints[j], file, idx(base + ".waypoints", j));
    }
  }
}

}  // namespace dln::scenario
