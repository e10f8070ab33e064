#include "dln/recording/episode_buffer.hpp"

#include <cmath>
#include <cstring>
#include <set>

namespace dln::recording {
namespace {

// Types whose serialisation starts with a std_msgs/Header (uint32 seq, then the stamp).
const std::set<std::string>& headerFirstTypes() {
  static const std::set<std::string> types = {
      "sensor_msgs/LaserScan", "nav_msgs/Odometry", "nav_msgs/Path", "nav_msgs/OccupancyGrid",
      "geometry_msgs/PoseStamped", "deep_local_nav/TrackedPersons", "deep_local_nav/SimState",
      "deep_local_nav/PlannerStatus", "deep_local_nav/EpisodeEvent", "deep_local_nav/Attention"};
  return types;
}

// uint32 count, then the first entry's Header.
const std::set<std::string>& arrayOfStampedTypes() {
  static const std::set<std::string> types = {"tf2_msgs/TFMessage", "visualization_msgs/MarkerArray"};
  return types;
}

uint32_t readU32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, sizeof v);  // ROS serialisation is little-endian, as is every target here
  return v;
}

std::optional<int64_t> stampAt(const uint8_t* data, size_t size, size_t offset) {
  if (size < offset + 8) return std::nullopt;
  return static_cast<int64_t>(readU32(data + offset)) * 1000000000LL + readU32(data + offset + 4);
}

}  // namespace

bool carriesStamp(const std::string& type) {
  return headerFirstTypes().count(type) || type == "rosgraph_msgs/Clock" || arrayOfStampedTypes().count(type);
}

std::optional<int64_t> stampFromSerialized(const std::string& type, const uint8_t* data, size_t size) {
  if (data == nullptr) return std::nullopt;
  if (headerFirstTypes().count(type)) return stampAt(data, size, 4);
  if (type == "rosgraph_msgs/Clock") return stampAt(data, size, 0);
  if (arrayOfStampedTypes().count(type)) {
    if (size < 4 || readU32(data) == 0) return std::nullopt;
    return stampAt(data, size, 8);
  }
  return std::nullopt;
}

int64_t secondsToNs(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0.0) throw RecordingError("time must be finite and >= 0");
  return static_cast<int64_t>(std::llround(seconds * 1e9));
}

}  // namespace dln::recording
