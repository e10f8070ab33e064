#include "dln/planning/dijkstra.hpp"

#include <algorithm>

namespace dln::planning {

namespace {
constexpr int kStraight = 10;  // step lengths in tenths of a cell
constexpr int kDiagonal = 14;
constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
}  // namespace

Dijkstra::Dijkstra(DijkstraConfig config) : config_(config) {
  if (config.neutral_cost < 1 || config.cost_factor < 0)
    throw ConfigError("dijkstra: neutral_cost must be >= 1 and cost_factor >= 0");
}

uint32_t Dijkstra::edgeWeight(const CostGrid& grid, const Cell& to, bool diagonal) const {
  const uint32_t cell = static_cast<uint32_t>(config_.neutral_cost + config_.cost_factor * grid.cost(to));
  return (diagonal ? kDiagonal : kStraight) * cell;
}

bool Dijkstra::search(const CostGrid& grid, const Cell& start, const Cell* goal) {
  const int w = grid.width(), h = grid.height();
  const size_t n = static_cast<size_t>(w) * h;
  dist_.assign(n, kUnreached);
  parent_.assign(n, -1);
  settled_.assign(n, 0);
  expanded_ = 0;
  // Dial's algorithm: every pending distance lies within [D, D + max edge weight], so a
  // ring of max_weight + 1 buckets indexed by distance modulo its size is an exact queue.
  const uint32_t max_weight = kDiagonal * static_cast<uint32_t>(config_.neutral_cost + config_.cost_factor * 255);
  size_t ring = 1;
  while (ring < max_weight + 1) ring <<= 1;  // a power of two: index by mask, not division
  const size_t mask = ring - 1;
  if (buckets_.size() != ring) buckets_.assign(ring, {});
  for (auto& b : buckets_) b.clear();
  const size_t start_index = grid.index(start);
  const size_t goal_index = goal ? grid.index(*goal) : n;
  dist_[start_index] = 0;
  buckets_[0].push_back(static_cast<int32_t>(start_index));
  size_t pending = 1;
  const auto& costs = grid.costs();
  // One bit per bucket: jump straight to the next non-empty one (free cells weigh 500-700
  // units, so most buckets between two distances are empty).
  occupied_.assign(ring / 64, 0);
  auto mark = [&](uint64_t b) { occupied_[b >> 6] |= 1ull << (b & 63); };
  mark(0);
  uint64_t d = 0;
  while (pending > 0) {
    auto& bucket = buckets_[d & mask];
    for (size_t k = 0; k < bucket.size(); ++k) {
      const int32_t u = bucket[k];
      --pending;
      if (settled_[u] || dist_[u] != d) continue;
      settled_[u] = 1;
      ++expanded_;
      if (static_cast<size_t>(u) == goal_index) {
        bucket.clear();
        return true;
      }
      const int ux = u % w, uy = u / w;
      const bool interior = ux > 0 && uy > 0 && ux < w - 1 && uy < h - 1;
      for (int k8 = 0; k8 < 8; ++k8) {
        if (!interior) {
          const int vx = ux + kDx[k8], vy = uy + kDy[k8];
          if (vx < 0 || vy < 0 || vx >= w || vy >= h) continue;
        }
        const int32_t side_x = u + kDx[k8];       // the horizontal neighbour of the step
        const int32_t side_y = u + kDy[k8] * w;   // the vertical one
        const int32_t v = side_y + kDx[k8];
        if (settled_[v] || costs[v] >= CostGrid::kLethal) continue;
        const bool diagonal = k8 >= 4;
        // No corner cutting: a diagonal step needs both side cells traversable.
        if (diagonal && (costs[side_x] >= CostGrid::kLethal || costs[side_y] >= CostGrid::kLethal)) continue;
        const uint32_t nd = static_cast<uint32_t>(d) +
                            (diagonal ? kDiagonal : kStraight) *
                                static_cast<uint32_t>(config_.neutral_cost + config_.cost_factor * costs[v]);
        if (nd < dist_[v]) {
          dist_[v] = nd;
          parent_[v] = u;
          buckets_[nd & mask].push_back(v);
          mark(nd & mask);
          ++pending;
        }
      }
    }
    bucket.clear();
    occupied_[(d & mask) >> 6] &= ~(1ull << (d & 63));
    if (pending == 0) break;
    // Next non-empty bucket, cyclically after d.
    const uint64_t from = (d + 1) & mask;
    uint64_t step = 0;
    size_t word = from >> 6;
    uint64_t bits = occupied_[word] & (~0ull << (from & 63));
    uint64_t base = word << 6;
    while (bits == 0) {
      word = (word + 1) % occupied_.size();
      base = word << 6;
      bits = occupied_[word];
    }
    const uint64_t next = base + static_cast<uint64_t>(__builtin_ctzll(bits));
    step = (next + ring - from) & mask;
    d += 1 + step;
  }
  return goal == nullptr;
}

std::vector<Cell> Dijkstra::plan(const CostGrid& grid, const Cell& start, const Cell& goal) {
  if (!grid.traversable(start) || !grid.traversable(goal)) return {};
  if (!search(grid, start, &goal)) return {};
  std::vector<Cell> path;
  for (int32_t i = static_cast<int32_t>(grid.index(goal)); i >= 0; i = parent_[i])
    path.push_back({i % grid.width(), i / grid.width()});
  std::reverse(path.begin(), path.end());
  return path;
}

std::vector<uint32_t> Dijkstra::costToCome(const CostGrid& grid, const Cell& start) {
  if (!grid.traversable(start)) return std::vector<uint32_t>(static_cast<size_t>(grid.width()) * grid.height(), kUnreached);
  search(grid, start, nullptr);
  return dist_;
}

}  // namespace dln::planning
