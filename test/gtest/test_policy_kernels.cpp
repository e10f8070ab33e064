// The policy kernels against plain float64 definitions, on both code paths; the float16
// conversions against the CPU's own (F16C) on every half value and on random floats.
#include <gtest/gtest.h>
#include <immintrin.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "dln/policy_kernels/kernels.hpp"

namespace K = dln::kernels;

namespace {

std::vector<float> randoms(size_t n, uint32_t seed, float scale = 1.0f) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, scale);
  std::vector<float> v(n);
  for (auto& x : v) x = normal(rng);
  return v;
}

const K::Path kPaths[] = {K::Path::kAuto, K::Path::kScalar};

__attribute__((target("f16c"))) float cpu_half_to_float(uint16_t h) { return _cvtsh_ss(h); }
__attribute__((target("f16c"))) uint16_t cpu_float_to_half(float f) {
  return static_cast<uint16_t>(_cvtss_sh(f, _MM_FROUND_TO_NEAREST_INT));
}

}  // namespace

TEST(PolicyKernels, HalfConversionsMatchTheCpu) {
  if (!K::simd_available()) GTEST_SKIP() << "no F16C on this CPU";
  for (uint32_t h = 0; h < 65536; ++h) {
    const float mine = K::half_to_float(static_cast<uint16_t>(h)), cpu = cpu_half_to_float(static_cast<uint16_t>(h));
    if (std::isnan(cpu)) {
      EXPECT_TRUE(std::isnan(mine)) << h;
    } else {
      EXPECT_EQ(mine, cpu) << h;
    }
  }
  std::mt19937 rng(3);
  std::uniform_int_distribution<uint32_t> bits;
  for (int i = 0; i < 200000; ++i) {
    uint32_t b = bits(rng);
    // spread over the exponents where halves live (subnormal to overflow), and beyond
    b = (b & 0x807fffffu) | (((b >> 23) % 48u + 95u) << 23);
    float f;
    std::memcpy(&f, &b, sizeof f);
    ASSERT_EQ(K::float_to_half(f), cpu_float_to_half(f)) << f;
  }
  EXPECT_EQ(K::float_to_half(65520.0f), 0x7c00);  // rounds up to infinity
  EXPECT_EQ(K::float_to_half(-0.0f), 0x8000);
}

TEST(PolicyKernels, LinearF16EqualsTheDefinition) {
  for (int rows : {1, 2, 3, 5}) {
    for (int in : {2, 20, 37, 128, 2560}) {
      const int out = 13;
      const auto x = randoms(static_cast<size_t>(rows) * in, 1 + in), w = randoms(static_cast<size_t>(out) * in, 2, 0.1f);
      const auto b = randoms(out, 3);
      std::vector<uint16_t> h(w.size());
      for (size_t i = 0; i < w.size(); ++i) h[i] = K::float_to_half(w[i]);
      for (bool relu : {false, true}) {
        for (auto path : kPaths) {
          std::vector<float> y(static_cast<size_t>(rows) * out, NAN);
          K::linear_f16(x.data(), rows, in, h.data(), b.data(), out, relu, y.data(), path);
          for (int n = 0; n < rows; ++n) {
            for (int o = 0; o < out; ++o) {
              double ref = b[o];
              for (int i = 0; i < in; ++i) ref += double(K::half_to_float(h[o * in + i])) * x[n * in + i];
              if (relu) ref = std::max(ref, 0.0);
              ASSERT_NEAR(y[n * out + o], ref, 1e-5 * (1.0 + std::sqrt(double(in))))
                  << "rows " << rows << " in " << in << " o " << o << " relu " << relu;
            }
          }
        }
      }
    }
  }
}

namespace {

// A quantised layer for the linear_q8 tests: int8 weights (zeros past `in`) and a scale
// per group of 64 with the magnitudes a trained layer has.
struct Q8Layer {
  int in, out, padded;
  std::vector<int8_t> q;
  std::vector<float> scales;
  Q8Layer(int in_, int out_, uint32_t seed) : in(in_), out(out_), padded(K::q8_padded_in(in_)) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> value(-127, 127);
    std::uniform_real_distribution<float> scale(1e-4f, 2e-3f);
    q.assign(static_cast<size_t>(out) * padded, 0);
    for (int o = 0; o < out; ++o)
      for (int i = 0; i < in; ++i) q[static_cast<size_t>(o) * padded + i] = static_cast<int8_t>(value(rng));
    scales.resize(static_cast<size_t>(out) * (padded / K::kQ8Group));
    for (auto& s : scales) s = scale(rng);
  }
  double weight(int o, int i) const {
    return double(q[static_cast<size_t>(o) * padded + i]) * scales[static_cast<size_t>(o) * (padded / 64) + i / 64];
  }
};

}  // namespace

TEST(PolicyKernels, LinearQ8EqualsTheDefinition) {
  EXPECT_EQ(K::kQ8Group, 64);
  EXPECT_EQ(K::q8_padded_in(1), 64);
  EXPECT_EQ(K::q8_padded_in(64), 64);
  EXPECT_EQ(K::q8_padded_in(2563), 2624);
  for (int rows : {1, 2, 3}) {
    for (int in : {2, 20, 64, 100, 128, 2563}) {
      const Q8Layer layer(in, 13, 4 + in);
      const auto x = randoms(static_cast<size_t>(rows) * in, 5 + in), b = randoms(13, 6);
      for (bool relu : {false, true}) {
        std::vector<float> by_path[2];
        for (int p = 0; p < 2; ++p) {
          by_path[p].assign(static_cast<size_t>(rows) * 13, NAN);
          K::linear_q8(x.data(), rows, in, layer.q.data(), layer.scales.data(), b.data(), 13, relu, by_path[p].data(),
                       kPaths[p]);
        }
        for (int n = 0; n < rows; ++n) {
          // the definition: the row rounded to int16 with scale max|x| / 32767, in double
          double amax = 0.0;
          for (int i = 0; i < in; ++i) amax = std::max(amax, std::fabs(double(x[n * in + i])));
          const float inv = static_cast<float>(32767.0f / static_cast<float>(amax));
          for (int o = 0; o < 13; ++o) {
            double ref = 0.0, exact = 0.0, magnitude = 0.0, weights = 0.0;
            for (int i = 0; i < in; ++i) {
              const double xq = std::nearbyint(x[n * in + i] * inv) * (amax / 32767.0);
              ref += layer.weight(o, i) * xq;
              exact += layer.weight(o, i) * x[n * in + i];
              magnitude += std::fabs(layer.weight(o, i) * x[n * in + i]);
              weights += std::fabs(layer.weight(o, i));
            }
            ref += b[o];
            exact += b[o];
            if (relu) {
              ref = std::max(ref, 0.0);
              exact = std::max(exact, 0.0);
            }
            for (int p = 0; p < 2; ++p) {
              const float got = by_path[p][n * 13 + o];
              ASSERT_NEAR(got, ref, 1e-6 * (1.0 + magnitude)) << "rows " << rows << " in " << in << " o " << o;
              // rounding the activations moves each by at most half a step, max|x| / 32767 / 2
              ASSERT_NEAR(got, exact, 1e-6 * (1.0 + magnitude) + 0.5 * amax / 32767.0 * weights)
                  << "in " << in << " o " << o;
            }
          }
        }
      }
    }
  }
}

TEST(PolicyKernels, LinearQ8RowsWithNanOrZerosAndBadSizes) {
  const Q8Layer layer(70, 5, 9);
  auto x = randoms(3 * 70, 10);
  std::fill(x.begin() + 70, x.begin() + 140, 0.0f);   // row 1: zeros -> the bias
  x[2 * 70 + 69] = NAN;                                // row 2: NaN in the scalar tail
  const auto b = randoms(5, 11);
  for (auto path : kPaths) {
    std::vector<float> y(15, -1.0f);
    K::linear_q8(x.data(), 3, 70, layer.q.data(), layer.scales.data(), b.data(), 5, false, y.data(), path);
    for (int o = 0; o < 5; ++o) {
      EXPECT_TRUE(std::isfinite(y[o]));
      EXPECT_EQ(y[5 + o], b[o]);
      EXPECT_TRUE(std::isnan(y[10 + o]));
    }
    x[2 * 70 + 69] = 1.0f;
    x[2 * 70 + 3] = INFINITY;                          // an inf in the vector part
    K::linear_q8(x.data(), 3, 70, layer.q.data(), layer.scales.data(), b.data(), 5, false, y.data(), path);
    EXPECT_TRUE(std::isnan(y[12]));
    x[2 * 70 + 69] = NAN;
    x[2 * 70 + 3] = 0.5f;
  }
  std::vector<float> y(5);
  EXPECT_THROW(K::linear_q8(x.data(), 1, 0, layer.q.data(), layer.scales.data(), nullptr, 5, false, y.data()),
               K::KernelError);
  EXPECT_THROW(K::linear_q8(x.data(), 1, 70, layer.q.data(), nullptr, nullptr, 5, false, y.data()), K::KernelError);
}

TEST(PolicyKernels, Conv1dK3EqualsTheDefinition) {
  for (int length : {1, 5, 8, 23, 24, 120, 121}) {
    for (int c_out : {1, 4, 6, 64}) {
      const int c_in = 5;
      const auto x = randoms(static_cast<size_t>(c_in) * length, 10 + length);
      const auto w = randoms(static_cast<size_t>(c_out) * c_in * 3, 11, 0.3f), b = randoms(c_out, 12);
      const auto res = randoms(static_cast<size_t>(c_out) * length, 13);
      for (bool with_residual : {false, true}) {
        for (auto path : kPaths) {
          std::vector<float> y(static_cast<size_t>(c_out) * length, NAN);
          K::conv1d_k3(x.data(), c_in, length, w.data(), b.data(), c_out, with_residual ? res.data() : nullptr, true,
                       y.data(), path);
          for (int o = 0; o < c_out; ++o) {
            for (int t = 0; t < length; ++t) {
              double ref = b[o] + (with_residual ? res[o * length + t] : 0.0);
              for (int c = 0; c < c_in; ++c)
                for (int k = 0; k < 3; ++k) {
                  const int s = t + k - 1;
                  if (s >= 0 && s < length) ref += double(w[(o * c_in + c) * 3 + k]) * x[c * length + s];
                }
              ASSERT_NEAR(y[o * length + t], std::max(ref, 0.0), 1e-5) << "length " << length << " o " << o << " t " << t;
            }
          }
        }
      }
    }
  }
}

TEST(PolicyKernels, Conv1dK3WinogradEqualsTheDefinition) {
  for (int c_in : {5, 64}) {
    for (int length : {1, 3, 4, 5, 8, 23, 31, 32, 33, 120, 121, 130}) {
      for (int c_out : {1, 4, 6, 64}) {
        const auto x = randoms(static_cast<size_t>(c_in) * length, 30 + length);
        const auto w = randoms(static_cast<size_t>(c_out) * c_in * 3, 31, 0.3f), b = randoms(c_out, 32);
        const auto res = randoms(static_cast<size_t>(c_out) * length, 33);
        std::vector<float> u(static_cast<size_t>(6) * c_out * c_in);
        K::winograd_f43_weights(w.data(), c_out, c_in, u.data());
        for (bool with_residual : {false, true}) {
          for (bool relu : {false, true}) {
            for (auto path : kPaths) {
              std::vector<float> y(static_cast<size_t>(c_out) * length, NAN);
              K::conv1d_k3_f43(x.data(), c_in, length, u.data(), b.data(), c_out,
                               with_residual ? res.data() : nullptr, relu, y.data(), path);
              for (int o = 0; o < c_out; ++o) {
                for (int t = 0; t < length; ++t) {
                  double ref = b[o] + (with_residual ? res[o * length + t] : 0.0), magnitude = std::fabs(ref);
                  for (int c = 0; c < c_in; ++c)
                    for (int k = 0; k < 3; ++k) {
                      const int s = t + k - 1;
                      if (s < 0 || s >= length) continue;
                      ref += double(w[(o * c_in + c) * 3 + k]) * x[c * length + s];
                      magnitude += std::fabs(double(w[(o * c_in + c) * 3 + k]) * x[c * length + s]);
                    }
                  if (relu) ref = std::max(ref, 0.0);
                  // the transforms' rounding grows with the terms' magnitude, not their sum
                  ASSERT_NEAR(y[o * length + t], ref, 2e-6 * (1.0 + magnitude))
                      << "c_in " << c_in << " length " << length << " c_out " << c_out << " o " << o << " t " << t;
                }
              }
            }
          }
        }
      }
    }
  }
  std::vector<float> x(8), u(6), y(8);
  EXPECT_THROW(K::conv1d_k3_f43(x.data(), 1, 0, u.data(), x.data(), 1, nullptr, false, y.data()), K::KernelError);
  EXPECT_THROW(K::winograd_f43_weights(nullptr, 1, 1, u.data()), K::KernelError);
}

TEST(PolicyKernels, StemConvMaxpoolEqualsTheDefinition) {
  for (int length : {7, 30, 100, 1080}) {
    const int c_out = 16;
    const auto x = randoms(length, 20 + length), w = randoms(c_out * 7, 21), b = randoms(c_out, 22);
    const int pooled = K::stem_pooled_length(length);
    ASSERT_EQ(K::stem_conv_length(1080), 360);
    ASSERT_EQ(K::stem_pooled_length(1080), 120);
    for (auto path : kPaths) {
      std::vector<float> y(static_cast<size_t>(c_out) * pooled, NAN);
      K::stem_conv_maxpool(x.data(), length, w.data(), b.data(), c_out, y.data(), path);
      for (int o = 0; o < c_out; ++o) {
        for (int q = 0; q < pooled; ++q) {
          double best = -1e30;
          for (int p = 3 * q; p < 3 * q + 3; ++p) {
            double s = b[o];
            for (int k = 0; k < 7; ++k) {
              const int i = 3 * p + k - 3;
              if (i >= 0 && i < length) s += double(w[o * 7 + k]) * x[i];
            }
            best = std::max(best, s);
          }
          ASSERT_NEAR(y[o * pooled + q], std::max(best, 0.0), 1e-5) << "length " << length << " o " << o << " q " << q;
        }
      }
    }
  }
}

TEST(PolicyKernels, AvgPoolAndBadSizes) {
  const std::vector<float> x = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14};  // 2 channels x 7
  std::vector<float> y(4);
  K::avg_pool3(x.data(), 2, 7, y.data());
  EXPECT_FLOAT_EQ(y[0], 2.0f);
  EXPECT_FLOAT_EQ(y[1], 5.0f);
  EXPECT_FLOAT_EQ(y[2], 9.0f);   // channel 2 starts at 8: (8 + 9 + 10) / 3
  EXPECT_FLOAT_EQ(y[3], 12.0f);
  std::vector<uint16_t> w(4);
  EXPECT_THROW(K::linear_f16(x.data(), 1, 0, w.data(), nullptr, 2, false, y.data()), K::KernelError);
  EXPECT_THROW(K::conv1d_k3(x.data(), 1, 0, x.data(), x.data(), 1, nullptr, false, y.data()), K::KernelError);
  EXPECT_THROW(K::stem_conv_maxpool(x.data(), 6, x.data(), x.data(), 1, y.data()), K::KernelError);
  EXPECT_THROW(K::avg_pool3(nullptr, 1, 3, y.data()), K::KernelError);
}

// ---- whole networks (networks.hpp) ------------------------------------------------------

#include "dln/policy_kernels/networks.hpp"

namespace {

// A small proposed network with random weights; owns every buffer the net points into.
struct SmallProposed {
  static constexpr int kBeams = 30, kChannels = 4, kDim = 8, kPlan = 3, kPeople = 4, kPeopleDim = 6, kSteps = 2;
  std::vector<std::vector<float>> floats;
  std::vector<std::vector<uint16_t>> halves;
  std::vector<std::vector<int8_t>> bytes;
  K::ProposedNet net;
  uint32_t seed = 11;

  const float* keep(std::vector<float> v) {
    floats.push_back(std::move(v));
    return floats.back().data();
  }
  K::LinearLayer layer(int in, int out, bool relu, bool int8) {
    K::LinearLayer l;
    l.in = in;
    l.out = out;
    l.relu = relu;
    const std::vector<float> w = randoms(static_cast<size_t>(in) * out, seed++, 0.4f);
    if (int8) {
      const int padded = K::q8_padded_in(in), groups = padded / K::kQ8Group;
      std::vector<int8_t> q(static_cast<size_t>(out) * padded, 0);
      std::vector<float> scales(static_cast<size_t>(out) * groups, 0.01f);
      for (int o = 0; o < out; ++o)
        for (int i = 0; i < in; ++i)
          q[static_cast<size_t>(o) * padded + i] = static_cast<int8_t>(std::lround(w[static_cast<size_t>(o) * in + i] * 100.0f));
      bytes.push_back(std::move(q));
      l.w8 = bytes.back().data();
      l.scales = keep(scales);
    } else {
      std::vector<uint16_t> h(w.size());
      for (size_t i = 0; i < w.size(); ++i) h[i] = K::float_to_half(w[i]);
      halves.push_back(std::move(h));
      l.w16 = halves.back().data();
    }
    l.bias = keep(randoms(static_cast<size_t>(out), seed++, 0.1f));
    return l;
  }
  K::Chain chain(const char* name, std::vector<int> sizes, bool last_relu, int int8_layer = -1) {
    K::Chain c;
    c.name = name;
    for (size_t i = 0; i + 1 < sizes.size(); ++i) {
      c.layers.push_back(layer(sizes[i], sizes[i + 1], i + 2 < sizes.size() || last_relu,
                               static_cast<int>(i) == int8_layer));
    }
    return c;
  }
  SmallProposed() {
    floats.reserve(64);   // pointers into the vectors must stay valid
    halves.reserve(64);
    bytes.reserve(64);
    net.lidar.beams = kBeams;
    net.lidar.channels = kChannels;
    net.lidar.stem_weight = keep(randoms(kChannels * 7, seed++, 0.5f));
    net.lidar.stem_bias = keep(randoms(kChannels, seed++, 0.1f));
    for (int i = 0; i < 4; ++i) {
      std::vector<float> u(6 * kChannels * kChannels);
      K::winograd_f43_weights(randoms(kChannels * kChannels * 3, seed++, 0.3f).data(), kChannels, kChannels, u.data());
      net.lidar.conv_u[i] = keep(u);
      net.lidar.conv_bias[i] = keep(randoms(kChannels, seed++, 0.1f));
    }
    const int map = net.lidar.out_dim();
    net.f_r = chain("planner.f_r", {map, kDim}, true, 0);
    net.f_g = chain("planner.f_g", {2 * kPlan, 5, kDim}, true);
    net.f_h_rows = chain("planner.f_h.rows", {kPeopleDim, 6, 7}, true);
    net.f_h_fc = chain("planner.f_h.fc", {7, kDim}, true, 0);
    net.f_o = chain("planner.f_o", {2, 5, kDim}, true);
    net.attention_a = chain("planner.attention", {4 * kDim, 6, 4}, false);
    net.head_a = chain("planner.head", {4 * kDim, 9, 4 * kSteps}, false, 0);
    net.f_l = chain("controller.f_l", {4 * kSteps, 5, kDim}, true);
    net.attention_b = chain("controller.attention", {3 * kDim, 6, 3}, false);
    net.head_b = chain("controller.head", {3 * kDim, 7, 2}, false);
    net.plan_points = kPlan;
    net.max_people = kPeople;
    net.people_dim = kPeopleDim;
    net.future_steps = kSteps;
    net.lidar_scale = 0.1f;
    net.position_scale = 0.2f;
  }
};

struct ProposedRun {
  float cmd[2], plan[4 * SmallProposed::kSteps], a[4], b[3];
};

ProposedRun run(const K::ProposedNet& net, const std::vector<float>& ranges, const std::vector<float>& people,
                const std::vector<float>& mask) {
  const float plan[2 * SmallProposed::kPlan] = {1.0f, 0.1f, 2.0f, 0.3f, 3.0f, 0.2f};
  const float odom[2] = {0.3f, -0.2f};
  ProposedRun r;
  K::ProposedInput in;
  in.ranges = ranges.data();
  in.plan = plan;
  in.odom = odom;
  in.people = people.data();
  in.people_mask = mask.data();
  K::ProposedOutput out;
  out.cmd = r.cmd;
  out.local_plan = r.plan;
  out.a = r.a;
  out.b = r.b;
  K::proposed_forward(net, in, out);
  return r;
}

std::vector<float> uniform_ranges(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.3f, 10.0f);
  std::vector<float> r(SmallProposed::kBeams);
  for (auto& x : r) x = u(rng);
  return r;
}

}  // namespace

TEST(PolicyNetworks, ProposedAttentionIsADistributionAndPaddedRowsChangeNothing) {
  SmallProposed s;
  K::check(s.net);
  const std::vector<float> ranges = uniform_ranges(5);
  std::vector<float> people = randoms(SmallProposed::kPeople * SmallProposed::kPeopleDim, 9, 2.0f);
  const std::vector<float> mask = {1.0f, 0.0f, 1.0f, 0.0f};
  const ProposedRun base = run(s.net, ranges, people, mask);
  float sum_a = 0.0f, sum_b = 0.0f;
  for (float x : base.a) {
    EXPECT_GT(x, 0.0f);
    sum_a += x;
  }
  for (float x : base.b) {
    EXPECT_GT(x, 0.0f);
    sum_b += x;
  }
  EXPECT_NEAR(sum_a, 1.0f, 1e-6);
  EXPECT_NEAR(sum_b, 1.0f, 1e-6);
  // junk in the padded rows (1 and 3) must not matter; a real row's value must
  for (int i = 0; i < SmallProposed::kPeopleDim; ++i) {
    people[1 * SmallProposed::kPeopleDim + i] = 1e6f;
    people[3 * SmallProposed::kPeopleDim + i] = std::nanf("");
  }
  const ProposedRun junk = run(s.net, ranges, people, mask);
  for (int i = 0; i < 2; ++i) EXPECT_EQ(junk.cmd[i], base.cmd[i]);
  for (int i = 0; i < 4 * SmallProposed::kSteps; ++i) EXPECT_EQ(junk.plan[i], base.plan[i]);
  people[0] += 3.0f;
  const ProposedRun moved = run(s.net, ranges, people, mask);
  EXPECT_NE(moved.cmd[0], base.cmd[0]);
  // nobody at all: a valid output, different from with people
  const ProposedRun nobody = run(s.net, ranges, people, std::vector<float>(SmallProposed::kPeople, 0.0f));
  EXPECT_TRUE(std::isfinite(nobody.cmd[0]) && std::isfinite(nobody.cmd[1]));
  EXPECT_NE(nobody.cmd[0], base.cmd[0]);
}

TEST(PolicyNetworks, PeopleRowOrderDoesNotMatter) {
  // PointNet's max-pool: the same people in other rows give the same output, bit for bit
  SmallProposed s;
  const std::vector<float> ranges = uniform_ranges(6);
  const int dim = SmallProposed::kPeopleDim;
  std::vector<float> people = randoms(SmallProposed::kPeople * dim, 10, 2.0f);
  const ProposedRun base = run(s.net, ranges, people, {1.0f, 1.0f, 1.0f, 0.0f});
  std::vector<float> swapped = people;
  for (int i = 0; i < dim; ++i) std::swap(swapped[i], swapped[2 * dim + i]);
  const ProposedRun other = run(s.net, ranges, swapped, {1.0f, 1.0f, 1.0f, 0.0f});
  for (int i = 0; i < 2; ++i) EXPECT_EQ(other.cmd[i], base.cmd[i]);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(other.a[i], base.a[i]);
  // and each real person counts: dropping the third changes the answer
  const ProposedRun fewer = run(s.net, ranges, people, {1.0f, 1.0f, 0.0f, 0.0f});
  EXPECT_NE(fewer.a[2], base.a[2]);
}

TEST(PolicyNetworks, CheckNamesTheLayerThatDoesNotFit) {
  SmallProposed s;
  s.net.f_g.layers[1].in = 4;   // the layer before gives 5
  try {
    K::check(s.net);
    FAIL() << "no KernelError";
  } catch (const K::KernelError& e) {
    EXPECT_NE(std::string(e.what()).find("planner.f_g layer 1 takes 4 inputs, the layer before gives 5"),
              std::string::npos)
        << e.what();
  }
  SmallProposed t;
  t.net.plan_points = 4;   // f_g takes 2 x 3
  EXPECT_THROW(K::check(t.net), K::KernelError);
  SmallProposed u;
  u.net.head_b.layers.back().w16 = nullptr;
  EXPECT_THROW(K::check(u.net), K::KernelError);
}

TEST(PolicyNetworks, ConcatControllerScalesItsInputsAndOutputs) {
  SmallProposed s;   // borrows its lidar
  K::ConcatControllerNet net;
  net.lidar = s.net.lidar;
  net.head = s.chain("head", {net.lidar.out_dim() + 3, 6, 2}, false, 0);
  net.lidar_scale = 0.1f;
  net.extra_scale = {0.5f, 0.25f, 2.0f};
  net.cmd_scale[0] = 0.6f;
  net.cmd_scale[1] = 1.2f;
  K::check(net);
  const std::vector<float> ranges = uniform_ranges(7);
  const float extra[3] = {0.4f, 2.0f, -0.1f};
  float cmd[2];
  K::concat_controller_forward(net, ranges.data(), extra, cmd);
  // the same by hand: lidar map, concatenation, the head, the command scale
  std::vector<float> scaled(ranges.size()), concat(static_cast<size_t>(net.lidar.out_dim() + 3));
  for (size_t i = 0; i < ranges.size(); ++i) scaled[i] = ranges[i] * 0.1f;
  K::lidar_resnet(net.lidar, scaled.data(), concat.data());
  for (int i = 0; i < 3; ++i) concat[net.lidar.out_dim() + i] = extra[i] * net.extra_scale[i];
  float head[2];
  K::run_chain(net.head, concat.data(), head);
  EXPECT_EQ(cmd[0], head[0] * 0.6f);
  EXPECT_EQ(cmd[1], head[1] * 1.2f);
  net.extra_scale.pop_back();   // the head takes one more input than it would get
  EXPECT_THROW(K::check(net), K::KernelError);
}
