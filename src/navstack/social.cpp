#include "dln/navstack/social.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace dln::navstack {

namespace {

bool positiveFinite(double v) { return std::isfinite(v) && v > 0.0; }

struct Axes {
  double c = 1.0, s = 0.0, sigma_front = 0.0;
};

Axes axesOf(const SocialConfig& cfg, const Person& p) {
  Axes a;
  const double speed = std::hypot(p.vx, p.vy);
  if (speed > 1e-6) {
    a.c = p.vx / speed;
    a.s = p.vy / speed;
  }
  a.sigma_front = cfg.sigma_front * (1.0 + cfg.velocity_factor * speed);
  return a;
}

}  // namespace

void SocialConfig::validate() const {
  if (!(std::isfinite(amplitude) && amplitude > 0.0 && amplitude <= 252.0))
    throw ConfigError("social: amplitude must be in (0, 252], got " + std::to_string(amplitude));
  if (!positiveFinite(sigma_side) || !positiveFinite(sigma_rear) || !positiveFinite(sigma_front))
    throw ConfigError("social: sigma_side, sigma_rear and sigma_front must be > 0");
  if (!(std::isfinite(velocity_factor) && velocity_factor >= 0.0))
    throw ConfigError("social: velocity_factor must be >= 0");
  if (!(std::isfinite(cutoff) && cutoff > 0.0 && cutoff < amplitude))
    throw ConfigError("social: cutoff must be in (0, amplitude)");
}

double proxemicCost(const SocialConfig& cfg, const Person& person, double x, double y) {
  const Axes ax = axesOf(cfg, person);
  const double dx = x - person.x, dy = y - person.y;
  const double a = dx * ax.c + dy * ax.s, b = -dx * ax.s + dy * ax.c;
  const double sa = a >= 0.0 ? ax.sigma_front : cfg.sigma_rear;
  const double cost = cfg.amplitude * std::exp(-(a * a / (2.0 * sa * sa) + b * b / (2.0 * cfg.sigma_side * cfg.sigma_side)));
  return cost < cfg.cutoff ? 0.0 : cost;
}

double socialCost(const SocialConfig& cfg, const std::vector<Person>& people, double x, double y) {
  double best = 0.0;
  for (const Person& p : people) best = std::max(best, proxemicCost(cfg, p, x, y));
  return best;
}

ProxemicModel::ProxemicModel(const SocialConfig& config) : config_(config) {
  config_.validate();
  e_max_ = std::log(config_.amplitude / config_.cutoff);
  const int n = static_cast<int>(std::ceil(e_max_ * kLutScale)) + 2;
  lut_.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) lut_[static_cast<size_t>(i)] = config_.amplitude * std::exp(-i / kLutScale);
}

ProxemicModel::Prepared ProxemicModel::prepare(const Person& person, double t) const {
  const Axes ax = axesOf(config_, person);
  Prepared p;
  p.x = person.x + person.vx * t;
  p.y = person.y + person.vy * t;
  p.c = ax.c;
  p.s = ax.s;
  p.k_front = 1.0 / (2.0 * ax.sigma_front * ax.sigma_front);
  p.k_rear = 1.0 / (2.0 * config_.sigma_rear * config_.sigma_rear);
  p.k_side = 1.0 / (2.0 * config_.sigma_side * config_.sigma_side);
  // exp(-e) * A >= cutoff  <=>  e < e_max; along any direction e >= d^2 / (2 sigma_max^2).
  const double sigma_max = std::max({ax.sigma_front, config_.sigma_rear, config_.sigma_side});
  p.radius = sigma_max * std::sqrt(2.0 * e_max_);
  p.radius2 = p.radius * p.radius;
  return p;
}

namespace {

// Narrows [x_lo, x_hi] to where lo <= k * x + m <= hi (k may be 0).
void clipLinear(double k, double m, double lo, double hi, double* x_lo, double* x_hi) {
  if (std::abs(k) < 1e-12) {
    if (m < lo || m > hi) {
      *x_lo = 1.0;
      *x_hi = 0.0;  // empty
    }
    return;
  }
  double a = (lo - m) / k, b = (hi - m) / k;
  if (a > b) std::swap(a, b);
  *x_lo = std::max(*x_lo, a);
  *x_hi = std::min(*x_hi, b);
}

}  // namespace

bool ProxemicModel::rowSpan(const Prepared& p, double y, double* x_lo, double* x_hi) const {
  const double dy = y - p.y;
  if (std::abs(dy) > p.radius) return false;
  const double r_front = std::sqrt(e_max_ / p.k_front), r_rear = std::sqrt(e_max_ / p.k_rear);
  const double r_side = std::sqrt(e_max_ / p.k_side);
  *x_lo = p.x - p.radius;
  *x_hi = p.x + p.radius;
  // a = (x - px) c + dy s in [-r_rear, r_front], b = -(x - px) s + dy c in [-r_side, r_side]
  clipLinear(p.c, dy * p.s - p.x * p.c, -r_rear, r_front, x_lo, x_hi);
  clipLinear(-p.s, dy * p.c + p.x * p.s, -r_side, r_side, x_lo, x_hi);
  return *x_lo <= *x_hi;
}

double ProxemicModel::supportRadius(double speed) const {
  const double sf = config_.sigma_front * (1.0 + config_.velocity_factor * speed);
  return std::max({sf, config_.sigma_rear, config_.sigma_side}) * std::sqrt(2.0 * e_max_);
}

}  // namespace dln::navstack
