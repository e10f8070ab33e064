// ParamTable: YAML files and typed values reach their fields; unknown names, wrong types and
// out-of-range values are refused with one line naming the source and the key.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <string>

#include "dln/params/param_table.hpp"
#include "dln/robot_description.hpp"

using dln::params::ParamError;
using dln::params::ParamTable;

namespace {

struct Fields {
  bool flag = false;
  int count = 3;
  double speed = 0.5;
  double width = 1.0, height = 1.0;
  std::string mode = "a";
};

ParamTable table(Fields& f) {
  ParamTable t;
  t.add("flag", &f.flag, "a switch");
  t.add("count", &f.count, "a count", 0, 10);
  t.add("group/speed", &f.speed, "m/s", 0.0, 2.0);
  t.add("mode", &f.mode, "a choice", {"a", "b"});
  t.addDoubleSetter("window", [&f](double v) { f.width = f.height = v; }, f.width, "m");
  return t;
}

std::string errorOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const ParamError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ParamTable, YamlSetsNestedAndTypedValues) {
  Fields f;
  ParamTable t = table(f);
  t.loadYamlText("flag: true\ncount: 7\ngroup:\n  speed: 1\nmode: b\nwindow: 4.5\n", "test.yaml");
  EXPECT_TRUE(f.flag);
  EXPECT_EQ(f.count, 7);
  EXPECT_DOUBLE_EQ(f.speed, 1.0);  // an integer is a valid number
  EXPECT_EQ(f.mode, "b");
  EXPECT_DOUBLE_EQ(f.width, 4.5);
  EXPECT_DOUBLE_EQ(f.height, 4.5);
}

TEST(ParamTable, PrefixAndFlatKeysAreTheSameParameter) {
  Fields f;
  ParamTable t = table(f);
  t.loadYamlText("speed: 1.5\n", "x.yaml", "group/");
  EXPECT_DOUBLE_EQ(f.speed, 1.5);
  t.loadYamlText("group/speed: 0.25\n", "x.yaml");
  EXPECT_DOUBLE_EQ(f.speed, 0.25);
}

TEST(ParamTable, UnknownNameNamesFileKeyAndNeighbours) {
  Fields f;
  ParamTable t = table(f);
  const std::string e = errorOf([&] { t.loadYamlText("group:\n  sped: 1.0\n", "cfg/sim.yaml"); });
  EXPECT_NE(e.find("cfg/sim.yaml: group/sped: unknown parameter (did you mean group/speed?)"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos);
  const std::string far = errorOf([&] { t.setBool("n ~", "colour", true); });
  EXPECT_NE(far.find("n ~: colour: unknown parameter (allowed: count, flag, mode, window)"), std::string::npos) << far;
}

TEST(ParamTable, WrongTypesAreRefused) {
  Fields f;
  ParamTable t = table(f);
  EXPECT_NE(errorOf([&] { t.loadYamlText("count: 2.5\n", "a.yaml"); }).find("a.yaml: count: expected an integer"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { t.loadYamlText("flag: 1\n", "a.yaml"); }).find("flag: expected a bool"), std::string::npos);
  EXPECT_NE(errorOf([&] { t.loadYamlText("group: {speed: abc}\n", "a.yaml"); }).find("expected a number, got 'abc'"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { t.loadYamlText("group/speed: \"1.0\"\n", "a.yaml"); }).find("expected a number"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { t.loadYamlText("mode: [a]\n", "a.yaml"); }).find("mode: expected a string, got a list"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { t.setString("node ~", "count", "3"); }).find("node ~: count: expected an integer"),
            std::string::npos);
  EXPECT_EQ(f.count, 3);  // nothing was set by a refused value
}

TEST(ParamTable, BoundsAndChoicesAreChecked) {
  Fields f;
  ParamTable t = table(f);
  EXPECT_NE(errorOf([&] { t.setDouble("n", "group/speed", 2.5); }).find("out of range [0, 2]"), std::string::npos);
  EXPECT_NE(errorOf([&] { t.setInt("n", "count", -1); }).find("out of range"), std::string::npos);
  EXPECT_NE(errorOf([&] { t.setString("n", "mode", "c"); }).find("'c' is not one of a, b"), std::string::npos);
  t.setInt("n", "group/speed", 2);  // an integer source value for a double parameter
  EXPECT_DOUBLE_EQ(f.speed, 2.0);
}

TEST(ParamTable, SyntaxErrorsAndMissingFilesNameTheFile) {
  Fields f;
  ParamTable t = table(f);
  EXPECT_NE(errorOf([&] { t.loadYamlText("count: [1,\n", "bad.yaml"); }).find("bad.yaml: yaml: syntax error"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { t.loadYamlFile("/nonexistent/dir/p.yaml"); }).find("/nonexistent/dir/p.yaml: cannot read"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { t.loadYamlText("- 1\n- 2\n", "list.yaml"); }).find("list.yaml: expected a mapping"),
            std::string::npos);
  EXPECT_NO_THROW(t.loadYamlText("", "empty.yaml"));
}

TEST(ParamTable, DeclaringANameTwiceIsAnError) {
  Fields f;
  ParamTable t;
  t.add("count", &f.count, "a count");
  EXPECT_THROW(t.add("count", &f.speed, "again"), ParamError);
}

// The shipped parameter files load into tables like the nodes' (every key known, every type right)
// is checked by the nodes' own tests; here: the robot description compiled from config/robot.yaml.
TEST(RobotDescription, CompiledFromConfigRobotYaml) {
  std::ifstream in(std::string(DLN_SOURCE_DIR) + "/config/robot.yaml");
  ASSERT_TRUE(in.good());
  std::string line;
  bool seen = false;
  while (std::getline(in, line)) {
    if (line.rfind("footprint_length:", 0) == 0) {
      EXPECT_DOUBLE_EQ(std::stod(line.substr(17)), dln::robot::kFootprintLength);
      seen = true;
    }
  }
  EXPECT_TRUE(seen);
  EXPECT_GE(dln::robot::kCircumscribedRadius,
            0.5 * std::hypot(dln::robot::kFootprintLength, dln::robot::kFootprintWidth) - 1e-9);
}
