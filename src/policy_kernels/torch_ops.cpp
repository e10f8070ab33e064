// TorchScript operators over the policy kernels (torch.ops.dln.*), loaded by
// dln/learning/deploy.py with torch.ops.load_library. Thin: checks dtypes and shapes, hands raw
// pointers to dln::kernels, and turns KernelError into a Python-visible error.
#include <ATen/ATen.h>
#include <torch/library.h>

#include <tuple>

#include "dln/policy_kernels/kernels.hpp"
#include "dln/policy_kernels/networks.hpp"

namespace {

namespace K = dln::kernels;

void check_float(const at::Tensor& t, const char* name) {
  TORCH_CHECK(t.scalar_type() == at::kFloat, "dln: ", name, " must be float32, got ", t.scalar_type());
  TORCH_CHECK(t.device().is_cpu(), "dln: ", name, " must be on the CPU");
}

// x [..., in] float32; weight [out, in] float16; bias [out] float32 -> [..., out]
at::Tensor linear_f16(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias, bool relu) {
  check_float(x, "x");
  check_float(bias, "bias");
  TORCH_CHECK(weight.scalar_type() == at::kHalf && weight.dim() == 2, "dln: weight must be a 2-D float16 tensor");
  const int64_t out = weight.size(0), in = weight.size(1);
  TORCH_CHECK(x.dim() >= 1 && x.size(-1) == in, "dln: x's last size ", x.size(-1), " differs from weight's ", in);
  TORCH_CHECK(bias.dim() == 1 && bias.size(0) == out, "dln: bias must have ", out, " values");
  const at::Tensor xc = x.contiguous(), wc = weight.contiguous(), bc = bias.contiguous();
  std::vector<int64_t> shape(x.sizes().begin(), x.sizes().end());
  shape.back() = out;
  at::Tensor y = at::empty(shape, x.options());
  const int64_t rows = in ? xc.numel() / in : 0;
  if (rows == 0) return y;
  K::linear_f16(xc.data_ptr<float>(), static_cast<int>(rows), static_cast<int>(in),
                reinterpret_cast<const uint16_t*>(wc.data_ptr<at::Half>()), bc.data_ptr<float>(),
                static_cast<int>(out), relu, y.data_ptr<float>());
  return y;
}

// x [..., in] float32; weight [out, padded_in] int8; scales [out, padded_in / 64] float32;
// bias [out] float32 -> [..., out] (dln::kernels::linear_q8)
at::Tensor linear_q8(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& scales, const at::Tensor& bias,
                     bool relu) {
  check_float(x, "x");
  check_float(scales, "scales");
  check_float(bias, "bias");
  TORCH_CHECK(weight.scalar_type() == at::kChar && weight.dim() == 2, "dln: weight must be a 2-D int8 tensor");
  TORCH_CHECK(x.dim() >= 1 && x.size(-1) > 0, "dln: x must have a non-empty last dimension");
  const int64_t out = weight.size(0), in = x.size(-1), padded = K::q8_padded_in(static_cast<int>(in));
  TORCH_CHECK(weight.size(1) == padded, "dln: x's last size ", in, " needs weight rows of ", padded,
              " (padded to 64), got ", weight.size(1));
  TORCH_CHECK(scales.dim() == 2 && scales.size(0) == out && scales.size(1) == padded / K::kQ8Group,
              "dln: scales must be [", out, ", ", padded / K::kQ8Group, "]");
  TORCH_CHECK(bias.dim() == 1 && bias.size(0) == out, "dln: bias must have ", out, " values");
  const at::Tensor xc = x.contiguous(), wc = weight.contiguous(), sc = scales.contiguous(), bc = bias.contiguous();
  std::vector<int64_t> shape(x.sizes().begin(), x.sizes().end());
  shape.back() = out;
  at::Tensor y = at::empty(shape, x.options());
  const int64_t rows = xc.numel() / in;
  if (rows == 0) return y;
  K::linear_q8(xc.data_ptr<float>(), static_cast<int>(rows), static_cast<int>(in), wc.data_ptr<int8_t>(),
               sc.data_ptr<float>(), bc.data_ptr<float>(), static_cast<int>(out), relu, y.data_ptr<float>());
  return y;
}

// The kernel-3 convolutions' common part: checks x, bias and the residual against the
// filter's c_out, then runs `kernel` (direct or Winograd) per batch item.
using ConvKernel = void (*)(const float* x, int c_in, int length, const float* filter, const float* bias, int c_out,
                            const float* residual, bool relu, float* y, K::Path path);

at::Tensor conv_k3_batched(const char* op, ConvKernel kernel, const at::Tensor& x, const at::Tensor& filter,
                           int64_t c_out, const at::Tensor& bias, const c10::optional<at::Tensor>& residual,
                           bool relu) {
  check_float(bias, "bias");
  const int64_t batch = x.size(0), c_in = x.size(1), length = x.size(2);
  TORCH_CHECK(bias.dim() == 1 && bias.size(0) == c_out, "dln: ", op, " bias must have ", c_out, " values");
  at::Tensor res;
  if (residual.has_value()) {
    res = residual->contiguous();
    check_float(res, "residual");
    TORCH_CHECK(res.dim() == 3 && res.size(0) == batch && res.size(1) == c_out && res.size(2) == length,
                "dln: ", op, " residual must be [", batch, ", ", c_out, ", ", length, "]");
  }
  const at::Tensor xc = x.contiguous(), fc = filter.contiguous(), bc = bias.contiguous();
  at::Tensor y = at::empty({batch, c_out, length}, x.options());
  for (int64_t b = 0; b < batch; ++b) {
    kernel(xc.data_ptr<float>() + b * c_in * length, static_cast<int>(c_in), static_cast<int>(length),
           fc.data_ptr<float>(), bc.data_ptr<float>(), static_cast<int>(c_out),
           res.defined() ? res.data_ptr<float>() + b * c_out * length : nullptr, relu,
           y.data_ptr<float>() + b * c_out * length, K::Path::kAuto);
  }
  return y;
}

// x [B, c_in, L]; weight [c_out, c_in, 3]; bias [c_out]; residual [B, c_out, L] or None
at::Tensor conv1d_k3(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias,
                     const c10::optional<at::Tensor>& residual, bool relu) {
  check_float(x, "x");
  check_float(weight, "weight");
  TORCH_CHECK(x.dim() == 3, "dln: conv1d_k3 x must be [B, C, L]");
  TORCH_CHECK(weight.dim() == 3 && weight.size(2) == 3 && weight.size(1) == x.size(1),
              "dln: conv1d_k3 weight must be [c_out, ", x.size(1), ", 3]");
  return conv_k3_batched("conv1d_k3", &K::conv1d_k3, x, weight, weight.size(0), bias, residual, relu);
}

// weight [c_out, c_in, 3] -> u [6, c_out, c_in] (Winograd F(4, 3) filter transform)
at::Tensor winograd_f43_weights(const at::Tensor& weight) {
  check_float(weight, "weight");
  TORCH_CHECK(weight.dim() == 3 && weight.size(2) == 3, "dln: winograd_f43_weights weight must be [c_out, c_in, 3]");
  const at::Tensor wc = weight.contiguous();
  at::Tensor u = at::empty({6, weight.size(0), weight.size(1)}, weight.options());
  K::winograd_f43_weights(wc.data_ptr<float>(), static_cast<int>(weight.size(0)), static_cast<int>(weight.size(1)),
                          u.data_ptr<float>());
  return u;
}

// x [B, c_in, L]; u [6, c_out, c_in]; bias [c_out]; residual [B, c_out, L] or None
at::Tensor conv1d_k3_f43(const at::Tensor& x, const at::Tensor& u, const at::Tensor& bias,
                         const c10::optional<at::Tensor>& residual, bool relu) {
  check_float(x, "x");
  check_float(u, "u");
  TORCH_CHECK(x.dim() == 3, "dln: conv1d_k3_f43 x must be [B, C, L]");
  TORCH_CHECK(u.dim() == 3 && u.size(0) == 6 && u.size(2) == x.size(1),
              "dln: conv1d_k3_f43 u must be [6, c_out, ", x.size(1), "]");
  return conv_k3_batched("conv1d_k3_f43", &K::conv1d_k3_f43, x, u, u.size(1), bias, residual, relu);
}

// ranges [B, L]; weight [c_out, 1, 7] or [c_out, 7]; bias [c_out] -> [B, c_out, pooled]
at::Tensor stem_conv_maxpool(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias) {
  check_float(x, "x");
  check_float(weight, "weight");
  check_float(bias, "bias");
  TORCH_CHECK(x.dim() == 2 && x.size(1) >= 7, "dln: stem x must be [B, L] with L >= 7");
  const int64_t c_out = weight.size(0);
  TORCH_CHECK(weight.numel() == c_out * 7, "dln: stem weight must be [c_out, 1, 7]");
  TORCH_CHECK(bias.dim() == 1 && bias.size(0) == c_out, "dln: stem bias must have ", c_out, " values");
  const int64_t batch = x.size(0), length = x.size(1);
  const int64_t pooled = K::stem_pooled_length(static_cast<int>(length));
  const at::Tensor xc = x.contiguous(), wc = weight.contiguous(), bc = bias.contiguous();
  at::Tensor y = at::empty({batch, c_out, pooled}, x.options());
  for (int64_t b = 0; b < batch; ++b) {
    K::stem_conv_maxpool(xc.data_ptr<float>() + b * length, static_cast<int>(length), wc.data_ptr<float>(),
                         bc.data_ptr<float>(), static_cast<int>(c_out), y.data_ptr<float>() + b * c_out * pooled);
  }
  return y;
}

// x [B, C, L] -> [B, C * (L / 3)]: average pool 3/3, flattened (the ResNet's output map)
at::Tensor avg_pool3_flatten(const at::Tensor& x) {
  check_float(x, "x");
  TORCH_CHECK(x.dim() == 3 && x.size(2) >= 3, "dln: avg_pool3_flatten x must be [B, C, L] with L >= 3");
  const int64_t batch = x.size(0), channels = x.size(1), length = x.size(2), pooled = length / 3;
  const at::Tensor xc = x.contiguous();
  at::Tensor y = at::empty({batch, channels * pooled}, x.options());
  for (int64_t b = 0; b < batch; ++b) {
    K::avg_pool3(xc.data_ptr<float>() + b * channels * length, static_cast<int>(channels), static_cast<int>(length),
                 y.data_ptr<float>() + b * channels * pooled);
  }
  return y;
}


// ---- whole networks ------------------------------------------------------------------

const float* float_data(const at::Tensor& t, const char* name) {
  check_float(t, name);
  TORCH_CHECK(t.is_contiguous(), "dln: ", name, " must be contiguous");
  return t.data_ptr<float>();
}

// lidar: stem weight [c, 1, 7], stem bias [c], then (u [6, c, c], bias [c]) x 4
K::LidarResNetWeights lidar_from(at::TensorList lidar, int64_t beams) {
  TORCH_CHECK(lidar.size() == 10, "dln: lidar weights must be 10 tensors (stem weight and bias, 4 x u and bias), got ",
              lidar.size());
  K::LidarResNetWeights w;
  w.beams = static_cast<int>(beams);
  w.channels = static_cast<int>(lidar[0].size(0));
  TORCH_CHECK(lidar[0].numel() == w.channels * 7, "dln: lidar stem weight must be [c, 1, 7]");
  TORCH_CHECK(lidar[1].numel() == w.channels, "dln: lidar stem bias must have ", w.channels, " values");
  w.stem_weight = float_data(lidar[0], "lidar stem weight");
  w.stem_bias = float_data(lidar[1], "lidar stem bias");
  for (int i = 0; i < 4; ++i) {
    const at::Tensor& u = lidar[2 + 2 * i];
    TORCH_CHECK(u.dim() == 3 && u.size(0) == 6 && u.size(1) == w.channels && u.size(2) == w.channels,
                "dln: lidar convolution ", i, " u must be [6, ", w.channels, ", ", w.channels, "]");
    TORCH_CHECK(lidar[3 + 2 * i].numel() == w.channels, "dln: lidar convolution ", i, " bias must have ", w.channels,
                " values");
    w.conv_u[i] = float_data(u, "lidar convolution u");
    w.conv_bias[i] = float_data(lidar[3 + 2 * i], "lidar convolution bias");
  }
  return w;
}

// linear: 3 tensors per layer (weight float16 [out, in] or int8 [out, padded in]; scales
// float32 [out, padded in / 64], empty for float16; bias [out]); layers: 2 ints per layer
// (in, relu); lengths: layers per chain, in the order of `names`
std::vector<K::Chain> chains_from(at::TensorList linear, at::IntArrayRef layers, at::IntArrayRef lengths,
                                  const std::vector<const char*>& names) {
  TORCH_CHECK(lengths.size() == names.size(), "dln: expected ", names.size(), " chains, got ", lengths.size());
  int64_t total = 0;
  for (int64_t n : lengths) total += n;
  TORCH_CHECK(static_cast<int64_t>(linear.size()) == 3 * total && static_cast<int64_t>(layers.size()) == 2 * total,
              "dln: ", total, " layers need ", 3 * total, " tensors and ", 2 * total, " ints, got ", linear.size(), " and ",
              layers.size());
  std::vector<K::Chain> chains;
  int64_t k = 0;
  for (size_t c = 0; c < names.size(); ++c) {
    K::Chain chain;
    chain.name = names[c];
    for (int64_t i = 0; i < lengths[c]; ++i, ++k) {
      const at::Tensor &weight = linear[3 * k], &scales = linear[3 * k + 1], &bias = linear[3 * k + 2];
      K::LinearLayer l;
      l.in = static_cast<int>(layers[2 * k]);
      l.relu = layers[2 * k + 1] != 0;
      TORCH_CHECK(weight.dim() == 2 && weight.is_contiguous(), "dln: ", names[c], " layer ", i,
                  ": weight must be a contiguous 2-D tensor");
      l.out = static_cast<int>(weight.size(0));
      if (weight.scalar_type() == at::kHalf) {
        TORCH_CHECK(weight.size(1) == l.in, "dln: ", names[c], " layer ", i, ": weight must be [", l.out, ", ", l.in, "]");
        l.w16 = reinterpret_cast<const uint16_t*>(weight.data_ptr<at::Half>());
      } else {
        TORCH_CHECK(weight.scalar_type() == at::kChar, "dln: ", names[c], " layer ", i, ": weight must be float16 or int8");
        const int padded = K::q8_padded_in(l.in);
        TORCH_CHECK(weight.size(1) == padded, "dln: ", names[c], " layer ", i, ": int8 weight must be [", l.out, ", ",
                    padded, "]");
        TORCH_CHECK(scales.dim() == 2 && scales.size(0) == l.out && scales.size(1) == padded / K::kQ8Group,
                    "dln: ", names[c], " layer ", i, ": scales must be [", l.out, ", ", padded / K::kQ8Group, "]");
        l.w8 = weight.data_ptr<int8_t>();
        l.scales = float_data(scales, "scales");
      }
      TORCH_CHECK(bias.numel() == l.out, "dln: ", names[c], " layer ", i, ": bias must have ", l.out, " values");
      l.bias = float_data(bias, "bias");
      chain.layers.push_back(l);
    }
    chains.push_back(std::move(chain));
  }
  return chains;
}

// the scale tensors' values, concatenated, with their expected count
std::vector<float> scales_from(at::TensorList scales, size_t expected, const char* what) {
  std::vector<float> values;
  for (const at::Tensor& t : scales) {
    const at::Tensor c = t.contiguous();
    check_float(c, "scale");
    values.insert(values.end(), c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  }
  TORCH_CHECK(values.size() == expected, "dln: ", what, " scales must hold ", expected, " values, got ", values.size());
  return values;
}

at::Tensor contiguous_float(const at::Tensor& t, const char* name) {
  check_float(t, name);
  return t.contiguous();
}

// The proposed policy. scales: lidar (1), position (1), odom (2), cmd (2), the planner's
// plan scale (4: head output -> L), the controller's (4: L -> f_l input).
std::tuple<at::Tensor, at::Tensor, at::Tensor, at::Tensor> proposed_forward(
    const at::Tensor& ranges, const at::Tensor& plan, const at::Tensor& odom, const at::Tensor& people,
    const at::Tensor& people_mask, at::TensorList lidar, at::TensorList linear, at::IntArrayRef layers,
    at::IntArrayRef chain_lengths, at::TensorList scales) {
  TORCH_CHECK(ranges.dim() == 2, "dln: proposed_forward ranges must be [B, beams]");
  const int64_t batch = ranges.size(0), beams = ranges.size(1);
  TORCH_CHECK(plan.dim() == 3 && plan.size(0) == batch && plan.size(2) == 2, "dln: plan must be [B, points, 2]");
  TORCH_CHECK(odom.dim() == 2 && odom.size(0) == batch && odom.size(1) == 2, "dln: odom must be [B, 2]");
  TORCH_CHECK(people.dim() == 3 && people.size(0) == batch, "dln: people must be [B, P, 2k]");
  TORCH_CHECK(people_mask.dim() == 2 && people_mask.size(0) == batch && people_mask.size(1) == people.size(1),
              "dln: people_mask must be [B, ", people.size(1), "]");
  K::ProposedNet net;
  net.lidar = lidar_from(lidar, beams);
  std::vector<K::Chain> c = chains_from(linear, layers, chain_lengths,
                                        {"planner.f_r", "planner.f_g", "planner.f_h.rows", "planner.f_h.fc",
                                         "planner.f_o", "planner.attention", "planner.head", "controller.f_l",
                                         "controller.attention", "controller.head"});
  net.f_r = c[0], net.f_g = c[1], net.f_h_rows = c[2], net.f_h_fc = c[3], net.f_o = c[4];
  net.attention_a = c[5], net.head_a = c[6], net.f_l = c[7], net.attention_b = c[8], net.head_b = c[9];
  net.plan_points = static_cast<int>(plan.size(1));
  net.max_people = static_cast<int>(people.size(1));
  net.people_dim = static_cast<int>(people.size(2));
  net.future_steps = net.head_a.out() / 4;
  const std::vector<float> s = scales_from(scales, 14, "proposed_forward");
  net.lidar_scale = s[0];
  net.position_scale = s[1];
  std::copy(s.begin() + 2, s.begin() + 4, net.odom_scale);
  std::copy(s.begin() + 4, s.begin() + 6, net.cmd_scale);
  std::copy(s.begin() + 6, s.begin() + 10, net.plan_out_scale);
  std::copy(s.begin() + 10, s.begin() + 14, net.plan_in_scale);
  try {
    TORCH_CHECK(net.head_a.out() % 4 == 0, "dln: planner.head must give 4 values per pose");
    K::check(net);
  } catch (const K::KernelError& e) {
    TORCH_CHECK(false, "dln: ", e.what());
  }
  const at::Tensor rc = contiguous_float(ranges, "ranges"), pc = contiguous_float(plan, "plan"),
                   oc = contiguous_float(odom, "odom"), hc = contiguous_float(people, "people"),
                   mc = contiguous_float(people_mask, "people_mask");
  at::Tensor cmd = at::empty({batch, 2}, ranges.options());
  at::Tensor local_plan = at::empty({batch, net.future_steps, 4}, ranges.options());
  at::Tensor a = at::empty({batch, 4}, ranges.options()), b = at::empty({batch, 3}, ranges.options());
  for (int64_t i = 0; i < batch; ++i) {
    K::ProposedInput in;
    in.ranges = rc.data_ptr<float>() + i * beams;
    in.plan = pc.data_ptr<float>() + i * 2 * net.plan_points;
    in.odom = oc.data_ptr<float>() + i * 2;
    in.people = hc.data_ptr<float>() + i * net.max_people * net.people_dim;
    in.people_mask = mc.data_ptr<float>() + i * net.max_people;
    K::ProposedOutput out;
    out.cmd = cmd.data_ptr<float>() + i * 2;
    out.local_plan = local_plan.data_ptr<float>() + i * 4 * net.future_steps;
    out.a = a.data_ptr<float>() + i * 4;
    out.b = b.data_ptr<float>() + i * 3;
    K::proposed_forward(net, in, out);
  }
  return {cmd, local_plan, a, b};
}

// GC and TC. extra [B, ...] (flattened per row); scales: lidar (1), extra (1 for all
// values or one per value), cmd (2). Returns (cmd [B, 2], an empty [B, 0] attention: the baselines have none).
std::tuple<at::Tensor, at::Tensor> concat_controller_forward(const at::Tensor& ranges, const at::Tensor& extra,
                                                             at::TensorList lidar, at::TensorList linear,
                                                             at::IntArrayRef layers, at::TensorList scales) {
  TORCH_CHECK(ranges.dim() == 2, "dln: concat_controller_forward ranges must be [B, beams]");
  const int64_t batch = ranges.size(0), beams = ranges.size(1);
  TORCH_CHECK(extra.dim() >= 2 && extra.size(0) == batch, "dln: extra must be [B, ...]");
  const int64_t extras = batch ? extra.numel() / batch : 0;
  K::ConcatControllerNet net;
  net.lidar = lidar_from(lidar, beams);
  net.head = chains_from(linear, layers, {static_cast<int64_t>(layers.size() / 2)}, {"head"})[0];
  // one extra scale for all values (TC: positions / 5 m) or one per value (GC)
  const size_t given = scales.size() == 3 ? static_cast<size_t>(scales[1].numel()) : 0;
  const std::vector<float> s =
      scales_from(scales, 3 + (given == 1 ? 1 : static_cast<size_t>(extras)), "concat_controller_forward");
  net.lidar_scale = s[0];
  if (given == 1) net.extra_scale.assign(static_cast<size_t>(extras), s[1]);
  else net.extra_scale.assign(s.begin() + 1, s.end() - 2);
  std::copy(s.end() - 2, s.end(), net.cmd_scale);
  try {
    K::check(net);
  } catch (const K::KernelError& e) {
    TORCH_CHECK(false, "dln: ", e.what());
  }
  const at::Tensor rc = contiguous_float(ranges, "ranges"), ec = contiguous_float(extra, "extra");
  at::Tensor cmd = at::empty({batch, 2}, ranges.options());
  for (int64_t i = 0; i < batch; ++i) {
    K::concat_controller_forward(net, rc.data_ptr<float>() + i * beams, ec.data_ptr<float>() + i * extras,
                                 cmd.data_ptr<float>() + i * 2);
  }
  return {cmd, at::empty({batch, 0}, ranges.options())};
}

}  // namespace

TORCH_LIBRARY(dln, m) {
  m.def("linear_f16(Tensor x, Tensor weight, Tensor bias, bool relu) -> Tensor", &linear_f16);
  m.def("linear_q8(Tensor x, Tensor weight, Tensor scales, Tensor bias, bool relu) -> Tensor", &linear_q8);
  m.def("conv1d_k3(Tensor x, Tensor weight, Tensor bias, Tensor? residual, bool relu) -> Tensor", &conv1d_k3);
  m.def("winograd_f43_weights(Tensor weight) -> Tensor", &winograd_f43_weights);
  m.def("conv1d_k3_f43(Tensor x, Tensor u, Tensor bias, Tensor? residual, bool relu) -> Tensor", &conv1d_k3_f43);
  m.def("stem_conv_maxpool(Tensor x, Tensor weight, Tensor bias) -> Tensor", &stem_conv_maxpool);
  m.def("avg_pool3_flatten(Tensor x) -> Tensor", &avg_pool3_flatten);
  m.def("proposed_forward(Tensor ranges, Tensor plan, Tensor odom, Tensor people, Tensor people_mask, "
        "Tensor[] lidar, Tensor[] linear, int[] layers, int[] chain_lengths, Tensor[] scales) "
        "-> (Tensor, Tensor, Tensor, Tensor)",
        &proposed_forward);
  m.def("concat_controller_forward(Tensor ranges, Tensor extra, Tensor[] lidar, Tensor[] linear, int[] layers, "
        "Tensor[] scales) -> (Tensor, Tensor)",
        &concat_controller_forward);
}
