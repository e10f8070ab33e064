#include "dln/policy_kernels/networks.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dln::kernels {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw KernelError("policy network: " + what);
}

std::string layer_name(const Chain& chain, size_t i) { return chain.name + " layer " + std::to_string(i); }

void run_linear(const LinearLayer& l, const float* x, float* y) {
  if (l.w16) linear_f16(x, 1, l.in, l.w16, l.bias, l.out, l.relu, y);
  else linear_q8(x, 1, l.in, l.w8, l.scales, l.bias, l.out, l.relu, y);
}

// softmax in place, as torch computes it: exp(x - max) / sum
void softmax(float* x, int n) {
  float top = x[0];
  for (int i = 1; i < n; ++i) top = std::max(top, x[i]);
  float sum = 0.0f;
  for (int i = 0; i < n; ++i) sum += (x[i] = std::exp(x[i] - top));
  for (int i = 0; i < n; ++i) x[i] /= sum;
}

// attention over n features of `dim` values laid out one after the other in `concat`:
// weights = softmax(attention(concat)), then concat's k-th block is scaled by weights[k]
// in place (the paper's f_c = [w_1 f_1, ..., w_n f_n])
void attend(const Chain& attention, float* concat, int n, int dim, float* weights) {
  run_chain(attention, concat, weights);
  softmax(weights, n);   // a NaN input gives NaN weights (exp(NaN - max)): the caller sees it
  for (int k = 0; k < n; ++k) {
    float* block = concat + static_cast<size_t>(k) * dim;
    for (int j = 0; j < dim; ++j) block[j] *= weights[k];
  }
}

void check_chain_in(const Chain& chain, int in, const std::string& what) {
  require(chain.in() == in, chain.name + " takes " + std::to_string(chain.in()) + " inputs, " + what + " gives " +
                                std::to_string(in));
}

void check_chain_out(const Chain& chain, int out, const std::string& what) {
  require(chain.out() == out,
          chain.name + " gives " + std::to_string(chain.out()) + " outputs, " + what + " needs " + std::to_string(out));
}

}  // namespace

int Chain::widest() const {
  int widest = 0;
  for (const LinearLayer& l : layers) widest = std::max(widest, l.out);
  return widest;
}

int LidarResNetWeights::pooled_length() const { return stem_pooled_length(beams); }
int LidarResNetWeights::out_dim() const { return channels * (pooled_length() / 3); }

void check(const Chain& chain) {
  require(!chain.layers.empty(), chain.name + ": no layers");
  for (size_t i = 0; i < chain.layers.size(); ++i) {
    const LinearLayer& l = chain.layers[i];
    require(l.in > 0 && l.out > 0, layer_name(chain, i) + ": in and out must be positive");
    require(l.bias != nullptr, layer_name(chain, i) + ": no bias");
    require((l.w16 != nullptr) != (l.w8 != nullptr), layer_name(chain, i) + ": needs float16 or int8 weights (one)");
    require(l.w8 == nullptr || l.scales != nullptr, layer_name(chain, i) + ": int8 weights without scales");
    if (i > 0) {
      require(l.in == chain.layers[i - 1].out, layer_name(chain, i) + " takes " + std::to_string(l.in) +
                                                   " inputs, the layer before gives " +
                                                   std::to_string(chain.layers[i - 1].out));
    }
  }
}

void check(const LidarResNetWeights& lidar) {
  require(lidar.beams >= 7 && lidar.channels > 0, "lidar: beams >= 7 and channels > 0 required");
  require(lidar.pooled_length() >= 3, "lidar: too few beams for the average pool");
  require(lidar.stem_weight && lidar.stem_bias, "lidar: stem weights missing");
  for (int i = 0; i < 4; ++i) require(lidar.conv_u[i] && lidar.conv_bias[i], "lidar: convolution weights missing");
}

void check(const ConcatControllerNet& net) {
  check(net.lidar);
  check(net.head);
  check_chain_in(net.head, net.lidar.out_dim() + static_cast<int>(net.extra_scale.size()),
                 "the lidar map + the extra input");
  check_chain_out(net.head, 2, "(v, w)");
}

void check(const ProposedNet& net) {
  check(net.lidar);
  for (const Chain* c : {&net.f_r, &net.f_g, &net.f_h_rows, &net.f_h_fc, &net.f_o, &net.attention_a, &net.head_a,
                         &net.f_l, &net.attention_b, &net.head_b}) {
    check(*c);
  }
  require(net.plan_points > 0 && net.max_people > 0 && net.people_dim > 0 && net.future_steps > 0,
          "plan_points, max_people, people_dim and future_steps must be positive");
  const int dim = net.f_r.out();
  check_chain_in(net.f_r, net.lidar.out_dim(), "the lidar map");
  check_chain_in(net.f_g, 2 * net.plan_points, "G");
  check_chain_in(net.f_h_rows, net.people_dim, "a person's row");
  check_chain_in(net.f_h_fc, net.f_h_rows.out(), "the pooled rows");
  check_chain_in(net.f_o, 2, "the odometry");
  for (const Chain* c : {&net.f_g, &net.f_h_fc, &net.f_o, &net.f_l}) check_chain_out(*c, dim, "attention (like f_r)");
  check_chain_in(net.attention_a, 4 * dim, "[f_g, f_r, f_h, f_o]");
  check_chain_out(net.attention_a, 4, "a over 4 features");
  check_chain_in(net.head_a, 4 * dim, "f_c");
  check_chain_out(net.head_a, 4 * net.future_steps, "L");
  check_chain_in(net.f_l, 4 * net.future_steps, "L");
  check_chain_in(net.attention_b, 3 * dim, "[f_l, f_r, f_g]");
  check_chain_out(net.attention_b, 3, "b over 3 features");
  check_chain_in(net.head_b, 3 * dim, "f_v");
  check_chain_out(net.head_b, 2, "(v, w)");
}

void run_chain(const Chain& chain, const float* x, float* y) {
  const size_t n = chain.layers.size();
  if (n == 1) {
    run_linear(chain.layers[0], x, y);
    return;
  }
  const size_t widest = static_cast<size_t>(chain.widest());
  std::vector<float> ping(widest), pong(widest);
  const float* in = x;
  for (size_t i = 0; i < n; ++i) {
    float* out = i + 1 == n ? y : (i % 2 == 0 ? ping.data() : pong.data());
    run_linear(chain.layers[i], in, out);
    in = out;
  }
}

void lidar_resnet(const LidarResNetWeights& lidar, const float* ranges_net, float* out) {
  const int c = lidar.channels, length = lidar.pooled_length();
  const size_t size = static_cast<size_t>(c) * length;
  std::vector<float> x(size), y(size), z(size);
  stem_conv_maxpool(ranges_net, lidar.beams, lidar.stem_weight, lidar.stem_bias, c, x.data());
  conv1d_k3_f43(x.data(), c, length, lidar.conv_u[0], lidar.conv_bias[0], c, nullptr, true, y.data());
  conv1d_k3_f43(y.data(), c, length, lidar.conv_u[1], lidar.conv_bias[1], c, x.data(), true, z.data());
  conv1d_k3_f43(z.data(), c, length, lidar.conv_u[2], lidar.conv_bias[2], c, nullptr, true, y.data());
  conv1d_k3_f43(y.data(), c, length, lidar.conv_u[3], lidar.conv_bias[3], c, z.data(), true, x.data());
  avg_pool3(x.data(), c, length, out);
}

namespace {

void lidar_map(const LidarResNetWeights& lidar, float scale, const float* ranges, float* out) {
  std::vector<float> r(static_cast<size_t>(lidar.beams));
  for (int i = 0; i < lidar.beams; ++i) r[i] = ranges[i] * scale;
  lidar_resnet(lidar, r.data(), out);
}

}  // namespace

void concat_controller_forward(const ConcatControllerNet& net, const float* ranges, const float* extra, float* cmd) {
  const int map = net.lidar.out_dim(), extras = static_cast<int>(net.extra_scale.size());
  std::vector<float> concat(static_cast<size_t>(map + extras));
  lidar_map(net.lidar, net.lidar_scale, ranges, concat.data());
  for (int i = 0; i < extras; ++i) concat[map + i] = extra[i] * net.extra_scale[i];
  float out[2];
  run_chain(net.head, concat.data(), out);
  for (int i = 0; i < 2; ++i) cmd[i] = out[i] * net.cmd_scale[i];
}

void proposed_forward(const ProposedNet& net, const ProposedInput& in, const ProposedOutput& out) {
  const int dim = net.f_r.out();
  const size_t d = static_cast<size_t>(dim);
  // [f_g, f_r, f_h, f_o] side by side: attention a reads them so, f_c is them scaled
  std::vector<float> features(4 * d);
  float* f_g = features.data();
  float* f_r = f_g + d;
  float* f_h = f_r + d;
  float* f_o = f_h + d;

  std::vector<float> map(static_cast<size_t>(net.lidar.out_dim()));
  lidar_map(net.lidar, net.lidar_scale, in.ranges, map.data());
  run_chain(net.f_r, map.data(), f_r);

  std::vector<float> g(static_cast<size_t>(2 * net.plan_points));
  for (size_t i = 0; i < g.size(); ++i) g[i] = in.plan[i] * net.position_scale;
  run_chain(net.f_g, g.data(), f_g);

  // PointNet f_h: the shared MLP on the real rows only, max-pooled (ReLU outputs are >= 0,
  // so 0 is the max of no rows: nobody there gives fc(0), like the batched form)
  const int width = net.f_h_rows.out();
  std::vector<float> pooled(static_cast<size_t>(width), 0.0f), row(static_cast<size_t>(net.people_dim)),
      h(static_cast<size_t>(width));
  bool anyone = false;
  for (int p = 0; p < net.max_people; ++p) {
    if (!(in.people_mask[p] > 0.5f)) continue;
    const float* person = in.people + static_cast<size_t>(p) * net.people_dim;
    for (int i = 0; i < net.people_dim; ++i) row[i] = person[i] * net.position_scale;
    run_chain(net.f_h_rows, row.data(), h.data());
    if (!anyone) {
      pooled = h;
      anyone = true;
    } else {
      // NaN propagates as in torch's max
      for (int i = 0; i < width; ++i) pooled[i] = (std::isnan(h[i]) || h[i] > pooled[i]) ? h[i] : pooled[i];
    }
  }
  run_chain(net.f_h_fc, pooled.data(), f_h);

  const float odom[2] = {in.odom[0] * net.odom_scale[0], in.odom[1] * net.odom_scale[1]};
  run_chain(net.f_o, odom, f_o);

  std::vector<float> f_v(3 * d);   // [f_l, f_r, f_g] for the controller, before f_c scales them
  std::copy(f_r, f_r + d, f_v.data() + d);
  std::copy(f_g, f_g + d, f_v.data() + 2 * d);

  attend(net.attention_a, features.data(), 4, dim, out.a);
  const int plan_values = 4 * net.future_steps;
  run_chain(net.head_a, features.data(), out.local_plan);
  std::vector<float> l_in(static_cast<size_t>(plan_values));
  for (int i = 0; i < plan_values; ++i) {
    out.local_plan[i] *= net.plan_out_scale[i % 4];
    l_in[i] = out.local_plan[i] * net.plan_in_scale[i % 4];
  }

  run_chain(net.f_l, l_in.data(), f_v.data());
  attend(net.attention_b, f_v.data(), 3, dim, out.b);
  float cmd[2];
  run_chain(net.head_b, f_v.data(), cmd);
  for (int i = 0; i < 2; ++i) out.cmd[i] = cmd[i] * net.cmd_scale[i];
}

}  // namespace dln::kernels
