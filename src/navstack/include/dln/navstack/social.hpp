// The proxemic (social) cost of Lu et al. 2014 ("Layered costmaps for context-sensitive
// navigation", social_navigation_layers/ProxemicLayer): an asymmetric 2D Gaussian around each
// person, in the person's frame (x along their velocity, y to their left):
//
//   cost(a, b) = A * exp(-(a^2 / (2 s_a^2) + b^2 / (2 s_side^2)))
//   s_a = sigma_front * (1 + velocity_factor * speed)   for a >= 0 (in front)
//   s_a = sigma_rear                                    for a <  0 (behind)
//
// Costs below `cutoff` are 0 (the layer's finite support). Several people combine by max,
// as in the ProxemicLayer. A person slower than 1e-6 m/s faces the map's +x axis; with the
// defaults (sigma_front == sigma_rear == sigma_side) a standing person is isotropic.
// Costs are in costmap units (0..252, below the lethal 253).
#pragma once

#include <vector>

#include "dln/navstack/types.hpp"

namespace dln::navstack {

struct SocialConfig {
  double amplitude = 77.0;       // cost units (0 < A <= 252) at the person's centre (Lu et al.'s default)
  double sigma_side = 0.6;       // m, std. dev. to the sides
  double sigma_rear = 0.6;       // m, std. dev. behind
  double sigma_front = 0.6;      // m, std. dev. in front of a standing person...
  double velocity_factor = 2.0;  // s/m: ...stretched by (1 + factor * speed) in front (1.2 m/s -> 2.04 m)
  double cutoff = 2.0;           // cost units: below this the cost is 0 (support 2.7 sigma)
  void validate() const;         // throws ConfigError
};

// Exact (std::exp) cost of one person / max over people at (x, y): the reference definition.
double proxemicCost(const SocialConfig& config, const Person& person, double x, double y);
double socialCost(const SocialConfig& config, const std::vector<Person>& people, double x, double y);

// Fast evaluation for hot loops: per-person constants are prepared once, exp() comes from a
// lookup table (relative error < 1e-5 of A), and points beyond the support radius cost one
// squared-distance test.
class ProxemicModel {
 public:
  struct Prepared {
    double x = 0.0, y = 0.0;          // centre, m
    double c = 1.0, s = 0.0;          // heading (cos, sin)
    double k_front = 0.0, k_rear = 0.0, k_side = 0.0;  // 1 / (2 sigma^2), 1/m^2
    double radius = 0.0, radius2 = 0.0;                 // support radius (cost >= cutoff inside), m
  };

  explicit ProxemicModel(const SocialConfig& config);
  const SocialConfig& config() const { return config_; }

  // The person at its position + t * velocity (constant-velocity prediction); t = 0: now.
  Prepared prepare(const Person& person, double t = 0.0) const;
  double eval(const Prepared& p, double x, double y) const {
    const double dx = x - p.x, dy = y - p.y;
    if (dx * dx + dy * dy >= p.radius2) return 0.0;
    const double a = dx * p.c + dy * p.s, b = -dx * p.s + dy * p.c;
    const double e = a * a * (a >= 0.0 ? p.k_front : p.k_rear) + b * b * p.k_side;
    return expScaled(e);
  }
  // A * exp(-e), or 0 when that is below the cutoff.
  double expScaled(double e) const {
    if (!(e < e_max_)) return 0.0;
    const double f = e * kLutScale;
    const int i = static_cast<int>(f);
    const double t = f - i;
    return lut_[i] + t * (lut_[i + 1] - lut_[i]);
  }
  // Largest support radius over the people of `config` for a given speed, m.
  double supportRadius(double speed) const;
  // The exponent beyond which the cost is below the cutoff: ln(A / cutoff).
  double exponentCutoff() const { return e_max_; }
  // The x interval of the support's bounding box (oriented with the person) on the line at
  // height y; false when the line misses it. For rasterising row by row.
  bool rowSpan(const Prepared& p, double y, double* x_lo, double* x_hi) const;

 private:
  static constexpr double kLutScale = 256.0;  // table entries per unit of exponent
  SocialConfig config_;
  double e_max_ = 0.0;  // ln(A / cutoff)
  std::vector<double> lut_;
};

}  // namespace dln::navstack
