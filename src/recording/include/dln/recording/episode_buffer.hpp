// Episode buffer: the messages of a running ROS graph, filed by their own time, so that an
// episode is exactly the messages between its STARTED and ENDED stamps (docs/architecture.md).
//
// ROS-free: the payload is a template parameter (the node stores topic_tools::ShapeShifter
// pointers) and times are nanoseconds. The rules match what the referee and the bag readers
// expect:
// - a message is filed at its own stamp (header stamp, clock value, first transform's stamp:
//   see stampFromSerialized);
// - one without a stamp (cmd_vel), or with a zero stamp, at the latest stamp seen + 1 us, so
//   that a command sorts right after the tick it answers;
// - latched topics (map, tf_static) are kept apart, latest only, and go at the start of
//   every episode.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace dln::recording {

constexpr int64_t kNoStampStepNs = 1000;  // 1 us

class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The message's own time in ns from its serialised bytes, or nullopt when the type carries
// none (or the bytes are too short). Knows std_msgs/Header-first types by name, the clock,
// and arrays of stamped entries (tf2_msgs/TFMessage, visualization_msgs/MarkerArray).
std::optional<int64_t> stampFromSerialized(const std::string& type, const uint8_t* data, size_t size);

// Whether stampFromSerialized can find a stamp in messages of `type` at all (a recorder
// need not copy out the bytes of one that cannot have any, e.g. geometry_msgs/Twist).
bool carriesStamp(const std::string& type);

// "sec.nsec" -> ns; throws RecordingError on a negative or non-finite value.
int64_t secondsToNs(double seconds);

template <typename Payload>
class EpisodeBuffer {
 public:
  struct Entry {
    int64_t time_ns;
    std::string topic;
    Payload payload;
  };

  explicit EpisodeBuffer(std::set<std::string> latched_topics) : latched_topics_(std::move(latched_topics)) {}

  // Files one message; `own_time_ns` from stampFromSerialized. Returns the time it was filed at.
  int64_t add(const std::string& topic, std::optional<int64_t> own_time_ns, Payload payload) {
    int64_t t;
    if (!own_time_ns || *own_time_ns == 0) {
      t = latest_ns_ + kNoStampStepNs;
    } else {
      t = *own_time_ns;
      if (t > latest_ns_ && !latched_topics_.count(topic)) latest_ns_ = t;
    }
    if (latched_topics_.count(topic)) {
      for (auto& e : latched_)
        if (e.topic == topic) {
          e = Entry{t, topic, std::move(payload)};
          return t;
        }
      latched_.push_back(Entry{t, topic, std::move(payload)});
    } else {
      buffer_.push_back(Entry{t, topic, std::move(payload)});
    }
    return t;
  }

  size_t count(const std::string& topic, int64_t start_ns, int64_t end_ns) const {
    return static_cast<size_t>(std::count_if(buffer_.begin(), buffer_.end(), [&](const Entry& e) {
      return e.topic == topic && e.time_ns >= start_ns && e.time_ns <= end_ns;
    }));
  }

  // Removes and returns the messages in [start, end], in time order (arrival order among
  // equal times), and drops every older one: the buffer keeps only what came after `end`.
  std::vector<Entry> take(int64_t start_ns, int64_t end_ns) {
    if (end_ns < start_ns) throw RecordingError("take: end before start");
    std::vector<Entry> mine, later;
    for (auto& e : buffer_) {
      if (e.time_ns > end_ns) later.push_back(std::move(e));
      else if (e.time_ns >= start_ns) mine.push_back(std::move(e));
    }
    buffer_ = std::move(later);
    std::stable_sort(mine.begin(), mine.end(), [](const Entry& a, const Entry& b) { return a.time_ns < b.time_ns; });
    return mine;
  }

  // The latest message of every latched topic, by topic name.
  std::vector<Entry> latched() const {
    std::vector<Entry> out = latched_;
    std::sort(out.begin(), out.end(), [](const Entry& a, const Entry& b) { return a.topic < b.topic; });
    return out;
  }

  size_t size() const { return buffer_.size(); }
  int64_t latestNs() const { return latest_ns_; }

 private:
  std::set<std::string> latched_topics_;
  std::vector<Entry> buffer_;
  std::vector<Entry> latched_;
  int64_t latest_ns_ = 0;
};

}  // namespace dln::recording
