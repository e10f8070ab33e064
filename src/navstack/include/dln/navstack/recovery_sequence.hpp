// The no-progress recovery as a bounded sequence of behaviours, in the manner of nav2's
// behaviour tree (clear the costmap, back up, spin, wait), one behaviour a trigger.
//
// Each time the no-progress watch fires, the next behaviour of the sequence runs; the
// sequence starts over from its first after its last, and from its first again once the
// robot makes progress (DwaPlanner calls progress()). A behaviour that cannot start (no free
// space behind the robot for a back-up, none around it for a spin, re-planning not allowed
// yet) gives its reason and the next one is tried in the same call; when none can start the
// robot stops. Behaviours:
//   escape  re-plan (when allowed) and the rotate / back-up choice of dwa.hpp (the default,
//           and the only behaviour before version 0.14)
//   replan  a Dijkstra path on the static map and the lidar's marks (the DWA's re-plan)
//   clear   forget the costmap's lidar marks (the node clears them; the next scan marks again)
//   backup  back up backup_distance, padded footprint, else the bare one
//   spin    rotate recovery_rotate_angle toward the local goal, else the other way
//   wait    stand still for recovery_wait (people move on)
#pragma once

#include <string>
#include <vector>

namespace dln::navstack {

enum class RecoveryBehaviour { Escape, Replan, Clear, BackUp, Spin, Wait };

const char* behaviourName(RecoveryBehaviour b);
// Comma-separated names ("escape,clear,backup"); throws ConfigError naming an unknown or empty
// name and the known ones.
std::vector<RecoveryBehaviour> parseRecoverySequence(const std::string& text);

class RecoverySequence {
 public:
  explicit RecoverySequence(std::vector<RecoveryBehaviour> behaviours);  // throws ConfigError when empty
  // The behaviour to try now; each call moves on to the next (wrapping round).
  RecoveryBehaviour next();
  void progress() { index_ = 0; }  // the robot got on: start from the first again
  size_t size() const { return behaviours_.size(); }

 private:
  std::vector<RecoveryBehaviour> behaviours_;
  size_t index_ = 0;
};

}  // namespace dln::navstack
