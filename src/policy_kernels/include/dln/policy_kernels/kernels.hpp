// Batch-1 inference kernels for the exported policies (dln/learning/deploy.py), ROS- and
// torch-free. Why they exist: at batch 1 the policies are memory-bound matrix-vector
// products (4.6 M weights, 17.6 MB in fp32, twice this CPU's 8 MB L3) plus small 1-D
// convolutions that torch runs through a generic im2col path. These kernels read
// linear weights stored as IEEE binary16 (half the bytes; every product and sum in fp32)
// or, for the largest layers, as int8 with a scale per 64 (linear_q8: a quarter of the
// bytes, exact integer sums), and run the lidar ResNet's convolutions directly or by
// Winograd's F(4, 3), with bias, residual and ReLU fused.
//
// Layouts are row-major and contiguous. Every function checks its sizes and throws
// KernelError naming the argument; none keeps state, and only the convolutions, the stem
// and linear_q8 allocate on the heap (scratch: a padded or rounded copy of the input and,
// for Winograd, its transforms).
// AVX2+FMA+F16C code paths are chosen at run time; elsewhere a scalar path gives the same
// results up to float summation order.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace dln::kernels {

class KernelError : public std::invalid_argument {
 public:
  explicit KernelError(const std::string& what) : std::invalid_argument(what) {}
};

// IEEE binary16 <-> binary32 (round to nearest even), bit-exact with F16C and torch's .half().
uint16_t float_to_half(float value);
float half_to_float(uint16_t bits);

// Which code path runs: kAuto picks AVX2/FMA/F16C where the CPU has them, kScalar is the
// portable reference (tests compare the two).
enum class Path { kAuto, kScalar };
// True when kAuto runs the AVX2/FMA/F16C code on this CPU.
bool simd_available();

// y[n, o] = act(bias[o] + sum_i weight[o, i] * x[n, i]) for n < rows.
// x [rows, in] fp32, weight [out, in] binary16 bits, bias [out] fp32 or nullptr, y [rows, out].
void linear_f16(const float* x, int rows, int in, const uint16_t* weight, const float* bias, int out,
                bool relu, float* y, Path path = Path::kAuto);

// Group-quantised linear layer (int8 weights, int16 activations, one scale per 64 weights):
// half the bytes of linear_f16 and, on AVX2, integer multiply-adds instead of conversions.
// weight [out, padded_in] int8 with padded_in = q8_padded_in(in) (zeros past `in`);
// scales [out, padded_in / kQ8Group] fp32: weight[o, i] stands for q[o, i] * scales[o, i / 64].
// Each input row is rounded to int16 with its own scale max|x| / 32767 (relative error
// <= 1.5e-5 of the row's largest value); sums are exact in int32 within a group, then
// y[n, o] = act(bias[o] + sx[n] * sum_g scales[o, g] * isum[n, o, g]).
// A row holding NaN or inf gives NaN outputs (the caller's safety checks see them).
constexpr int kQ8Group = 64;
int q8_padded_in(int in);   // in rounded up to a multiple of kQ8Group
void linear_q8(const float* x, int rows, int in, const int8_t* weight, const float* scales, const float* bias,
               int out, bool relu, float* y, Path path = Path::kAuto);

// 1-D convolution, kernel 3, stride 1, zero padding 1 (length kept), per batch item:
// y[c_out, t] = act(bias[c_out] + sum_{c_in, k} weight[c_out, c_in, k] * x[c_in, t + k - 1]
//                   (+ residual[c_out, t])).
// x [c_in, length], weight [c_out, c_in, 3], bias [c_out], residual [c_out, length] or nullptr.
void conv1d_k3(const float* x, int c_in, int length, const float* weight, const float* bias, int c_out,
               const float* residual, bool relu, float* y, Path path = Path::kAuto);

// The same convolution by Winograd's minimal filtering F(4, 3): each run of 4 outputs from
// 6 transformed inputs, 6 multiply-adds per (c_out, c_in) where the direct form needs 12;
// the transform costs rounding of about 1e-6 of the values' magnitude (tests bound it).
// winograd_f43_weights turns weight [c_out, c_in, 3] into u [6, c_out, c_in] (once, at
// deploy time); conv1d_k3_f43 takes u in place of weight, otherwise as conv1d_k3.
void winograd_f43_weights(const float* weight, int c_out, int c_in, float* u);
void conv1d_k3_f43(const float* x, int c_in, int length, const float* u, const float* bias, int c_out,
                   const float* residual, bool relu, float* y, Path path = Path::kAuto);

// The lidar ResNet's stem: conv kernel 7, stride 3, zero padding 3, one input channel,
// + bias, ReLU, then max-pool 3/3. x [length]; weight [c_out, 7]; y [c_out, pooled_length(length)].
int stem_conv_length(int length);     // conv output length: (length + 6 - 7) / 3 + 1
int stem_pooled_length(int length);   // stem_conv_length / 3 (floor, like MaxPool1d(3, 3))
void stem_conv_maxpool(const float* x, int length, const float* weight, const float* bias, int c_out, float* y,
                       Path path = Path::kAuto);

// Average pool 3/3 along the last axis (floor): x [channels, length] -> y [channels, length / 3].
void avg_pool3(const float* x, int channels, int length, float* y);

}  // namespace dln::kernels
