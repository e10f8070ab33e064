// bench_policy_kernels: per-kernel timings at the proposed policy's sizes (median of
// --repeats runs), SIMD path and scalar reference: the float16 linear layers (--layers), the
// int8 ones (--q8-layers), one lidar convolution (direct and Winograd) and the stem. Used to tune the kernels; the figure a
// user reads is scripts/bench policy (the whole exported policy through TorchScript).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "dln/policy_kernels/kernels.hpp"

namespace K = dln::kernels;

namespace {

double median_us(int repeats, const std::function<void()>& fn) {
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    t.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

struct Layer {
  int out, in;
};

}  // namespace

// "OUTxIN,OUTxIN,..." -> layers; empty on a malformed list.
std::vector<Layer> parseLayers(const std::string& text) {
  std::vector<Layer> layers;
  size_t start = 0;
  while (start < text.size()) {
    const size_t comma = std::min(text.find(',', start), text.size());
    Layer l{};
    char x = 0;
    char rest = 0;
    if (std::sscanf(text.substr(start, comma - start).c_str(), "%d%c%d%c", &l.out, &x, &l.in, &rest) != 3 ||
        x != 'x' || l.out <= 0 || l.in <= 0)
      return {};
    layers.push_back(l);
    start = comma + 1;
  }
  return layers;
}

int main(int argc, char** argv) {
  int repeats = 501;
  std::string layer_list, q8_list;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--repeats") == 0) repeats = std::max(1, std::atoi(argv[i + 1]));
    if (std::strcmp(argv[i], "--layers") == 0) layer_list = argv[i + 1];
    if (std::strcmp(argv[i], "--q8-layers") == 0) q8_list = argv[i + 1];
  }
  std::mt19937 rng(7);
  std::normal_distribution<float> normal(0.0f, 0.05f);
  auto randoms = [&](size_t n) {
    std::vector<float> v(n);
    for (auto& x : v) x = normal(rng);
    return v;
  };
  std::printf("simd_available: %d\n", K::simd_available() ? 1 : 0);
  // --layers (scripts/bench kernels reads them from the shipped policy), else the proposed
  // policy's linear layers in call order as deployed in version 0.5 (PointNet rows: 1 person)
  std::vector<Layer> layers = {{32, 20},    {512, 32},   {512, 2560}, {64, 24},  {128, 64},  {1024, 128},
                                     {512, 1024}, {32, 2},     {512, 32},   {128, 2048}, {4, 128}, {512, 2048},
                                     {256, 512},  {64, 256},   {20, 64},    {32, 20},  {512, 32},  {128, 1536},
                                     {3, 128},    {512, 1536}, {128, 512},  {32, 128}, {2, 32}};
  if (!layer_list.empty()) {
    layers = parseLayers(layer_list);
    if (layers.empty()) {
      std::fprintf(stderr, "bench_policy_kernels: --layers '%s': expected OUTxIN,OUTxIN,...\n", layer_list.c_str());
      return 2;
    }
  }
  // --q8-layers: the int8 layers (OUTxPADDED_IN); default: the shipped proposed policy's four
  std::vector<Layer> q8_layers = {{512, 2560}, {512, 1024}, {512, 2048}, {512, 1536}};
  if (!q8_list.empty()) {
    q8_layers = parseLayers(q8_list);
    if (q8_layers.empty()) {
      std::fprintf(stderr, "bench_policy_kernels: --q8-layers '%s': expected OUTxIN,OUTxIN,...\n", q8_list.c_str());
      return 2;
    }
  }
  std::uniform_int_distribution<int> int8_value(-127, 127);
  std::vector<std::vector<int8_t>> q8_weights;
  std::vector<std::vector<float>> q8_scales, q8_biases;
  size_t q8_bytes = 0;
  for (const auto& l : q8_layers) {
    const int padded = K::q8_padded_in(l.in);
    std::vector<int8_t> q(static_cast<size_t>(l.out) * padded);
    for (auto& v : q) v = static_cast<int8_t>(int8_value(rng));
    q8_weights.push_back(q);
    q8_scales.push_back(std::vector<float>(static_cast<size_t>(l.out) * (padded / K::kQ8Group), 1e-3f));
    q8_biases.push_back(randoms(l.out));
    q8_bytes += q.size() + q8_scales.back().size() * 4;
  }
  std::vector<std::vector<uint16_t>> weights;
  std::vector<std::vector<float>> biases;
  size_t bytes = 0;
  for (const auto& l : layers) {
    const auto w = randoms(static_cast<size_t>(l.out) * l.in);
    std::vector<uint16_t> h(w.size());
    for (size_t i = 0; i < w.size(); ++i) h[i] = K::float_to_half(w[i]);
    weights.push_back(h);
    biases.push_back(randoms(l.out));
    bytes += h.size() * 2;
  }
  std::vector<float> x = randoms(4096), y(4096);
  for (const auto path : {K::Path::kAuto, K::Path::kScalar}) {
    const char* name = path == K::Path::kAuto ? "simd" : "scalar";
    const double chain = median_us(path == K::Path::kAuto ? repeats : 21, [&] {
      for (size_t k = 0; k < layers.size(); ++k)
        K::linear_f16(x.data(), 1, layers[k].in, weights[k].data(), biases[k].data(), layers[k].out, true, y.data(),
                      path);
    });
    std::printf("linear_f16_chain_us[%s]: %.1f  (%zu layers, %.1f MB of fp16 weights)\n", name, chain, layers.size(),
                bytes / 1e6);
    const double q8_chain = median_us(path == K::Path::kAuto ? repeats : 21, [&] {
      for (size_t k = 0; k < q8_layers.size(); ++k)
        K::linear_q8(x.data(), 1, q8_layers[k].in, q8_weights[k].data(), q8_scales[k].data(), q8_biases[k].data(),
                     q8_layers[k].out, true, y.data(), path);
    });
    std::printf("linear_q8_chain_us[%s]: %.1f  (%zu layers, %.1f MB of int8 weights and scales)\n", name, q8_chain,
                q8_layers.size(), q8_bytes / 1e6);
    const auto xin = randoms(64 * 120), w3 = randoms(64 * 64 * 3), b3 = randoms(64);
    std::vector<float> yc(64 * 120);
    const double conv = median_us(repeats, [&] {
      K::conv1d_k3(xin.data(), 64, 120, w3.data(), b3.data(), 64, xin.data(), true, yc.data(), path);
    });
    std::printf("conv1d_k3_64x120_us[%s]: %.1f\n", name, conv);
    std::vector<float> u(6 * 64 * 64);
    K::winograd_f43_weights(w3.data(), 64, 64, u.data());
    const double f43 = median_us(repeats, [&] {
      K::conv1d_k3_f43(xin.data(), 64, 120, u.data(), b3.data(), 64, xin.data(), true, yc.data(), path);
    });
    std::printf("conv1d_k3_f43_64x120_us[%s]: %.1f  (Winograd F(4, 3))\n", name, f43);
    const auto ranges = randoms(1080), w7 = randoms(64 * 7), b7 = randoms(64);
    const double stem = median_us(repeats, [&] {
      K::stem_conv_maxpool(ranges.data(), 1080, w7.data(), b7.data(), 64, yc.data(), path);
    });
    std::printf("stem_conv_maxpool_1080_us[%s]: %.1f\n", name, stem);
  }
  return 0;
}
