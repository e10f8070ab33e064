// bench_sim SCENARIO [--map-dir DIR] [--seconds S] [--repeats N]
// Runs the simulator core alone (physics, people, one 1080-beam scan per 0.1 s tick) and
// prints the real-time factor of each repeat and their median as "sim_core_rtf: X".
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "dln/scenario/scenario.hpp"
#include "dln/sim/world.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_sim SCENARIO [--map-dir DIR] [--seconds S] [--repeats N]\n");
    return 2;
  }
  std::string path = argv[1];
  std::vector<std::string> map_dirs;
  double seconds = 60.0;
  int repeats = 5;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--map-dir") map_dirs.push_back(argv[i + 1]);
    else if (flag == "--seconds") seconds = std::atof(argv[i + 1]);
    else if (flag == "--repeats") repeats = std::atoi(argv[i + 1]);
  }
  try {
    const auto scenario = dln::scenario::loadScenario(path);
    const auto map = dln::scenario::loadMap(dln::scenario::resolveMapPath(scenario, map_dirs));
    std::vector<double> rtfs;
    double checksum = 0.0;
    for (int r = 0; r < repeats; ++r) {
      dln::sim::World world(dln::sim::SimConfig{}, map, scenario);
      const int ticks = static_cast<int>(std::lround(seconds / world.config().control_period));
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < ticks; ++i) {
        const dln::sim::Scan scan = world.scan();
        checksum += scan.ranges[scan.ranges.size() / 2];
        world.setCommand(0.4, 0.4 * std::sin(0.02 * i));
        world.step();
      }
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      rtfs.push_back(world.time() / wall);
      std::printf("repeat %d: %.1f s simulated in %.3f s wall: rtf %.0f\n", r + 1, world.time(), wall, rtfs.back());
    }
    std::sort(rtfs.begin(), rtfs.end());
    std::printf("(checksum %.3f, %zu obstacles, %zu people, 1080 beams)\n", checksum, scenario.obstacles.size(),
                scenario.people.size());
    std::printf("sim_core_rtf: %.0f\n", rtfs[rtfs.size() / 2]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_sim: %s\n", e.what());
    return 1;
  }
  return 0;
}
