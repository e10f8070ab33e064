// episode_recorder_node: records the graph's topics in memory, raw (no deserialisation), and
// writes one bag per episode when asked (~record_episode, deep_local_nav/RecordEpisode).
//
// Used by the collection and evaluation workers and the rostest scenario checks, whose
// nodes live across episodes (docs/architecture.md): sim_node pauses between episodes, so an episode
// is exactly the messages filed between its STARTED and ENDED stamps (src/recording).
// It replaces an in-process Python recorder that cost the worker about 1.5 ms of CPU per
// tick (a thread wake-up and the GIL for each of ~14 messages), on a 2-core machine where
// the loop itself needs every core.
//
// Parameters: ~topics (space- or comma-separated; default: every topic an episode bag holds),
// ~latched (default "/map /tf_static": the latest one goes at the start of every bag),
// ~window (s of stamps kept when nobody asks for a bag; default 1200), ~timed_topics (default:
// /scan and /cmd_vel, those of them among ~topics): their arrival times are kept for
// ~arrival_times (deep_local_nav/ArrivalTimes), which scripts/bench loop reads instead of
// subscribing a probe of its own to the loop it measures.
#include <deep_local_nav/ArrivalTimes.h>
#include <deep_local_nav/RecordEpisode.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <topic_tools/shape_shifter.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <memory>
#include <mutex>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "dln/recording/episode_buffer.hpp"

namespace {

namespace rec = dln::recording;

const char* const kDefaultTopics =
    "/scan /odom /tf /tf_static /tracked_persons /global_plan /global_plan/sampled /global_plan/subgoal /global_plan/status /cmd_vel "
    "/sim/state /sim/episode /clock /map /local_plan /attention /deep_nav/markers /dagger/label /navstack/recovery";
const char* const kStateTopic = "/sim/state";

struct Recorded {
  topic_tools::ShapeShifter::ConstPtr msg;
  boost::shared_ptr<ros::M_string> connection_header;
};

std::vector<std::string> splitList(const std::string& text) {
  std::string s = text;
  for (char& c : s)
    if (c == ',') c = ' ';
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string t; in >> t;) out.push_back(t);
  return out;
}

ros::Time toRos(int64_t ns) {
  ros::Time t;
  t.fromNSec(static_cast<uint64_t>(ns));
  return t;
}

class EpisodeRecorderNode {
 public:
  EpisodeRecorderNode(ros::NodeHandle& nh, ros::NodeHandle& pnh)
      : buffer_(latchedTopics(pnh)), window_ns_(rec::secondsToNs(pnh.param("window", 1200.0))) {
    const auto topics = splitList(pnh.param<std::string>("topics", kDefaultTopics));
    if (topics.empty()) throw std::runtime_error("~topics is empty");
    // ~timed_topics given: each must be recorded; by default, whichever of /scan and /cmd_vel are
    std::string timed;
    const bool timed_given = pnh.getParam("timed_topics", timed);
    for (const auto& topic : splitList(timed_given ? timed : "/scan /cmd_vel")) {
      if (std::find(topics.begin(), topics.end(), topic) == topics.end()) {
        if (timed_given) throw std::runtime_error("~timed_topics: " + topic + " is not among ~topics");
        continue;
      }
      timed_index_[topic] = static_cast<uint32_t>(timed_topics_.size());
      timed_topics_.push_back(topic);
    }
    for (const auto& topic : topics) {
      ros::SubscribeOptions ops;
      ops.template initByFullCallbackType<const ros::MessageEvent<topic_tools::ShapeShifter const>&>(
          topic, 2000, [this, topic](const ros::MessageEvent<topic_tools::ShapeShifter const>& e) { onMessage(topic, e); });
      ops.transport_hints = ros::TransportHints().tcpNoDelay();
      subs_.push_back(nh.subscribe(ops));
    }
    // The service waits for the episode's last messages: it runs on its own queue and
    // thread, so that the subscriptions (global queue, main thread) keep being served.
    service_nh_ = pnh;
    service_nh_.setCallbackQueue(&service_queue_);
    service_ = service_nh_.advertiseService("record_episode", &EpisodeRecorderNode::onRecord, this);
    arrivals_service_ = service_nh_.advertiseService("arrival_times", &EpisodeRecorderNode::onArrivals, this);
    spinner_ = std::make_unique<ros::AsyncSpinner>(1, &service_queue_);
    spinner_->start();
    ROS_INFO("episode_recorder: %zu topics", topics.size());
  }

 private:
  static std::set<std::string> latchedTopics(ros::NodeHandle& pnh) {
    const auto list = splitList(pnh.param<std::string>("latched", "/map /tf_static"));
    return std::set<std::string>(list.begin(), list.end());
  }

  void onMessage(const std::string& topic, const ros::MessageEvent<topic_tools::ShapeShifter const>& event) {
    const auto timed = timed_index_.find(topic);
    if (timed != timed_index_.end()) {
      const double now = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
      std::lock_guard<std::mutex> lock(arrivals_mutex_);
      if (arrival_times_.size() >= kMaxArrivals) {   // nobody reads them: keep the newest half
        arrival_times_.erase(arrival_times_.begin(), arrival_times_.begin() + kMaxArrivals / 2);
        arrival_topics_.erase(arrival_topics_.begin(), arrival_topics_.begin() + kMaxArrivals / 2);
      }
      arrival_times_.push_back(now);
      arrival_topics_.push_back(timed->second);
    }
    const auto& msg = event.getConstMessage();
    std::optional<int64_t> stamp;
    if (rec::carriesStamp(msg->getDataType())) {
      // the first bytes hold the stamp; ShapeShifter only writes whole messages
      scratch_.resize(msg->size());
      ros::serialization::OStream out(scratch_.data(), static_cast<uint32_t>(scratch_.size()));
      msg->write(out);
      stamp = rec::stampFromSerialized(msg->getDataType(), scratch_.data(), scratch_.size());
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      buffer_.add(topic, stamp, Recorded{msg, event.getConnectionHeaderPtr()});
      if (buffer_.size() > prune_at_) {  // nobody asked for a bag for a long time: bound the memory
        buffer_.take(0, std::max<int64_t>(0, buffer_.latestNs() - window_ns_));
        prune_at_ = std::max<size_t>(100000, 2 * buffer_.size());
      }
    }
    if (topic == kStateTopic) arrived_.notify_all();
  }

  bool onArrivals(deep_local_nav::ArrivalTimes::Request& req, deep_local_nav::ArrivalTimes::Response& res) {
    std::lock_guard<std::mutex> lock(arrivals_mutex_);
    res.topics = timed_topics_;
    res.topic_index = arrival_topics_;
    res.times = arrival_times_;
    if (req.clear) {
      arrival_topics_.clear();
      arrival_times_.clear();
    }
    return true;
  }

  bool onRecord(deep_local_nav::RecordEpisode::Request& req, deep_local_nav::RecordEpisode::Response& res) {
    const int64_t start = static_cast<int64_t>(req.start.toNSec());
    const int64_t end = static_cast<int64_t>(req.end.toNSec());
    if (end < start || req.bag.empty() || !(req.grace >= 0.0) || !(req.extend >= 0.0) || !(req.wait_timeout >= 0.0)) {
      res.ok = false;
      res.message = "record_episode: needs end >= start, a bag path and non-negative wait_timeout, grace, extend";
      return true;
    }
    rosbag::CompressionType compression = rosbag::compression::Uncompressed;
    if (req.compression == "lz4") compression = rosbag::compression::LZ4;
    else if (req.compression == "bz2") compression = rosbag::compression::BZ2;
    else if (!req.compression.empty() && req.compression != "none") {
      res.ok = false;
      res.message = "record_episode: compression '" + req.compression + "' (expected none, lz4 or bz2)";
      return true;
    }
    std::vector<rec::EpisodeBuffer<Recorded>::Entry> messages, latched;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      const bool complete = arrived_.wait_for(lock, std::chrono::duration<double>(req.wait_timeout), [&] {
        return buffer_.count(kStateTopic, start, end) >= req.min_states;
      });
      if (!complete) {
        res.ok = false;
        res.message = "record_episode: " + std::to_string(buffer_.count(kStateTopic, start, end)) + " of " +
                      std::to_string(req.min_states) + " " + kStateTopic + " messages arrived within " +
                      std::to_string(req.wait_timeout) + " s";
        return true;
      }
    }
    ros::WallDuration(req.grace).sleep();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      messages = buffer_.take(start, end + rec::secondsToNs(req.extend));
      latched = buffer_.latched();
    }
    const std::string tmp = req.bag + ".tmp";
    try {
      rosbag::Bag bag;
      bag.open(tmp, rosbag::bagmode::Write);
      bag.setCompression(compression);
      const ros::Time first = messages.empty() ? ros::TIME_MIN : toRos(messages.front().time_ns);
      for (const auto& e : latched) bag.write(e.topic, first, *e.payload.msg, e.payload.connection_header);
      for (const auto& e : messages) bag.write(e.topic, toRos(e.time_ns), *e.payload.msg, e.payload.connection_header);
      bag.close();
    } catch (const std::exception& e) {
      std::remove(tmp.c_str());
      res.ok = false;
      res.message = std::string("record_episode: cannot write ") + req.bag + ": " + e.what();
      return true;
    }
    if (std::rename(tmp.c_str(), req.bag.c_str()) != 0) {
      res.ok = false;
      res.message = "record_episode: cannot rename " + tmp + " to " + req.bag;
      return true;
    }
    res.ok = true;
    res.messages = static_cast<uint32_t>(messages.size() + latched.size());
    std::error_code size_error;
    res.bytes = static_cast<uint64_t>(std::filesystem::file_size(req.bag, size_error));
    if (size_error) res.bytes = 0;
    res.message = "wrote " + std::to_string(res.messages) + " messages to " + req.bag;
    return true;
  }

  static constexpr size_t kMaxArrivals = 200000;
  std::vector<std::string> timed_topics_;
  std::map<std::string, uint32_t> timed_index_;
  std::mutex arrivals_mutex_;
  std::vector<uint32_t> arrival_topics_;
  std::vector<double> arrival_times_;
  std::mutex mutex_;
  std::condition_variable arrived_;
  rec::EpisodeBuffer<Recorded> buffer_;
  int64_t window_ns_;
  size_t prune_at_ = 100000;
  std::vector<uint8_t> scratch_;
  std::vector<ros::Subscriber> subs_;
  ros::NodeHandle service_nh_;
  ros::CallbackQueue service_queue_;
  ros::ServiceServer service_, arrivals_service_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "episode_recorder");
  ros::NodeHandle nh, pnh("~");
  try {
    EpisodeRecorderNode node(nh, pnh);
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("episode_recorder: %s", e.what());
    return 1;
  }
  return 0;
}
