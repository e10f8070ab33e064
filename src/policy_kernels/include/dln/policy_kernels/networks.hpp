// Whole deployed policies at batch 1 on the kernels of kernels.hpp, in one call: the
// lidar ResNet, the Goal/Trajectory Controller (lidar map + an input, concatenated, an
// MLP head) and the proposed local planner + velocity controller (dln/learning/nets.py).
// Why: run as a TorchScript graph, the proposed policy spent 0.15 ms (warm caches) to
// 0.3 ms (cold) a call on the interpreter and on small tensor operations (scaling,
// stacking, softmax, views) between its 29 kernels; here those are a few plain loops.
//
// The networks hold pointers to weights owned by the caller (the TorchScript module's
// buffers); nothing is copied and nothing is kept between calls. `check` validates a
// network's sizes once and throws KernelError naming the layer; the forwards assume a
// checked network. The arithmetic is that of the kernels and of dln/learning/nets.py's
// forward (same order of scaling, ReLU, max-pool and softmax), so a fused call agrees
// with the layer-by-layer deployed model to float rounding (test_deploy.py).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dln/policy_kernels/kernels.hpp"

namespace dln::kernels {

// One deployed Linear (+ ReLU): float16 weights (w16 [out, in]) or int8 weights with a
// scale per kQ8Group (w8 [out, q8_padded_in(in)], scales [out, q8_padded_in(in) / 64]).
struct LinearLayer {
  int in = 0;
  int out = 0;
  const uint16_t* w16 = nullptr;
  const int8_t* w8 = nullptr;
  const float* scales = nullptr;
  const float* bias = nullptr;   // [out]
  bool relu = false;
};

// Layers applied in order (an nn.Sequential of Linear/ReLU).
struct Chain {
  std::string name;                 // for errors: "planner.f_g"
  std::vector<LinearLayer> layers;
  int in() const { return layers.empty() ? 0 : layers.front().in; }
  int out() const { return layers.empty() ? 0 : layers.back().out; }
  int widest() const;               // the largest output of any layer
};

// The lidar ResNet with its BatchNorms folded: stem conv 7/3 + ReLU + max-pool 3/3, two
// residual blocks of Winograd kernel-3 convolutions (u [6, channels, channels]), avg-pool 3/3.
struct LidarResNetWeights {
  int beams = 0;
  int channels = 0;
  const float* stem_weight = nullptr;   // [channels, 7]
  const float* stem_bias = nullptr;     // [channels]
  const float* conv_u[4] = {};          // block1.conv1, block1.conv2, block2.conv1, block2.conv2
  const float* conv_bias[4] = {};
  int pooled_length() const;            // stem output length (120 for 1080 beams)
  int out_dim() const;                  // channels * pooled_length / 3 (2560 for 1080 beams)
};

// GC and TC: cmd = head(concat(lidar(ranges * lidar_scale), extra * extra_scale)) * cmd_scale.
struct ConcatControllerNet {
  LidarResNetWeights lidar;
  Chain head;
  float lidar_scale = 1.0f;
  std::vector<float> extra_scale;   // one per extra input (GC: 3 sub-goal values; TC: 2 per plan point)
  float cmd_scale[2] = {1.0f, 1.0f};
};

// The proposed policy (paper III-B, III-C): local planner -> velocity controller.
struct ProposedNet {
  LidarResNetWeights lidar;
  Chain f_r, f_g, f_h_rows, f_h_fc, f_o, attention_a, head_a;   // local planner (head_a: to L)
  Chain f_l, attention_b, head_b;                               // velocity controller (head_b: to v, w)
  int plan_points = 0;      // G's points (f_g takes 2 per point)
  int max_people = 0;       // P rows of the people input
  int people_dim = 0;       // 2 k values per row
  int future_steps = 0;     // L's poses (4 values each)
  float lidar_scale = 1.0f;
  float position_scale = 1.0f;
  float odom_scale[2] = {1.0f, 1.0f};
  float cmd_scale[2] = {1.0f, 1.0f};
  float plan_out_scale[4] = {1.0f, 1.0f, 1.0f, 1.0f};   // head_a's output -> L (x, y m; cos, sin)
  float plan_in_scale[4] = {1.0f, 1.0f, 1.0f, 1.0f};    // L -> f_l's input
};

struct ProposedInput {
  const float* ranges = nullptr;        // [beams] m
  const float* plan = nullptr;          // [plan_points, 2] m, robot frame
  const float* odom = nullptr;          // [2] v m/s, w rad/s
  const float* people = nullptr;        // [max_people, people_dim] m
  const float* people_mask = nullptr;   // [max_people], > 0.5 = a real person
};

struct ProposedOutput {
  float* cmd = nullptr;          // [2]
  float* local_plan = nullptr;   // [future_steps, 4]
  float* a = nullptr;            // [4]
  float* b = nullptr;            // [3]
};

void check(const Chain& chain);
void check(const LidarResNetWeights& lidar);
void check(const ConcatControllerNet& net);
void check(const ProposedNet& net);

// y = chain(x): x [chain.in()], y [chain.out()].
void run_chain(const Chain& chain, const float* x, float* y);
// out [lidar.out_dim()] from ranges already in network units [lidar.beams].
void lidar_resnet(const LidarResNetWeights& lidar, const float* ranges_net, float* out);
// cmd [2] from ranges [beams] m and extra [extra_scale.size()].
void concat_controller_forward(const ConcatControllerNet& net, const float* ranges, const float* extra, float* cmd);
void proposed_forward(const ProposedNet& net, const ProposedInput& in, const ProposedOutput& out);

}  // namespace dln::kernels
