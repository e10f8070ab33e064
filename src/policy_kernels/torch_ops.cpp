// TorchScript operators over the policy kernels (torch.ops.dln.*), loaded by
// models/deploy.py with torch.ops.load_library. Thin: checks dtypes and shapes, hands raw
// pointers to dln::kernels, and turns KernelError into a Python-visible error.
#include <ATen/ATen.h>
#include <torch/library.h>

#include "dln/policy_kernels/kernels.hpp"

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

}  // namespace

TORCH_LIBRARY(dln, m) {
  m.def("linear_f16(Tensor x, Tensor weight, Tensor bias, bool relu) -> Tensor", &linear_f16);
  m.def("linear_q8(Tensor x, Tensor weight, Tensor scales, Tensor bias, bool relu) -> Tensor", &linear_q8);
  m.def("conv1d_k3(Tensor x, Tensor weight, Tensor bias, Tensor? residual, bool relu) -> Tensor", &conv1d_k3);
  m.def("winograd_f43_weights(Tensor weight) -> Tensor", &winograd_f43_weights);
  m.def("conv1d_k3_f43(Tensor x, Tensor u, Tensor bias, Tensor? residual, bool relu) -> Tensor", &conv1d_k3_f43);
  m.def("stem_conv_maxpool(Tensor x, Tensor weight, Tensor bias) -> Tensor", &stem_conv_maxpool);
  m.def("avg_pool3_flatten(Tensor x) -> Tensor", &avg_pool3_flatten);
}
