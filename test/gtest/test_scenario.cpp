// Tests for src/scenario: map loading, scenario schema, writing, map lookup, validation.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "dln/planning/cost_grid.hpp"
#include "dln/robot_description.hpp"
#include "dln/scenario/scenario.hpp"

namespace fs = std::filesystem;
using namespace dln::scenario;

namespace {

class Files : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("dln_scenario_" + std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  std::string path(const std::string& rel) const { return (dir_ / rel).string(); }

  std::string write(const std::string& rel, const std::string& text) const {
    const fs::path p = dir_ / rel;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p.string();
  }

  std::string writeImage(const std::string& rel, const cv::Mat& img) const {
    const fs::path p = dir_ / rel;
    fs::create_directories(p.parent_path());
    EXPECT_TRUE(cv::imwrite(p.string(), img));
    return p.string();
  }

  // A map YAML next to `image`; `extra` is appended verbatim.
  std::string writeMapYaml(const std::string& rel, const std::string& image, double res = 0.05,
                           const std::string& origin = "[0.0, 0.0, 0.0]", const std::string& extra = "",
                           double occ = 0.65, double free = 0.196) const {
    return write(rel, "image: " + image + "\nresolution: " + std::to_string(res) + "\norigin: " + origin +
                          "\nnegate: 0\noccupied_thresh: " + std::to_string(occ) +
                          "\nfree_thresh: " + std::to_string(free) + "\n" + extra);
  }

  fs::path dir_;
};

// Runs f, expects a ScenarioError with the given field whose what() is
// "<file>: <field>: ..." on one line and contains `needle`.
void expectError(const std::function<void()>& f, const std::string& field, const std::string& needle = "") {
  try {
    f();
    ADD_FAILURE() << "no ScenarioError, expected field '" << field << "'";
  } catch (const ScenarioError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.field(), field) << what;
    EXPECT_NE(what.find(e.file() + ": " + field + ": "), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    if (!needle.empty()) {
      EXPECT_NE(what.find(needle), std::string::npos) << what;
    }
  }
}

const char* kFullExample = R"(
name: E4_train_00017
suite: E4
map: foyer
seed: 17
time_limit: 120.5
start: [1.0, 2.0, 0.5]
goal: [8.0, -3.25]
obstacles:
  - type: box
    center: [3.0, 4.0]
    size: [0.6, 0.7, 0.75]
    yaw: 0.3
  - type: cylinder
    center: [5.0, 1.0]
    radius: 0.3
    height: 0.7
people:
  - start: [2.0, 2.0]
    static: true
    group: 0
  - start: [4.0, 4.0]
    waypoints: [[5.0, 5.0], [6.0, 4.5]]
    speed: 1.2
    loop: true
)";

// Minimal valid body; tests add or replace lines.
std::string minimal(const std::string& extra = "") {
  return "map: foyer\nseed: 1\nstart: [0, 0, 0]\ngoal: [1, 1]\n" + extra;
}

void expectSameScenario(const Scenario& a, const Scenario& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.suite, b.suite);
  EXPECT_EQ(a.map, b.map);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.time_limit, b.time_limit);
  EXPECT_EQ(a.start.x, b.start.x);
  EXPECT_EQ(a.start.y, b.start.y);
  EXPECT_EQ(a.start.yaw, b.start.yaw);
  EXPECT_EQ(a.goal.x, b.goal.x);
  EXPECT_EQ(a.goal.y, b.goal.y);
  ASSERT_EQ(a.obstacles.size(), b.obstacles.size());
  for (size_t i = 0; i < a.obstacles.size(); ++i) {
    const Obstacle& o = a.obstacles[i];
    const Obstacle& p = b.obstacles[i];
    EXPECT_EQ(o.shape, p.shape) << i;
    EXPECT_EQ(o.center.x, p.center.x) << i;
    EXPECT_EQ(o.center.y, p.center.y) << i;
    EXPECT_EQ(o.height, p.height) << i;
    if (o.shape == ObstacleShape::Box) {
      EXPECT_EQ(o.yaw, p.yaw) << i;
      EXPECT_EQ(o.size_x, p.size_x) << i;
      EXPECT_EQ(o.size_y, p.size_y) << i;
    } else {
      EXPECT_EQ(o.radius, p.radius) << i;
    }
  }
  ASSERT_EQ(a.people.size(), b.people.size());
  for (size_t i = 0; i < a.people.size(); ++i) {
    const PersonSpec& p = a.people[i];
    const PersonSpec& q = b.people[i];
    EXPECT_EQ(p.start.x, q.start.x) << i;
    EXPECT_EQ(p.start.y, q.start.y) << i;
    EXPECT_EQ(p.speed, q.speed) << i;
    EXPECT_EQ(p.is_static, q.is_static) << i;
    EXPECT_EQ(p.loop, q.loop) << i;
    EXPECT_EQ(p.group, q.group) << i;
    ASSERT_EQ(p.waypoints.size(), q.waypoints.size()) << i;
    for (size_t j = 0; j < p.waypoints.size(); ++j) {
      EXPECT_EQ(p.waypoints[j].x, q.waypoints[j].x);
      EXPECT_EQ(p.waypoints[j].y, q.waypoints[j].y);
    }
    ASSERT_EQ(p.trajectory.size(), q.trajectory.size()) << i;
    for (size_t j = 0; j < p.trajectory.size(); ++j) {
      EXPECT_EQ(p.trajectory[j].t, q.trajectory[j].t);
      EXPECT_EQ(p.trajectory[j].x, q.trajectory[j].x);
      EXPECT_EQ(p.trajectory[j].y, q.trajectory[j].y);
    }
  }
  EXPECT_EQ(a.recorded_mode, b.recorded_mode);
}

}  // namespace

// ------------------------------------------------------------------------- maps

TEST_F(Files, MapThresholdsAndVerticalFlip) {
  // 4 wide, 3 tall. Image row 0 is the top of the picture.
  cv::Mat img(3, 4, CV_8UC1, cv::Scalar(254));
  img.at<uint8_t>(0, 0) = 0;    // top-left: black -> occupied
  img.at<uint8_t>(2, 3) = 205;  // bottom-right: p = 0.196.. -> unknown
  img.at<uint8_t>(1, 1) = 50;   // p = 0.80 -> occupied
  writeImage("maps/m.pgm", img);
  const OccupancyMap m = loadMap(writeMapYaml("maps/m.yaml", "m.pgm", 0.1));
  ASSERT_EQ(m.width, 4);
  ASSERT_EQ(m.height, 3);
  ASSERT_EQ(m.data.size(), 12u);
  EXPECT_DOUBLE_EQ(m.resolution, 0.1);
  EXPECT_EQ(fs::path(m.image_path), (dir_ / "maps/m.pgm").lexically_normal());
  EXPECT_EQ(m.at(0, 2), OccupancyMap::kOccupied);  // top-left pixel = highest row
  EXPECT_EQ(m.at(0, 0), OccupancyMap::kFree);
  EXPECT_EQ(m.at(3, 0), OccupancyMap::kUnknown);   // bottom-right pixel = row 0
  EXPECT_EQ(m.at(3, 2), OccupancyMap::kFree);
  EXPECT_EQ(m.at(1, 1), OccupancyMap::kOccupied);  // middle row stays the middle row
  int occupied = 0;
  int unknown = 0;
  for (int8_t v : m.data) {
    occupied += v == OccupancyMap::kOccupied;
    unknown += v == OccupancyMap::kUnknown;
  }
  EXPECT_EQ(occupied, 2);
  EXPECT_EQ(unknown, 1);
  // World queries agree with the flip: the top-left pixel covers x in [0, 0.1), y in [0.2, 0.3).
  EXPECT_TRUE(m.blockedWorld(0.05, 0.25));
  EXPECT_FALSE(m.blockedWorld(0.05, 0.05));
}

TEST_F(Files, MapCustomThresholdsAndNegate) {
  cv::Mat img(1, 3, CV_8UC1);
  img.at<uint8_t>(0, 0) = 0;
  img.at<uint8_t>(0, 1) = 50;   // p = 0.804
  img.at<uint8_t>(0, 2) = 255;
  writeImage("m.pgm", img);
  const OccupancyMap strict = loadMap(writeMapYaml("strict.yaml", "m.pgm", 0.05, "[0, 0, 0]", "", 0.9, 0.1));
  EXPECT_EQ(strict.at(0, 0), OccupancyMap::kOccupied);
  EXPECT_EQ(strict.at(1, 0), OccupancyMap::kUnknown);  // 0.804 is between 0.1 and 0.9
  EXPECT_EQ(strict.at(2, 0), OccupancyMap::kFree);

  write("neg.yaml", "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 1\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n");
  const OccupancyMap neg = loadMap(path("neg.yaml"));
  EXPECT_EQ(neg.at(0, 0), OccupancyMap::kFree);      // black is free when negated
  EXPECT_EQ(neg.at(1, 0), OccupancyMap::kUnknown);   // p = 50/255 = 0.196.. is not < 0.196
  EXPECT_EQ(neg.at(2, 0), OccupancyMap::kOccupied);  // white is occupied
}

TEST_F(Files, MapThresholdsAreStrict) {
  // p = 204/255 = 0.8 and p = 51/255 = 0.2 exactly: equal to a threshold means unknown.
  cv::Mat img(1, 4, CV_8UC1);
  img.at<uint8_t>(0, 0) = 50;   // p = 0.804 -> occupied
  img.at<uint8_t>(0, 1) = 51;   // p = 0.8 = occupied_thresh -> unknown
  img.at<uint8_t>(0, 2) = 204;  // p = 0.2 = free_thresh -> unknown
  img.at<uint8_t>(0, 3) = 205;  // p = 0.196 -> free
  writeImage("m.pgm", img);
  write("m.yaml", "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                  "occupied_thresh: 0.8\nfree_thresh: 0.2\n");
  const OccupancyMap m = loadMap(path("m.yaml"));
  EXPECT_EQ(m.at(0, 0), OccupancyMap::kOccupied);
  EXPECT_EQ(m.at(1, 0), OccupancyMap::kUnknown);
  EXPECT_EQ(m.at(2, 0), OccupancyMap::kUnknown);
  EXPECT_EQ(m.at(3, 0), OccupancyMap::kFree);
}

TEST_F(Files, MapColourImageAndAbsolutePath) {
  cv::Mat img(2, 2, CV_8UC3, cv::Scalar(255, 255, 255));
  img.at<cv::Vec3b>(0, 1) = cv::Vec3b(0, 0, 30);  // mean 10 -> occupied
  const std::string png = writeImage("img/colour.png", img);
  const OccupancyMap m = loadMap(writeMapYaml("elsewhere/m.yaml", png));
  EXPECT_EQ(m.at(1, 1), OccupancyMap::kOccupied);
  EXPECT_EQ(m.at(0, 1), OccupancyMap::kFree);
  EXPECT_EQ(m.at(1, 0), OccupancyMap::kFree);
}

TEST_F(Files, MapWorldCellRoundTripWithOrigin) {
  writeImage("m.pgm", cv::Mat(7, 5, CV_8UC1, cv::Scalar(254)));
  const OccupancyMap m = loadMap(writeMapYaml("m.yaml", "m.pgm", 0.1, "[-3.2, 1.5, 0.0]"));
  ASSERT_EQ(m.width, 5);
  ASSERT_EQ(m.height, 7);
  EXPECT_DOUBLE_EQ(m.origin_x, -3.2);
  EXPECT_DOUBLE_EQ(m.origin_y, 1.5);
  for (int r = 0; r < m.height; ++r) {
    for (int c = 0; c < m.width; ++c) {
      const Point2D p = m.cellCenter(c, r);
      int cc = -1;
      int rr = -1;
      ASSERT_TRUE(m.worldToCell(p.x, p.y, &cc, &rr));
      EXPECT_EQ(cc, c);
      EXPECT_EQ(rr, r);
      EXPECT_TRUE(m.containsWorld(p.x, p.y));
    }
  }
  const Point2D c00 = m.cellCenter(0, 0);
  EXPECT_NEAR(c00.x, -3.15, 1e-12);
  EXPECT_NEAR(c00.y, 1.55, 1e-12);
  int c = 0;
  int r = 0;
  EXPECT_TRUE(m.worldToCell(-3.2 + 0.001, 1.5 + 0.001, &c, &r));
  EXPECT_EQ(c, 0);
  EXPECT_EQ(r, 0);
  EXPECT_FALSE(m.worldToCell(-3.201, 2.0, &c, &r));
  EXPECT_FALSE(m.worldToCell(-3.0, 1.499, &c, &r));
  EXPECT_FALSE(m.containsWorld(-3.2 + 0.5 + 0.001, 2.0));
  EXPECT_FALSE(m.containsWorld(-3.0, 1.5 + 0.7 + 0.001));
  EXPECT_FALSE(m.containsWorld(std::nan(""), 2.0));
  EXPECT_TRUE(m.blockedWorld(100.0, 2.0));  // outside = blocked
  EXPECT_FALSE(m.blockedWorld(-3.0, 2.0));
}

TEST_F(Files, MapMissingImageNamesImageField) {
  const std::string yaml = writeMapYaml("maps/m.yaml", "nothere.pgm");
  try {
    loadMap(yaml);
    FAIL() << "expected ScenarioError";
  } catch (const ScenarioError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.field(), "image");
    EXPECT_EQ(e.file(), yaml);
    EXPECT_EQ(what.rfind(yaml + ": image: ", 0), 0u) << what;
    EXPECT_NE(what.find((dir_ / "maps/nothere.pgm").lexically_normal().string()), std::string::npos) << what;
  }
}

TEST_F(Files, MapFieldErrors) {
  writeImage("m.pgm", cv::Mat(2, 2, CV_8UC1, cv::Scalar(254)));
  expectError([&] { loadMap(writeMapYaml("a.yaml", "m.pgm", 0.05, "[0, 0, 0]", "mode: scale\n")); }, "mode",
              "scale");
  expectError([&] { loadMap(writeMapYaml("b.yaml", "m.pgm", 0.05, "[0, 0, 0.5]")); }, "origin", "yaw");
  expectError([&] { loadMap(writeMapYaml("c.yaml", "m.pgm", 0.05, "[0, 0]")); }, "origin");
  expectError([&] { loadMap(writeMapYaml("d.yaml", "m.pgm", 0.0)); }, "resolution");
  expectError([&] { loadMap(writeMapYaml("e.yaml", "m.pgm", 0.05, "[0, 0, 0]", "colour: red\n")); }, "colour",
              "unknown field");
  expectError([&] { loadMap(write("f.yaml", "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")); },
              "occupied_thresh", "missing");
  expectError([&] { loadMap(path("none.yaml")); }, "file");
  write("g.pgm", "this is not an image");
  expectError([&] { loadMap(writeMapYaml("g.yaml", "g.pgm")); }, "image");
}

// ------------------------------------------------------------------------- scenario schema

TEST(ScenarioParse, FullExample) {
  const Scenario s = parseScenario(kFullExample, "suites/E4/x.yaml");
  EXPECT_EQ(s.source_path, "suites/E4/x.yaml");
  EXPECT_EQ(s.name, "E4_train_00017");
  EXPECT_EQ(s.suite, "E4");
  EXPECT_EQ(s.map, "foyer");
  EXPECT_EQ(s.seed, 17u);
  EXPECT_DOUBLE_EQ(s.time_limit, 120.5);
  EXPECT_DOUBLE_EQ(s.start.x, 1.0);
  EXPECT_DOUBLE_EQ(s.start.y, 2.0);
  EXPECT_DOUBLE_EQ(s.start.yaw, 0.5);
  EXPECT_DOUBLE_EQ(s.goal.x, 8.0);
  EXPECT_DOUBLE_EQ(s.goal.y, -3.25);
  ASSERT_EQ(s.obstacles.size(), 2u);
  EXPECT_EQ(s.obstacles[0].shape, ObstacleShape::Box);
  EXPECT_DOUBLE_EQ(s.obstacles[0].center.x, 3.0);
  EXPECT_DOUBLE_EQ(s.obstacles[0].center.y, 4.0);
  EXPECT_DOUBLE_EQ(s.obstacles[0].size_x, 0.6);
  EXPECT_DOUBLE_EQ(s.obstacles[0].size_y, 0.7);
  EXPECT_DOUBLE_EQ(s.obstacles[0].height, 0.75);
  EXPECT_DOUBLE_EQ(s.obstacles[0].yaw, 0.3);
  EXPECT_EQ(s.obstacles[1].shape, ObstacleShape::Cylinder);
  EXPECT_DOUBLE_EQ(s.obstacles[1].radius, 0.3);
  EXPECT_DOUBLE_EQ(s.obstacles[1].height, 0.7);
  ASSERT_EQ(s.people.size(), 2u);
  EXPECT_TRUE(s.people[0].is_static);
  EXPECT_EQ(s.people[0].group, 0);
  EXPECT_TRUE(s.people[0].waypoints.empty());
  EXPECT_FALSE(s.people[1].is_static);
  EXPECT_EQ(s.people[1].group, -1);
  ASSERT_EQ(s.people[1].waypoints.size(), 2u);
  EXPECT_DOUBLE_EQ(s.people[1].waypoints[1].x, 6.0);
  EXPECT_DOUBLE_EQ(s.people[1].waypoints[1].y, 4.5);
  EXPECT_DOUBLE_EQ(s.people[1].speed, 1.2);
  EXPECT_TRUE(s.people[1].loop);
}

TEST(ScenarioParse, Defaults) {
  const Scenario s = parseScenario(minimal("people:\n  - start: [1, 2]\n    waypoints: [[3, 4]]\n"
                                           "obstacles:\n  - {type: box, center: [2, 2], size: [1, 1, 1]}\n"),
                                   "/some/dir/E1_00003.yaml");
  EXPECT_EQ(s.name, "E1_00003");
  EXPECT_EQ(s.suite, "");
  EXPECT_DOUBLE_EQ(s.time_limit, 90.0);
  ASSERT_EQ(s.people.size(), 1u);
  EXPECT_FALSE(s.people[0].is_static);
  EXPECT_FALSE(s.people[0].loop);
  EXPECT_EQ(s.people[0].speed, 0.0);
  EXPECT_EQ(s.people[0].group, -1);
  ASSERT_EQ(s.obstacles.size(), 1u);
  EXPECT_EQ(s.obstacles[0].yaw, 0.0);
  // Static people may carry (ignored) waypoints.
  const Scenario t = parseScenario(minimal("people:\n  - {start: [1, 2], static: true, waypoints: [[3, 4]]}\n"), "t");
  EXPECT_TRUE(t.people[0].is_static);
}

TEST(ScenarioParse, DocumentedExampleParses) {
  // The example in docs/scenarios.md stays valid.
  std::ifstream in(std::string(DLN_SOURCE_DIR) + "/docs/scenarios.md");
  ASSERT_TRUE(in) << "docs/scenarios.md";
  std::string line;
  std::string yaml;
  bool in_example = false;
  bool in_block = false;
  while (std::getline(in, line)) {
    if (line == "## Example") in_example = true;
    if (in_example && line == "```yaml") {
      in_block = true;
    } else if (in_block && line == "```") {
      break;
    } else if (in_block) {
      yaml += line + "\n";
    }
  }
  ASSERT_FALSE(yaml.empty());
  const Scenario s = parseScenario(yaml, "SCENARIO.md");
  EXPECT_EQ(s.name, "E4_train_00017");
  EXPECT_EQ(s.obstacles.size(), 2u);
  EXPECT_EQ(s.people.size(), 3u);
}

TEST_F(Files, LoadScenarioFromFile) {
  const std::string file = write("suite/abc.yaml", minimal());
  const Scenario s = loadScenario(file);
  EXPECT_EQ(s.source_path, file);
  EXPECT_EQ(s.name, "abc");
  expectError([&] { loadScenario(path("suite/missing.yaml")); }, "file");
}

TEST(ScenarioParse, EachErrorNamesItsField) {
  struct Case {
    std::string yaml;
    std::string field;
    std::string needle;
  };
  const std::string obst3 =
      "obstacles:\n"
      "  - {type: box, center: [0, 0], size: [1, 1, 1]}\n"
      "  - {type: cylinder, center: [0, 0], radius: 0.3, height: 1}\n"
      "  - {type: box, center: [0, 0], size: [1, 1, 1], colour: red}\n";
  const std::vector<Case> cases = {
      {minimal("colour: red\n"), "colour", "unknown field"},
      {minimal(obst3), "obstacles[2].colour", "unknown field"},
      {"map: foyer\nseed: 1\nstart: [0, 0, 0]\n", "goal", "missing"},
      {"seed: 1\nstart: [0, 0, 0]\ngoal: [1, 1]\n", "map", "missing"},
      {"map: foyer\nseed: 1\nstart: [0, 0]\ngoal: [1, 1]\n", "start", "3 numbers"},
      {"map: foyer\nseed: 1\nstart: 5\ngoal: [1, 1]\n", "start", "3 numbers"},
      {"map: foyer\nseed: 1\nstart: [0, 0, 0]\ngoal: [.nan, 1]\n", "goal[0]", "finite"},
      {"map: foyer\nseed: 1\nstart: [0, .inf, 0]\ngoal: [1, 1]\n", "start[1]", "finite"},
      {"map: foyer\nseed: 1\nstart: [0, abc, 0]\ngoal: [1, 1]\n", "start[1]", "number"},
      {"map: foyer\nseed: 1\nstart: [0, 0, 0]\ngoal: [1, 1]\ntime_limit: nan\n", "time_limit", "finite"},
      {"map: foyer\nseed: 1\nstart: [0, 0, 0]\ngoal: [1, 1]\ntime_limit: 0\n", "time_limit", "> 0"},
      {"map: foyer\nseed: -1\nstart: [0, 0, 0]\ngoal: [1, 1]\n", "seed", ">= 0"},
      {"map: foyer\nseed: 1.5\nstart: [0, 0, 0]\ngoal: [1, 1]\n", "seed", "integer"},
      {"map: foyer\nseed: \"17\"\nstart: [0, 0, 0]\ngoal: [1, 1]\n", "seed", "integer"},
      {"map: foyer\nseed: 1\nseed: 2\nstart: [0, 0, 0]\ngoal: [1, 1]\n", "seed", "duplicate"},
      {"map: [a, b]\nseed: 1\nstart: [0, 0, 0]\ngoal: [1, 1]\n", "map", "string"},
      {minimal("name: \"\"\n"), "name", "empty"},
      {minimal("obstacles:\n  - {type: sphere, center: [0, 0]}\n"), "obstacles[0].type", "sphere"},
      {minimal("obstacles:\n  - {center: [0, 0], size: [1, 1, 1]}\n"), "obstacles[0].type", "missing"},
      {minimal("obstacles:\n  - {type: box, center: [0, 0], size: [6, 1, 1]}\n"), "obstacles[0].size[0]", "(0, 5]"},
      {minimal("obstacles:\n  - {type: box, center: [0, 0], size: [1, 1]}\n"), "obstacles[0].size", "3 numbers"},
      {minimal("obstacles:\n  - {type: box, center: [0, 0], size: [1, 1, 1], radius: 1}\n"), "obstacles[0].radius",
       "unknown field"},
      {minimal("obstacles:\n  - {type: cylinder, center: [0, 0], radius: 0, height: 1}\n"), "obstacles[0].radius",
       "(0, 2]"},
      {minimal("obstacles:\n  - {type: cylinder, center: [0, 0], radius: 0.3, height: 1, yaw: 1}\n"),
       "obstacles[0].yaw", "unknown field"},
      {minimal("obstacles:\n  - {type: cylinder, center: [0, 0], radius: 0.3}\n"), "obstacles[0].height", "missing"},
      {minimal("obstacles: {type: box}\n"), "obstacles", "list"},
      {minimal("people:\n  - start: [1, 1]\n"), "people[0].waypoints", "walking"},
      {minimal("people:\n  - {start: [1, 1], waypoints: []}\n"), "people[0].waypoints", "at least one"},
      {minimal("people:\n  - {start: [1, 1], waypoints: [[1, 2], [3]]}\n"), "people[0].waypoints[1]", "[x, y]"},
      {minimal("people:\n  - {start: [1, 1], waypoints: [[1, 2]], speed: 4}\n"), "people[0].speed", "[0, 3]"},
      {minimal("people:\n  - {start: [1, 1], waypoints: [[1, 2]], group: 1}\n"), "people[0].group", "static"},
      {minimal("people:\n  - {start: [1, 1], static: true, group: -2}\n"), "people[0].group", ">= 0"},
      {minimal("people:\n  - {start: [1, 1], static: maybe}\n"), "people[0].static", "true or false"},
      {minimal("people:\n  - {static: true}\n"), "people[0].start", "missing"},
      {minimal("people:\n  - {start: [1, 1], static: true}\n  - {start: [1, 1], static: true, hat: 1}\n"),
       "people[1].hat", "unknown field"},
      {"map: foyer\nseed: [1\n", "yaml", "line"},
      {"- map: foyer\n", "yaml", "mapping"},
      {"", "yaml", "empty"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.yaml);
    expectError([&] { parseScenario(c.yaml, "bad.yaml"); }, c.field, c.needle);
  }
  // The file comes first in what().
  try {
    parseScenario(minimal("colour: red\n"), "suite/f.yaml");
  } catch (const ScenarioError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("suite/f.yaml: colour: unknown field", 0), 0u) << e.what();
    EXPECT_EQ(e.file(), "suite/f.yaml");
  }
}

TEST(ScenarioWrite, RoundTripIsExact) {
  Scenario s = parseScenario(kFullExample, "x.yaml");
  expectSameScenario(parseScenario(scenarioToYaml(s), "x.yaml"), s);

  // Awkward values: non-representable decimals, tiny/huge numbers, special strings.
  s.name = "we\"ird: name # not a comment\\ \t";
  s.suite = "~";
  s.map = "maps/my map.yaml";
  s.seed = std::numeric_limits<uint64_t>::max();
  s.time_limit = 1.0 / 3.0;
  s.start = Pose2D{0.1, -1e-300, 3.141592653589793};
  s.goal = Point2D{123456789.123456789, -0.0};
  s.obstacles[0].yaw = -2.220446049250313e-16;
  s.obstacles[0].size_x = 4.999999999999999;
  s.people[0].waypoints = {Point2D{1.0 / 7.0, 2.0 / 7.0}};  // static: kept, though ignored
  s.people[0].speed = 0.7;
  s.people[1].loop = false;
  s.people[1].speed = 0.0;
  const std::string text = scenarioToYaml(s);
  const Scenario back = parseScenario(text, "x.yaml");
  expectSameScenario(back, s);
  EXPECT_EQ(scenarioToYaml(back), text);

  // Empty name/suite are left out: the name comes back as the file stem.
  Scenario t;
  t.map = "foyer";
  t.people.push_back(PersonSpec{{1, 2}, {{3, 4}}, 1.1, false, true, -1, {}});
  const Scenario u = parseScenario(scenarioToYaml(t), "dir/stem.yaml");
  EXPECT_EQ(u.name, "stem");
  EXPECT_EQ(u.suite, "");
  t.name = "stem";
  expectSameScenario(u, t);
}

TEST(ScenarioWrite, RejectsInvalidScenario) {
  Scenario s;
  s.map = "foyer";
  s.people.push_back(PersonSpec{});  // walking, no waypoints
  expectError([&] { scenarioToYaml(s); }, "people[0].waypoints");
  s.people.clear();
  s.goal.x = std::nan("");
  expectError([&] { validateScenario(s); }, "goal[0]", "finite");
  s.goal.x = 0;
  s.obstacles.push_back(Obstacle{});
  s.obstacles[0].size_y = -1;
  expectError([&] { scenarioToYaml(s); }, "obstacles[0].size[1]");
}

// ------------------------------------------------------------------------- recorded people

TEST(ScenarioRecorded, ParsesWritesAndReadsBack) {
  const Scenario s = parseScenario(minimal("recorded_mode: react\n"
                                           "people:\n"
                                           "  - {start: [1, 1], static: true}\n"
                                           "  - trajectory: [[0, 2.0, 3.0], [0.4, 2.5, 3.0], [0.8, 3.1, 3.2]]\n"
                                           "  - trajectory: [[12.4, 5, 5], [12.8, 5, 5.5]]\n"),
                                   "r.yaml");
  ASSERT_EQ(s.people.size(), 3u);
  EXPECT_EQ(s.recorded_mode, RecordedMode::React);
  EXPECT_FALSE(s.people[0].recorded());
  ASSERT_TRUE(s.people[1].recorded());
  EXPECT_EQ(s.people[1].trajectory.size(), 3u);
  EXPECT_EQ(s.people[1].trajectory[2].t, 0.8);
  EXPECT_EQ(s.people[1].trajectory[2].y, 3.2);
  EXPECT_EQ(s.people[1].start.x, 2.0);  // the first sample
  EXPECT_EQ(s.people[1].start.y, 3.0);
  EXPECT_FALSE(s.people[1].is_static);
  EXPECT_EQ(s.people[2].trajectory[0].t, 12.4);
  const std::string text = scenarioToYaml(s);
  EXPECT_NE(text.find("recorded_mode: react\n"), std::string::npos) << text;
  EXPECT_NE(text.find("  - trajectory: [[0, 2, 3], [0.4, 2.5, 3], [0.8, 3.1, 3.2]]\n"), std::string::npos) << text;
  const Scenario back = parseScenario(text, "r.yaml");
  expectSameScenario(back, s);
  EXPECT_EQ(scenarioToYaml(back), text);
  // The default mode is replay; a scenario without recorded people writes no mode.
  EXPECT_EQ(parseScenario(minimal(), "m").recorded_mode, RecordedMode::Replay);
  EXPECT_EQ(scenarioToYaml(parseScenario(minimal(), "m")).find("recorded_mode"), std::string::npos);
}

TEST(ScenarioRecorded, BadSamplesNameTheirField) {
  struct Case {
    std::string people;
    std::string field;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {"  - trajectory: [[0, 1, 1], [0.4, 1, 1], [0.4, 2, 1]]\n", "people[0].trajectory[2][0]", "not after"},
      {"  - trajectory: [[0, 1, 1], [0.8, 1, 1], [0.4, 2, 1]]\n", "people[0].trajectory[2][0]",
       "times must increase"},
      {"  - trajectory: [[0, 1, 1], [0.4, .nan, 1]]\n", "people[0].trajectory[1][1]", "finite"},
      {"  - trajectory: [[0, 1, 1], [.inf, 1, 2]]\n", "people[0].trajectory[1][0]", "finite"},
      {"  - trajectory: [[0, 1, 1], [0.4, 1, x]]\n", "people[0].trajectory[1][2]", "number"},
      {"  - trajectory: [[-0.4, 1, 1], [0.4, 1, 1]]\n", "people[0].trajectory[0][0]", ">= 0"},
      {"  - trajectory: [[0, 1, 1], [0.4, 1]]\n", "people[0].trajectory[1]", "[t, x, y]"},
      {"  - trajectory: [[0, 1, 1]]\n", "people[0].trajectory", "at least 2"},
      {"  - trajectory: []\n", "people[0].trajectory", "at least 2"},
      {"  - trajectory: 5\n", "people[0].trajectory", "list"},
      {"  - {trajectory: [[0, 1, 1], [1, 1, 1]], start: [1, 1]}\n", "people[0].start", "recorded person"},
      {"  - {trajectory: [[0, 1, 1], [1, 1, 1]], loop: true}\n", "people[0].loop", "recorded person"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.people);
    expectError([&] { parseScenario(minimal("people:\n" + c.people), "crowd.yaml"); }, c.field, c.needle);
  }
  expectError([&] { parseScenario(minimal("recorded_mode: walk\n"), "crowd.yaml"); }, "recorded_mode", "react");
  // In code: the start is the first sample and nothing of a walker's is set.
  Scenario s = parseScenario(minimal("people:\n  - trajectory: [[0, 1, 1], [1, 2, 1]]\n"), "c.yaml");
  s.people[0].start = {0.0, 0.0};
  expectError([&] { validateScenario(s); }, "people[0].start", "first sample");
  s.people[0].start = {1.0, 1.0};
  s.people[0].speed = 1.0;
  expectError([&] { validateScenario(s); }, "people[0].trajectory", "no static");
}

// ------------------------------------------------------------------------- map lookup

TEST_F(Files, ResolveMapPathSearchOrder) {
  const std::string beside = write("suite/foyer.yaml", "x");
  const std::string rel = write("maps/rel.yaml", "x");
  const std::string a_other = write("dirA/other.yaml", "x");
  write("dirB/other.yaml", "x");
  const std::string b_third = write("dirB/third.yaml", "x");
  write("dirA/foyer.yaml", "x");
  const std::vector<std::string> dirs = {path("dirA"), path("dirB")};

  Scenario s = parseScenario(minimal(), path("suite/s.yaml"));
  const auto resolve = [&](const std::string& map) {
    s.map = map;
    return fs::path(resolveMapPath(s, dirs));
  };
  const auto same = [](const fs::path& a, const std::string& b) { return fs::equivalent(a, b); };
  EXPECT_TRUE(same(resolve("foyer"), beside));  // beside the scenario beats the search dirs
  EXPECT_TRUE(same(resolve("other"), a_other));  // first search dir wins
  EXPECT_TRUE(same(resolve("third"), b_third));
  EXPECT_TRUE(same(resolve("../maps/rel.yaml"), rel));  // existing path relative to the scenario
  EXPECT_TRUE(same(resolve(rel), rel));                 // absolute path
  EXPECT_TRUE(same(resolve("other.yaml"), a_other));    // name with extension in a search dir
  expectError([&] { resolve("nowhere"); }, "map", "nowhere");
  expectError([&] { resolve(path("nothere.yaml")); }, "map");
  s.map = "third";
  expectError([&] { resolveMapPath(s, {}); }, "map", "tried");
}

// ------------------------------------------------------------------------- validation

TEST(Geometry, DistanceToObstacle) {
  Obstacle box;
  box.shape = ObstacleShape::Box;
  box.center = {1.0, 1.0};
  box.size_x = 2.0;
  box.size_y = 1.0;
  box.yaw = M_PI / 2;  // long side along y now
  EXPECT_NEAR(distanceToObstacle(box, {1.0, 2.5}), 0.5, 1e-12);
  EXPECT_NEAR(distanceToObstacle(box, {2.0, 1.0}), 0.5, 1e-12);
  EXPECT_NEAR(distanceToObstacle(box, {2.5, 3.0}), std::hypot(1.0, 1.0), 1e-12);  // corner
  EXPECT_EQ(distanceToObstacle(box, {1.4, 1.9}), 0.0);                              // inside
  box.center = {0.0, 0.0};
  box.size_y = 0.5;
  box.yaw = M_PI / 4;  // long side along (1, 1)
  EXPECT_EQ(distanceToObstacle(box, {0.65, 0.65}), 0.0);
  EXPECT_NEAR(distanceToObstacle(box, {0.5, -0.5}), std::hypot(0.5, 0.5) - 0.25, 1e-12);
  EXPECT_NEAR(distanceToObstacle(box, {1.0, 1.0}), std::hypot(1.0, 1.0) - 1.0, 1e-12);
  Obstacle cyl;
  cyl.shape = ObstacleShape::Cylinder;
  cyl.center = {-1.0, 0.0};
  cyl.radius = 0.3;
  EXPECT_NEAR(distanceToObstacle(cyl, {-1.0, 1.0}), 0.7, 1e-12);
  EXPECT_EQ(distanceToObstacle(cyl, {-1.1, 0.1}), 0.0);
}

class ValidateFixture : public Files {
 protected:
  void SetUp() override {
    Files::SetUp();
    // 10 m x 10 m at 0.1 m: 1-cell border wall, a wall block x in [5, 5.5), y in [0, 5),
    // and an unknown patch x in [7, 8), y in [1, 2).
    cv::Mat img(100, 100, CV_8UC1, cv::Scalar(254));
    const auto setCell = [&](int col, int row, uint8_t v) { img.at<uint8_t>(99 - row, col) = v; };
    for (int i = 0; i < 100; ++i) {
      setCell(i, 0, 0);
      setCell(i, 99, 0);
      setCell(0, i, 0);
      setCell(99, i, 0);
    }
    for (int r = 0; r < 50; ++r) {
      for (int c = 50; c < 55; ++c) setCell(c, r, 0);
    }
    for (int r = 10; r < 20; ++r) {
      for (int c = 70; c < 80; ++c) setCell(c, r, 205);
    }
    writeImage("map.pgm", img);
    map_ = loadMap(writeMapYaml("map.yaml", "map.pgm", 0.1));
    ok_ = parseScenario(R"(
map: map
seed: 3
start: [2, 2, 0]
goal: [8, 8]
obstacles:
  - {type: box, center: [2, 6], size: [0.6, 0.6, 0.6], yaw: 0.4}
  - {type: cylinder, center: [3.5, 2], radius: 0.3, height: 0.7}
people:
  - {start: [6.5, 6.5], static: true, group: 0}
  - {start: [3, 8], waypoints: [[4, 8], [6, 3]], loop: true}
)",
                        path("ok.yaml"));
  }
  OccupancyMap map_;
  Scenario ok_;
};

TEST_F(ValidateFixture, AcceptsValidScenario) {
  EXPECT_EQ(map_.at(52, 10), OccupancyMap::kOccupied);
  EXPECT_EQ(map_.at(75, 15), OccupancyMap::kUnknown);
  EXPECT_NO_THROW(validateAgainstMap(ok_, map_, 0.45));
  EXPECT_NO_THROW(validateAgainstMap(ok_, map_, 0.45, 0.0));
}

TEST_F(ValidateFixture, RejectsBadPlacements) {
  const auto expectBad = [&](const std::function<void(Scenario&)>& edit, const std::string& field,
                             const std::string& needle) {
    Scenario s = ok_;
    edit(s);
    expectError([&] { validateAgainstMap(s, map_, 0.45); }, field, needle);
  };
  expectBad([](Scenario& s) { s.start = {5.2, 2.0, 0.0}; }, "start", "inside a wall");
  expectBad([](Scenario& s) { s.start = {4.8, 3.0, 0.0}; }, "start", "robot radius");  // 0.2 m from the wall
  expectBad([](Scenario& s) { s.start = {6.8, 1.5, 0.0}; }, "start", "unknown");      // 0.2 m from unknown
  expectBad([](Scenario& s) { s.start = {0.4, 5.0, 0.0}; }, "start", "robot radius");  // border wall
  expectBad([](Scenario& s) { s.start = {3.0, 2.0, 0.0}; }, "start", "obstacles[1]");  // 0.2 m from cylinder
  expectBad([](Scenario& s) { s.start = {3.5, 2.1, 0.0}; }, "start", "inside obstacles[1]");
  expectBad([](Scenario& s) { s.start = {-1.0, 2.0, 0.0}; }, "start", "outside the map");
  expectBad([](Scenario& s) { s.goal = {12.0, 5.0}; }, "goal", "outside the map");
  expectBad([](Scenario& s) { s.goal = {5.25, 1.0}; }, "goal", "inside a wall");
  expectBad([](Scenario& s) { s.goal = {5.65, 1.0}; }, "goal", "lethal zone");
  expectBad([](Scenario& s) { s.goal = {2.0, 6.1}; }, "goal", "obstacles[0]");
  expectBad([](Scenario& s) { s.obstacles[0].center = {11.0, 6.0}; }, "obstacles[0].center", "outside");
  expectBad([](Scenario& s) { s.people[0].start = {5.2, 1.0}; }, "people[0].start", "wall");
  expectBad([](Scenario& s) { s.people[1].start = {2.0, 6.0}; }, "people[1].start", "obstacles[0]");
  expectBad([](Scenario& s) { s.people[1].waypoints[1] = {5.1, 4.0}; }, "people[1].waypoints[1]", "wall");
  expectBad([](Scenario& s) { s.people[1].waypoints.push_back({20.0, 4.0}); }, "people[1].waypoints[2]", "outside");
  const auto recorded = [](Scenario& s, Point2D second) {
    PersonSpec p;
    p.start = {3.0, 5.0};
    p.trajectory = {{0.0, 3.0, 5.0}, {0.4, second.x, second.y}, {0.8, 3.0, 5.0}};
    s.people.push_back(p);
  };
  expectBad([&](Scenario& s) { recorded(s, {5.2, 1.0}); }, "people[2].trajectory[1]", "wall");
  expectBad([&](Scenario& s) { recorded(s, {20.0, 1.0}); }, "people[2].trajectory[1]", "outside");
  expectBad([&](Scenario& s) { recorded(s, {2.0, 6.0}); }, "people[2].trajectory[1]", "obstacles[0]");
  {
    Scenario r = ok_;
    recorded(r, {3.5, 5.0});
    EXPECT_NO_THROW(validateAgainstMap(r, map_, 0.45));
  }
  // Waypoints of static people are ignored.
  Scenario s = ok_;
  s.people[0].waypoints = {{5.2, 1.0}};
  EXPECT_NO_THROW(validateAgainstMap(s, map_, 0.45));
  // A start that is fine for a thin robot fails for a fat one.
  s.start = {4.3, 3.0, 0.0};
  EXPECT_NO_THROW(validateAgainstMap(s, map_, 0.45));
  expectError([&] { validateAgainstMap(s, map_, 0.8); }, "start", "robot radius");
  // With no clearance at all, being inside a wall or an obstacle still fails.
  s.start = {3.5, 2.0, 0.0};
  expectError([&] { validateAgainstMap(s, map_, 0.0, 0.0); }, "start", "inside obstacles[1]");
  s.start = {2.0, 2.0, 0.0};
  s.goal = {5.2, 3.0};
  expectError([&] { validateAgainstMap(s, map_, 0.0, 0.0); }, "goal", "inside a wall");
  // The goal clearance (to walls and the map's edge) still holds for a point robot.
  s.goal = {5.65, 1.0};
  expectError([&] { validateAgainstMap(s, map_, 0.0); }, "goal", "goal clearance");
  s.goal = {9.75, 5.0};
  expectError([&] { validateAgainstMap(s, map_, 0.0); }, "goal", "goal clearance");
}

// The goal keeps the robot's radius from walls and obstacles, measured as the global planner
// measures its lethal zone: cell centre to cell centre.
TEST_F(ValidateFixture, RejectsGoalsInTheRobotsInflation) {
  const auto expectBadGoal = [&](Point2D goal, const std::string& needle) {
    Scenario s = ok_;
    s.goal = goal;
    expectError([&] { validateAgainstMap(s, map_, 0.45); }, "goal", needle);
  };
  // The wall block's last column is x in [5.4, 5.5) (centre 5.45). A goal in the cell of
  // centre 5.85 is 0.4 m away: lethal, although 0.35 m from the wall's edge clears the
  // goal clearance (0.2 m). The cell of centre 5.95 is 0.5 m away: fine.
  expectBadGoal({5.85, 1.0}, "lethal zone");
  expectBadGoal({5.81, 1.0}, "closer than the robot radius 0.45 m");
  // The unknown patch (x in [7, 8), y in [1, 2)) counts as an obstacle too: the cell of
  // centre y 0.65 is 0.4 m from its lowest row's centres (y 1.05).
  expectBadGoal({7.5, 0.65}, "an unknown cell");
  Scenario s = ok_;
  s.goal = {5.95, 1.0};
  EXPECT_NO_THROW(validateAgainstMap(s, map_, 0.45));
  s.goal = {5.99, 1.0};
  EXPECT_NO_THROW(validateAgainstMap(s, map_, 0.45));
  // The robot's radius, not a fixed clearance: a thinner robot may go closer.
  s.goal = {5.85, 1.0};
  EXPECT_NO_THROW(validateAgainstMap(s, map_, 0.35));
  // Obstacles: obstacles[1] is a cylinder of radius 0.3 at (3.5, 2); 0.4 m from its
  // footprint fails, 0.5 m passes.
  expectBadGoal({3.5, 2.7}, "obstacles[1], closer than the robot radius");
  s.goal = {3.5, 2.8};
  EXPECT_NO_THROW(validateAgainstMap(s, map_, 0.45));
  expectBadGoal({3.5, 2.1}, "inside obstacles[1]");
}

// Validation and the global planner's cost grid (src/planning) agree on every goal cell of
// the map: a goal that validates can be planned to, and one in the lethal zone is refused.
// At 0.05 m, cells exactly 9 cells (0.45 m) from a straight wall are on the rule's boundary.
TEST_F(ValidateFixture, GoalRuleMatchesThePlannersCostGrid) {
  Scenario s = ok_;
  s.obstacles.clear();
  s.people.clear();
  for (const double resolution : {0.1, 0.05}) {
    const OccupancyMap m = loadMap(writeMapYaml("res.yaml", "map.pgm", resolution));
    dln::planning::OccupancyGrid grid;  // as the map server publishes it (a float resolution)
    grid.width = m.width;
    grid.height = m.height;
    grid.resolution = static_cast<float>(m.resolution);
    grid.origin_x = m.origin_x;
    grid.origin_y = m.origin_y;
    grid.data = m.data;
    const dln::planning::CostGrid costs(grid, dln::planning::CostGridConfig{});
    ASSERT_EQ(dln::planning::CostGridConfig{}.robot_radius, dln::robot::kCircumscribedRadius);
    int accepted = 0;
    int refused = 0;
    for (int r = 0; r < m.height; ++r) {
      for (int c = 0; c < m.width; ++c) {
        s.goal = m.cellCenter(c, r);
        bool valid = true;
        try {
          validateAgainstMap(s, m, dln::robot::kCircumscribedRadius, 0.0);
        } catch (const ScenarioError&) {
          valid = false;
        }
        EXPECT_EQ(valid, costs.traversable(dln::planning::Cell{c, r}))
            << "resolution " << resolution << ", goal " << s.goal.x << ", " << s.goal.y;
        (valid ? accepted : refused) += 1;
      }
    }
    EXPECT_GT(accepted, 2000) << resolution;
    EXPECT_GT(refused, 2000) << resolution;
  }
  // the boundary: 9 cells right of the wall block's last column (x in [2.7, 2.75)) at 0.05 m
  const OccupancyMap fine = loadMap(writeMapYaml("fine.yaml", "map.pgm", 0.05));
  s.start = {1.0, 1.0, 0.0};
  s.goal = fine.cellCenter(54 + 9, 30);
  EXPECT_NO_THROW(validateAgainstMap(s, fine, 0.45, 0.0));
  s.goal = fine.cellCenter(54 + 8, 30);
  expectError([&] { validateAgainstMap(s, fine, 0.45, 0.0); }, "goal", "lethal zone");
}

// A goal inside the foyer's reception desk (it used to pass).
TEST(ValidateFoyer, GoalInTheReceptionDeskIsRejected) {
  const std::string dir = std::string(DLN_SOURCE_DIR) + "/worlds/maps";
  Scenario s = loadScenario(std::string(DLN_SOURCE_DIR) + "/worlds/scenarios/foyer_default.yaml");
  const OccupancyMap m = loadMap(resolveMapPath(s, {dir}));
  EXPECT_NO_THROW(validateAgainstMap(s, m, dln::robot::kCircumscribedRadius));
  s.goal = {12.5, 17.5};
  expectError([&] { validateAgainstMap(s, m, dln::robot::kCircumscribedRadius); }, "goal", "lethal zone");
}
