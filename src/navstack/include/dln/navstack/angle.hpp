// Angle helper shared by the DWA controller's parts.
#pragma once

#include <cmath>

namespace dln::navstack {

// a wrapped to [-pi, pi).
inline double wrapAngle(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a < 0.0) a += 2.0 * M_PI;
  return a - M_PI;
}

}  // namespace dln::navstack
