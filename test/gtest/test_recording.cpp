// Episode buffer (src/recording): stamps read from serialised bytes, filing rules, episode take.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "dln/recording/episode_buffer.hpp"

namespace rec = dln::recording;

namespace {

void putU32(std::vector<uint8_t>& b, size_t at, uint32_t v) {
  if (b.size() < at + 4) b.resize(at + 4, 0);
  std::memcpy(b.data() + at, &v, 4);
}

// A std_msgs/Header-first message: seq, then secs and nsecs.
std::vector<uint8_t> headerFirst(uint32_t seq, uint32_t secs, uint32_t nsecs) {
  std::vector<uint8_t> b(32, 0);
  putU32(b, 0, seq);
  putU32(b, 4, secs);
  putU32(b, 8, nsecs);
  return b;
}

constexpr int64_t kSec = 1000000000LL;

}  // namespace

TEST(Stamp, HeaderFirstTypesReadAfterTheSequenceNumber) {
  const auto b = headerFirst(77, 12, 500);
  for (const char* type : {"sensor_msgs/LaserScan", "nav_msgs/Odometry", "deep_local_nav/SimState", "nav_msgs/Path"})
    EXPECT_EQ(rec::stampFromSerialized(type, b.data(), b.size()), 12 * kSec + 500) << type;
}

TEST(Stamp, ClockIsTheFirstEightBytes) {
  std::vector<uint8_t> b;
  putU32(b, 0, 3);
  putU32(b, 4, 250000000);
  EXPECT_EQ(rec::stampFromSerialized("rosgraph_msgs/Clock", b.data(), b.size()), 3 * kSec + 250000000);
}

TEST(Stamp, ArraysUseTheFirstEntryAndNoneWhenEmpty) {
  std::vector<uint8_t> b;
  putU32(b, 0, 2);   // two transforms
  putU32(b, 4, 9);   // the first one's seq
  putU32(b, 8, 40);  // its stamp
  putU32(b, 12, 7);
  EXPECT_EQ(rec::stampFromSerialized("tf2_msgs/TFMessage", b.data(), b.size()), 40 * kSec + 7);
  std::vector<uint8_t> empty(4, 0);
  EXPECT_FALSE(rec::stampFromSerialized("tf2_msgs/TFMessage", empty.data(), empty.size()));
}

TEST(Stamp, CarriesStampMatchesTheTypesThatGiveOne) {
  EXPECT_TRUE(rec::carriesStamp("sensor_msgs/LaserScan"));
  EXPECT_TRUE(rec::carriesStamp("rosgraph_msgs/Clock"));
  EXPECT_TRUE(rec::carriesStamp("tf2_msgs/TFMessage"));
  EXPECT_FALSE(rec::carriesStamp("geometry_msgs/Twist"));
}

TEST(Stamp, UnstampedTypesAndTruncatedBytesGiveNone) {
  const auto b = headerFirst(1, 5, 0);
  EXPECT_FALSE(rec::stampFromSerialized("geometry_msgs/Twist", b.data(), b.size()));
  EXPECT_FALSE(rec::stampFromSerialized("sensor_msgs/LaserScan", b.data(), 10));  // cut inside the stamp
  EXPECT_FALSE(rec::stampFromSerialized("sensor_msgs/LaserScan", nullptr, 0));
}

TEST(EpisodeBuffer, UnstampedMessagesFollowTheLatestStampByOneMicrosecond) {
  rec::EpisodeBuffer<int> buf({"/map"});
  EXPECT_EQ(buf.add("/scan", 10 * kSec, 1), 10 * kSec);
  EXPECT_EQ(buf.add("/cmd_vel", std::nullopt, 2), 10 * kSec + rec::kNoStampStepNs);
  EXPECT_EQ(buf.add("/odom", 0, 3), 10 * kSec + rec::kNoStampStepNs);  // a zero stamp counts as none
  // an older stamp (a late message) does not move the latest back
  EXPECT_EQ(buf.add("/tracked_persons", 9 * kSec, 4), 9 * kSec);
  EXPECT_EQ(buf.add("/cmd_vel", std::nullopt, 5), 10 * kSec + rec::kNoStampStepNs);
}

TEST(EpisodeBuffer, TakeReturnsTheEpisodeInTimeOrderAndKeepsWhatCameLater) {
  rec::EpisodeBuffer<int> buf({"/map"});
  buf.add("/scan", 1 * kSec, 1);    // before the episode: dropped by take
  buf.add("/scan", 3 * kSec, 3);
  buf.add("/odom", 2 * kSec, 2);    // arrived late, sorts before 3
  buf.add("/odom", 3 * kSec, 4);    // same stamp as 3: arrival order kept
  buf.add("/scan", 9 * kSec, 9);    // after the episode: kept for the next
  EXPECT_EQ(buf.count("/scan", 2 * kSec, 5 * kSec), 1u);
  const auto episode = buf.take(2 * kSec, 5 * kSec);
  ASSERT_EQ(episode.size(), 3u);
  EXPECT_EQ(episode[0].payload, 2);
  EXPECT_EQ(episode[1].payload, 3);
  EXPECT_EQ(episode[2].payload, 4);
  EXPECT_EQ(buf.size(), 1u);
  EXPECT_EQ(buf.take(0, 10 * kSec).front().payload, 9);
  EXPECT_THROW(buf.take(5 * kSec, 4 * kSec), rec::RecordingError);
}

TEST(EpisodeBuffer, LatchedTopicsKeepTheirLatestMessageForEveryEpisode) {
  rec::EpisodeBuffer<int> buf({"/map", "/tf_static"});
  buf.add("/map", 1 * kSec, 1);
  buf.add("/map", 50 * kSec, 2);    // a newer map replaces the old one, and its stamp is not "latest"
  buf.add("/tf_static", 1 * kSec, 3);
  EXPECT_EQ(buf.latestNs(), 0);
  EXPECT_TRUE(buf.take(0, 100 * kSec).empty());
  const auto latched = buf.latched();
  ASSERT_EQ(latched.size(), 2u);
  EXPECT_EQ(latched[0].topic, "/map");
  EXPECT_EQ(latched[0].payload, 2);
  EXPECT_EQ(latched[1].payload, 3);
  EXPECT_EQ(buf.latched().size(), 2u);  // still there for the next episode
}

TEST(SecondsToNs, RoundsAndRefusesNegativeOrNonFinite) {
  EXPECT_EQ(rec::secondsToNs(0.05), 50000000);
  EXPECT_EQ(rec::secondsToNs(1200.0), 1200 * kSec);
  EXPECT_THROW(rec::secondsToNs(-1.0), rec::RecordingError);
  EXPECT_THROW(rec::secondsToNs(std::nan("")), rec::RecordingError);
}
