#include "dln/policy_kernels/kernels.hpp"

// The AVX2 / FMA / F16C paths exist on x86 only (chosen at run time by simd_available());
// elsewhere (ARM: a Jetson, a Raspberry Pi), or with DLN_PORTABLE_KERNELS, the portable
// scalar paths run, with the same results up to float summation order.
#if (defined(__x86_64__) || defined(__i386__)) && !defined(DLN_PORTABLE_KERNELS)
#define DLN_X86_SIMD 1
#include <immintrin.h>
#else
#define DLN_X86_SIMD 0
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

namespace dln::kernels {
namespace {

#define DLN_SIMD __attribute__((target("avx2,fma,f16c")))

void require(bool ok, const char* what) {
  if (!ok) throw KernelError(std::string("policy kernels: ") + what);
}

bool use_simd(Path path) { return path == Path::kAuto && simd_available(); }

// ---- scalar reference paths -----------------------------------------------------------

void linear_f16_scalar(const float* x, int rows, int in, const uint16_t* weight, const float* bias, int out,
                       bool relu, float* y) {
  for (int n = 0; n < rows; ++n) {
    const float* xn = x + static_cast<size_t>(n) * in;
    for (int o = 0; o < out; ++o) {
      const uint16_t* w = weight + static_cast<size_t>(o) * in;
      float sum = 0.0f;
      for (int i = 0; i < in; ++i) sum += half_to_float(w[i]) * xn[i];
      sum += bias ? bias[o] : 0.0f;
      y[static_cast<size_t>(n) * out + o] = relu ? std::max(sum, 0.0f) : sum;
    }
  }
}

void conv1d_k3_scalar(const float* x, int c_in, int length, const float* weight, const float* bias, int c_out,
                      const float* residual, bool relu, float* y) {
  for (int o = 0; o < c_out; ++o) {
    for (int t = 0; t < length; ++t) {
      float sum = 0.0f;
      for (int c = 0; c < c_in; ++c) {
        const float* w = weight + (static_cast<size_t>(o) * c_in + c) * 3;
        const float* xc = x + static_cast<size_t>(c) * length;
        for (int k = 0; k < 3; ++k) {
          const int s = t + k - 1;
          if (s >= 0 && s < length) sum += w[k] * xc[s];
        }
      }
      sum += bias[o];
      const size_t idx = static_cast<size_t>(o) * length + t;
      if (residual) sum += residual[idx];
      y[idx] = relu ? std::max(sum, 0.0f) : sum;
    }
  }
}

void stem_scalar(const float* x, int length, const float* weight, const float* bias, int c_out, float* y) {
  const int conv_len = stem_conv_length(length);
  const int pooled = conv_len / 3;
  for (int o = 0; o < c_out; ++o) {
    for (int q = 0; q < pooled; ++q) {
      float best = -std::numeric_limits<float>::infinity();
      for (int p = 3 * q; p < 3 * q + 3; ++p) {
        float sum = bias[o];
        for (int k = 0; k < 7; ++k) {
          const int s = 3 * p + k - 3;
          if (s >= 0 && s < length) sum += weight[o * 7 + k] * x[s];
        }
        best = std::max(best, sum);
      }
      y[static_cast<size_t>(o) * pooled + q] = std::max(best, 0.0f);  // relu(max) = max(relu)
    }
  }
}

// Rounds one input row to int16 (padded with zeros to `padded`); returns the row's scale
// max|x| / 32767, 0 for an all-zero row, NaN when the row holds NaN or inf. Both code paths
// use this rounding (x * (32767 / max|x|), to nearest even), so their int16 rows are equal.
float q8_round_row_scalar(const float* x, int in, int padded, int16_t* xq) {
  float amax = 0.0f;
  for (int i = 0; i < in; ++i) {
    if (!std::isfinite(x[i])) return std::numeric_limits<float>::quiet_NaN();
    amax = std::max(amax, std::fabs(x[i]));
  }
  const float inv = amax > 0.0f ? 32767.0f / amax : 0.0f;
  for (int i = 0; i < in; ++i) xq[i] = static_cast<int16_t>(std::nearbyint(x[i] * inv));
  std::fill(xq + in, xq + padded, int16_t{0});
  return amax / 32767.0f;
}

void fill_nan_row(int out, float* y) { std::fill(y, y + out, std::numeric_limits<float>::quiet_NaN()); }

void linear_q8_scalar(const float* x, int rows, int in, const int8_t* weight, const float* scales, const float* bias,
                      int out, bool relu, float* y) {
  const int padded = q8_padded_in(in), groups = padded / kQ8Group;
  std::vector<int16_t> xq(padded);
  for (int n = 0; n < rows; ++n) {
    float* yn = y + static_cast<size_t>(n) * out;
    const float sx = q8_round_row_scalar(x + static_cast<size_t>(n) * in, in, padded, xq.data());
    if (std::isnan(sx)) {
      fill_nan_row(out, yn);
      continue;
    }
    for (int o = 0; o < out; ++o) {
      const int8_t* w = weight + static_cast<size_t>(o) * padded;
      float acc = 0.0f;
      for (int g = 0; g < groups; ++g) {
        int32_t isum = 0;  // exact: 64 products of at most 127 * 32767
        for (int i = g * kQ8Group; i < (g + 1) * kQ8Group; ++i) isum += int32_t{w[i]} * int32_t{xq[i]};
        acc += scales[static_cast<size_t>(o) * groups + g] * static_cast<float>(isum);
      }
      const float v = (bias ? bias[o] : 0.0f) + sx * acc;
      yn[o] = relu ? std::max(v, 0.0f) : v;
    }
  }
}

// Winograd F(4, 3) with the points 0, 1, -1, 2, -2 and infinity: inputs d[0..5] of a tile
// (positions 4t - 1 .. 4t + 4, zero outside), V = B^T d, U = G g, Y = A^T (U .* V).
void f43_input_transform(const float* d, float* v) {
  v[0] = 4.0f * d[0] - 5.0f * d[2] + d[4];
  v[1] = -4.0f * d[1] - 4.0f * d[2] + d[3] + d[4];
  v[2] = 4.0f * d[1] - 4.0f * d[2] - d[3] + d[4];
  v[3] = -2.0f * d[1] - d[2] + 2.0f * d[3] + d[4];
  v[4] = 2.0f * d[1] - d[2] - 2.0f * d[3] + d[4];
  v[5] = 4.0f * d[1] - 5.0f * d[3] + d[5];
}

void f43_output_transform(const float* m, float* y) {
  y[0] = m[0] + m[1] + m[2] + m[3] + m[4];
  y[1] = m[1] - m[2] + 2.0f * (m[3] - m[4]);
  y[2] = m[1] + m[2] + 4.0f * (m[3] + m[4]);
  y[3] = m[1] - m[2] + 8.0f * (m[3] - m[4]) + m[5];
}

int f43_tiles(int length) { return (length + 3) / 4; }

void conv1d_k3_f43_scalar(const float* x, int c_in, int length, const float* u, const float* bias, int c_out,
                          const float* residual, bool relu, float* y) {
  const int tiles = f43_tiles(length);
  std::vector<float> v(static_cast<size_t>(tiles) * c_in * 6);   // [tile][c_in][6]
  for (int c = 0; c < c_in; ++c) {
    for (int t = 0; t < tiles; ++t) {
      float d[6];
      for (int j = 0; j < 6; ++j) {
        const int s = 4 * t + j - 1;
        d[j] = s >= 0 && s < length ? x[static_cast<size_t>(c) * length + s] : 0.0f;
      }
      f43_input_transform(d, &v[(static_cast<size_t>(t) * c_in + c) * 6]);
    }
  }
  for (int o = 0; o < c_out; ++o) {
    for (int t = 0; t < tiles; ++t) {
      float m[6] = {0, 0, 0, 0, 0, 0};
      for (int c = 0; c < c_in; ++c)
        for (int k = 0; k < 6; ++k)
          m[k] += u[(static_cast<size_t>(k) * c_out + o) * c_in + c] * v[(static_cast<size_t>(t) * c_in + c) * 6 + k];
      float out[4];
      f43_output_transform(m, out);
      for (int i = 0; i < 4 && 4 * t + i < length; ++i) {
        const size_t idx = static_cast<size_t>(o) * length + 4 * t + i;
        float val = out[i] + bias[o] + (residual ? residual[idx] : 0.0f);
        y[idx] = relu ? std::max(val, 0.0f) : val;
      }
    }
  }
}

#if DLN_X86_SIMD
// ---- AVX2 / FMA / F16C paths ------------------------------------------------------------

DLN_SIMD inline float hsum(__m256 v) {
  __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  s = _mm_add_ps(s, _mm_movehl_ps(s, s));
  s = _mm_add_ss(s, _mm_movehdup_ps(s));
  return _mm_cvtss_f32(s);
}

DLN_SIMD inline __m256 load_half8(const uint16_t* p) {
  return _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
}

// One weight row against one input row: four independent accumulators (the conversion
// and FMA latencies overlap), and a prefetch 1 KB ahead (the weights stream from memory:
// the whole policy's do not fit in L3), into the next rows but never past `w_end`, the end
// of the weight matrix.
DLN_SIMD inline float dot_row(const float* x, int in, const uint16_t* w, const uint16_t* w_end) {
  __m256 acc0 = _mm256_setzero_ps(), acc1 = acc0, acc2 = acc0, acc3 = acc0;
  int i = 0;
  for (; i + 32 <= in; i += 32) {
    if (w + i + 512 < w_end) _mm_prefetch(reinterpret_cast<const char*>(w + i + 512), _MM_HINT_T0);
    acc0 = _mm256_fmadd_ps(load_half8(w + i), _mm256_loadu_ps(x + i), acc0);
    acc1 = _mm256_fmadd_ps(load_half8(w + i + 8), _mm256_loadu_ps(x + i + 8), acc1);
    acc2 = _mm256_fmadd_ps(load_half8(w + i + 16), _mm256_loadu_ps(x + i + 16), acc2);
    acc3 = _mm256_fmadd_ps(load_half8(w + i + 24), _mm256_loadu_ps(x + i + 24), acc3);
  }
  for (; i + 8 <= in; i += 8) acc0 = _mm256_fmadd_ps(load_half8(w + i), _mm256_loadu_ps(x + i), acc0);
  float s = hsum(_mm256_add_ps(_mm256_add_ps(acc0, acc1), _mm256_add_ps(acc2, acc3)));
  for (; i < in; ++i) s += _cvtsh_ss(w[i]) * x[i];
  return s;
}

// Several input rows (PointNet's people, a batch) against one weight row: each weight is
// converted once and used for every row, the conversion being the cost once the weights
// sit in cache.
template <int kRows>
DLN_SIMD inline void dot_rows(const float* x, int in, const uint16_t* w, float* out) {
  __m256 acc[kRows];
  for (int r = 0; r < kRows; ++r) acc[r] = _mm256_setzero_ps();
  int i = 0;
  for (; i + 8 <= in; i += 8) {
    const __m256 wv = load_half8(w + i);
    for (int r = 0; r < kRows; ++r) acc[r] = _mm256_fmadd_ps(wv, _mm256_loadu_ps(x + static_cast<size_t>(r) * in + i), acc[r]);
  }
  for (int r = 0; r < kRows; ++r) {
    float s = hsum(acc[r]);
    for (int t = i; t < in; ++t) s += _cvtsh_ss(w[t]) * x[static_cast<size_t>(r) * in + t];
    out[r] = s;
  }
}

DLN_SIMD void linear_f16_simd(const float* x, int rows, int in, const uint16_t* weight, const float* bias, int out,
                              bool relu, float* y) {
  float sums[4];
  for (int n = 0; n < rows;) {
    const int block = rows - n >= 4 ? 4 : rows - n >= 2 ? 2 : 1;
    const float* xn = x + static_cast<size_t>(n) * in;
    for (int o = 0; o < out; ++o) {
      const uint16_t* w = weight + static_cast<size_t>(o) * in;
      if (block == 4) dot_rows<4>(xn, in, w, sums);
      else if (block == 2) dot_rows<2>(xn, in, w, sums);
      else sums[0] = dot_row(xn, in, w, weight + static_cast<size_t>(out) * in);
      for (int r = 0; r < block; ++r) {
        const float v = sums[r] + (bias ? bias[o] : 0.0f);
        y[static_cast<size_t>(n + r) * out + o] = relu ? std::max(v, 0.0f) : v;
      }
    }
    n += block;
  }
}

// The int16 rounding of q8_round_row_scalar, 8 at a time (cvtps_epi32 rounds to nearest
// even, as nearbyint does in the default rounding mode): bit-identical rows.
DLN_SIMD float q8_round_row_simd(const float* x, int in, int padded, int16_t* xq) {
  const __m256 sign = _mm256_set1_ps(-0.0f), inf = _mm256_set1_ps(std::numeric_limits<float>::infinity());
  __m256 amax_v = _mm256_setzero_ps(), bad = _mm256_setzero_ps();
  int i = 0;
  for (; i + 8 <= in; i += 8) {
    const __m256 a = _mm256_andnot_ps(sign, _mm256_loadu_ps(x + i));
    bad = _mm256_or_ps(bad, _mm256_cmp_ps(a, inf, _CMP_NLT_UQ));   // NaN or inf
    amax_v = _mm256_max_ps(amax_v, a);
  }
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, amax_v);
  float amax = 0.0f;
  for (float l : lanes) amax = std::max(amax, l);
  if (_mm256_movemask_ps(bad)) return std::numeric_limits<float>::quiet_NaN();
  for (int t = i; t < in; ++t) {
    if (!std::isfinite(x[t])) return std::numeric_limits<float>::quiet_NaN();
    amax = std::max(amax, std::fabs(x[t]));
  }
  const float inv = amax > 0.0f ? 32767.0f / amax : 0.0f;
  const __m256 inv_v = _mm256_set1_ps(inv);
  int j = 0;
  for (; j + 16 <= in; j += 16) {
    const __m256i lo = _mm256_cvtps_epi32(_mm256_mul_ps(_mm256_loadu_ps(x + j), inv_v));
    const __m256i hi = _mm256_cvtps_epi32(_mm256_mul_ps(_mm256_loadu_ps(x + j + 8), inv_v));
    // packs works per 128-bit lane: put the four 64-bit quarters back in order
    const __m256i packed = _mm256_permute4x64_epi64(_mm256_packs_epi32(lo, hi), 0xD8);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(xq + j), packed);
  }
  for (; j < in; ++j) xq[j] = static_cast<int16_t>(std::nearbyint(x[j] * inv));
  std::fill(xq + in, xq + padded, int16_t{0});
  return amax / 32767.0f;
}

// One group of 64: int8 weights widened to int16, multiplied and pair-summed into int32
// (exact), then scaled into the float accumulator.
DLN_SIMD inline __m256i q8_product16(const int8_t* w, const int16_t* xq) {
  const __m256i wv = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w)));
  return _mm256_madd_epi16(wv, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(xq)));
}

DLN_SIMD inline __m256 q8_group(const int8_t* w, const int16_t* xq, float scale, __m256 acc) {
  const __m256i a = _mm256_add_epi32(q8_product16(w, xq), q8_product16(w + 16, xq + 16));
  const __m256i b = _mm256_add_epi32(q8_product16(w + 32, xq + 32), q8_product16(w + 48, xq + 48));
  return _mm256_fmadd_ps(_mm256_set1_ps(scale), _mm256_cvtepi32_ps(_mm256_add_epi32(a, b)), acc);
}

DLN_SIMD void linear_q8_simd(const float* x, int rows, int in, const int8_t* weight, const float* scales,
                             const float* bias, int out, bool relu, float* y) {
  const int padded = q8_padded_in(in), groups = padded / kQ8Group;
  const int8_t* w_end = weight + static_cast<size_t>(out) * padded;
  std::vector<int16_t> xq(padded);
  for (int n = 0; n < rows; ++n) {
    float* yn = y + static_cast<size_t>(n) * out;
    const float sx = q8_round_row_simd(x + static_cast<size_t>(n) * in, in, padded, xq.data());
    if (std::isnan(sx)) {
      fill_nan_row(out, yn);
      continue;
    }
    for (int o = 0; o < out; ++o) {
      const int8_t* w = weight + static_cast<size_t>(o) * padded;
      const float* s = scales + static_cast<size_t>(o) * groups;
      __m256 acc0 = _mm256_setzero_ps(), acc1 = acc0;   // two chains: the FMA latency overlaps
      int g = 0;
      for (; g + 2 <= groups; g += 2) {
        // 512 bytes ahead, like dot_row: the weights stream from memory
        if (w + g * kQ8Group + 512 < w_end) _mm_prefetch(reinterpret_cast<const char*>(w + g * kQ8Group + 512), _MM_HINT_T0);
        acc0 = q8_group(w + g * kQ8Group, xq.data() + g * kQ8Group, s[g], acc0);
        acc1 = q8_group(w + (g + 1) * kQ8Group, xq.data() + (g + 1) * kQ8Group, s[g + 1], acc1);
      }
      if (g < groups) acc0 = q8_group(w + g * kQ8Group, xq.data() + g * kQ8Group, s[g], acc0);
      const float v = (bias ? bias[o] : 0.0f) + sx * hsum(_mm256_add_ps(acc0, acc1));
      yn[o] = relu ? std::max(v, 0.0f) : v;
    }
  }
}

// Output tile: 4 output channels x (8 * kVecs) positions, accumulated over every input
// channel and tap; weights are broadcast from their natural [c_out, c_in, 3] layout.
template <int kOut, int kVecs>
DLN_SIMD inline void conv_tile(const float* xp, int padded_len, int c_in, const float* weight, const float* bias,
                               int o, int t0, int length, const float* residual, bool relu, float* y) {
  __m256 acc[kOut][kVecs];
  for (int j = 0; j < kOut; ++j)
    for (int v = 0; v < kVecs; ++v) acc[j][v] = _mm256_setzero_ps();
  for (int c = 0; c < c_in; ++c) {
    const float* xc = xp + static_cast<size_t>(c) * padded_len + t0;  // xp[c][s + 1] = x[c][s]
    for (int k = 0; k < 3; ++k) {
      __m256 xv[kVecs];
      for (int v = 0; v < kVecs; ++v) xv[v] = _mm256_loadu_ps(xc + k + 8 * v);
      for (int j = 0; j < kOut; ++j) {
        const __m256 wb = _mm256_broadcast_ss(weight + (static_cast<size_t>(o + j) * c_in + c) * 3 + k);
        for (int v = 0; v < kVecs; ++v) acc[j][v] = _mm256_fmadd_ps(wb, xv[v], acc[j][v]);
      }
    }
  }
  const __m256 zero = _mm256_setzero_ps();
  for (int j = 0; j < kOut; ++j) {
    const __m256 b = _mm256_set1_ps(bias[o + j]);
    for (int v = 0; v < kVecs; ++v) {
      const int t = t0 + 8 * v;
      if (t >= length) break;
      const size_t idx = static_cast<size_t>(o + j) * length + t;
      __m256 r = _mm256_add_ps(acc[j][v], b);
      if (t + 8 <= length) {
        if (residual) r = _mm256_add_ps(r, _mm256_loadu_ps(residual + idx));
        if (relu) r = _mm256_max_ps(r, zero);
        _mm256_storeu_ps(y + idx, r);
      } else {
        alignas(32) float lane[8];
        _mm256_store_ps(lane, r);
        for (int l = 0; l < length - t; ++l) {
          float val = lane[l] + (residual ? residual[idx + l] : 0.0f);
          y[idx + l] = relu ? std::max(val, 0.0f) : val;
        }
      }
    }
  }
}

DLN_SIMD void conv1d_k3_simd(const float* x, int c_in, int length, const float* weight, const float* bias, int c_out,
                             const float* residual, bool relu, float* y) {
  // zero-padded copy: one zero before, and enough after that every 8-wide load of the last
  // (partial) vector stays inside the buffer
  const int rounded = (length + 7) / 8 * 8;
  const int padded_len = rounded + 8;
  std::vector<float> xp(static_cast<size_t>(c_in) * padded_len, 0.0f);
  for (int c = 0; c < c_in; ++c)
    std::memcpy(xp.data() + static_cast<size_t>(c) * padded_len + 1, x + static_cast<size_t>(c) * length,
                sizeof(float) * length);
  for (int o = 0; o < c_out;) {
    const bool four = o + 4 <= c_out;
    int t0 = 0;
    for (; t0 + 24 <= rounded; t0 += 24) {
      if (four) conv_tile<4, 3>(xp.data(), padded_len, c_in, weight, bias, o, t0, length, residual, relu, y);
      else conv_tile<1, 3>(xp.data(), padded_len, c_in, weight, bias, o, t0, length, residual, relu, y);
    }
    for (; t0 < rounded; t0 += 8) {
      if (four) conv_tile<4, 1>(xp.data(), padded_len, c_in, weight, bias, o, t0, length, residual, relu, y);
      else conv_tile<1, 1>(xp.data(), padded_len, c_in, weight, bias, o, t0, length, residual, relu, y);
    }
    o += four ? 4 : 1;
  }
}

// Winograd F(4, 3), 8 tiles per vector. The padded input is split into its 4 phases
// (phase r holds positions 4m + r - 1), so that a tile's 6 inputs are plain loads; the six
// products U_k V_k are six small matrix products, tiled like conv_tile (4 outputs x 32
// tiles, 16 accumulators); the outputs are transposed back from tile-major order.
DLN_SIMD void conv1d_k3_f43_simd(const float* x, int c_in, int length, const float* u, const float* bias, int c_out,
                                 const float* residual, bool relu, float* y) {
  const int tiles = f43_tiles(length);
  const int tv = (tiles + 31) / 32 * 32;             // tiles, padded to the 32 of a tile block
  const int phase_len = tv + 8;                      // phase r at tile t + 1 is read too
  std::vector<float> phases(static_cast<size_t>(c_in) * 4 * phase_len, 0.0f);
  for (int c = 0; c < c_in; ++c) {
    float* ph = phases.data() + static_cast<size_t>(c) * 4 * phase_len;
    const float* xc = x + static_cast<size_t>(c) * length;
    for (int s = 0; s < length; ++s) {               // position s sits at padded index s + 1
      const int p = s + 1;
      ph[(p & 3) * phase_len + (p >> 2)] = xc[s];
    }
  }
  // V [6][c_in][tv]; V, M and the row are written before they are read: not zeroed
  std::unique_ptr<float[]> v(new float[static_cast<size_t>(6) * c_in * tv]);
  const __m256 two = _mm256_set1_ps(2.0f), four = _mm256_set1_ps(4.0f), five = _mm256_set1_ps(5.0f);
  for (int c = 0; c < c_in; ++c) {
    const float* ph = phases.data() + static_cast<size_t>(c) * 4 * phase_len;
    for (int t = 0; t < tv; t += 8) {
      const __m256 d0 = _mm256_loadu_ps(ph + t), d1 = _mm256_loadu_ps(ph + phase_len + t);
      const __m256 d2 = _mm256_loadu_ps(ph + 2 * phase_len + t), d3 = _mm256_loadu_ps(ph + 3 * phase_len + t);
      const __m256 d4 = _mm256_loadu_ps(ph + t + 1), d5 = _mm256_loadu_ps(ph + phase_len + t + 1);
      float* vc = v.get() + static_cast<size_t>(c) * tv + t;
      const size_t stride = static_cast<size_t>(c_in) * tv;
      // same operations, in the same order, as f43_input_transform
      _mm256_storeu_ps(vc, _mm256_add_ps(_mm256_sub_ps(_mm256_mul_ps(four, d0), _mm256_mul_ps(five, d2)), d4));
      _mm256_storeu_ps(vc + stride, _mm256_add_ps(_mm256_add_ps(_mm256_sub_ps(_mm256_mul_ps(_mm256_set1_ps(-4.0f), d1),
                                                                             _mm256_mul_ps(four, d2)), d3), d4));
      _mm256_storeu_ps(vc + 2 * stride, _mm256_add_ps(_mm256_sub_ps(_mm256_sub_ps(_mm256_mul_ps(four, d1),
                                                                                 _mm256_mul_ps(four, d2)), d3), d4));
      _mm256_storeu_ps(vc + 3 * stride, _mm256_add_ps(_mm256_add_ps(_mm256_sub_ps(_mm256_mul_ps(_mm256_set1_ps(-2.0f), d1),
                                                                                 d2), _mm256_mul_ps(two, d3)), d4));
      _mm256_storeu_ps(vc + 4 * stride, _mm256_add_ps(_mm256_sub_ps(_mm256_sub_ps(_mm256_mul_ps(two, d1), d2),
                                                                    _mm256_mul_ps(two, d3)), d4));
      _mm256_storeu_ps(vc + 5 * stride, _mm256_add_ps(_mm256_sub_ps(_mm256_mul_ps(four, d1), _mm256_mul_ps(five, d3)), d5));
    }
  }
  // M [6][c_out][tv] = U_k [c_out, c_in] x V_k [c_in, tv]
  std::unique_ptr<float[]> m(new float[static_cast<size_t>(6) * c_out * tv]);
  for (int k = 0; k < 6; ++k) {
    const float* uk = u + static_cast<size_t>(k) * c_out * c_in;
    const float* vk = v.get() + static_cast<size_t>(k) * c_in * tv;
    float* mk = m.get() + static_cast<size_t>(k) * c_out * tv;
    for (int o = 0; o < c_out; o += 4) {
      for (int t = 0; t < tv; t += 32) {
        __m256 acc[4][4];
        for (int j = 0; j < 4; ++j)
          for (int q = 0; q < 4; ++q) acc[j][q] = _mm256_setzero_ps();
        for (int c = 0; c < c_in; ++c) {
          const float* vr = vk + static_cast<size_t>(c) * tv + t;
          const __m256 v0 = _mm256_loadu_ps(vr), v1 = _mm256_loadu_ps(vr + 8);
          const __m256 v2 = _mm256_loadu_ps(vr + 16), v3 = _mm256_loadu_ps(vr + 24);
          for (int j = 0; j < 4; ++j) {
            const __m256 w = _mm256_broadcast_ss(uk + static_cast<size_t>(o + j) * c_in + c);
            acc[j][0] = _mm256_fmadd_ps(w, v0, acc[j][0]);
            acc[j][1] = _mm256_fmadd_ps(w, v1, acc[j][1]);
            acc[j][2] = _mm256_fmadd_ps(w, v2, acc[j][2]);
            acc[j][3] = _mm256_fmadd_ps(w, v3, acc[j][3]);
          }
        }
        for (int j = 0; j < 4; ++j)
          for (int q = 0; q < 4; ++q) _mm256_storeu_ps(mk + static_cast<size_t>(o + j) * tv + t + 8 * q, acc[j][q]);
      }
    }
  }
  // Y = A^T M, 8 tiles at a time, transposed to positions; then bias, residual, ReLU
  std::unique_ptr<float[]> row(new float[static_cast<size_t>(4) * tv]);
  const __m256 eight = _mm256_set1_ps(8.0f), zero = _mm256_setzero_ps();
  const size_t kstride = static_cast<size_t>(c_out) * tv;
  for (int o = 0; o < c_out; ++o) {
    const float* mo = m.get() + static_cast<size_t>(o) * tv;
    for (int t = 0; t < tv; t += 8) {
      const __m256 m0 = _mm256_loadu_ps(mo + t), m1 = _mm256_loadu_ps(mo + kstride + t);
      const __m256 m2 = _mm256_loadu_ps(mo + 2 * kstride + t), m3 = _mm256_loadu_ps(mo + 3 * kstride + t);
      const __m256 m4 = _mm256_loadu_ps(mo + 4 * kstride + t), m5 = _mm256_loadu_ps(mo + 5 * kstride + t);
      const __m256 s12 = _mm256_add_ps(m1, m2), d12 = _mm256_sub_ps(m1, m2);
      const __m256 s34 = _mm256_add_ps(m3, m4), d34 = _mm256_sub_ps(m3, m4);
      const __m256 y0 = _mm256_add_ps(_mm256_add_ps(m0, s12), s34);
      const __m256 y1 = _mm256_fmadd_ps(two, d34, d12);
      const __m256 y2 = _mm256_fmadd_ps(four, s34, s12);
      const __m256 y3 = _mm256_add_ps(_mm256_fmadd_ps(eight, d34, d12), m5);
      // 4 x 8 -> 8 x 4: in-lane 4 x 4 transposes, then the lanes' halves in tile order
      const __m256 a = _mm256_unpacklo_ps(y0, y1), b = _mm256_unpackhi_ps(y0, y1);
      const __m256 c = _mm256_unpacklo_ps(y2, y3), d = _mm256_unpackhi_ps(y2, y3);
      const __m256 t0 = _mm256_shuffle_ps(a, c, 0x44), t1 = _mm256_shuffle_ps(a, c, 0xEE);
      const __m256 t2 = _mm256_shuffle_ps(b, d, 0x44), t3 = _mm256_shuffle_ps(b, d, 0xEE);
      float* r = row.get() + 4 * t;
      _mm256_storeu_ps(r, _mm256_permute2f128_ps(t0, t1, 0x20));
      _mm256_storeu_ps(r + 8, _mm256_permute2f128_ps(t2, t3, 0x20));
      _mm256_storeu_ps(r + 16, _mm256_permute2f128_ps(t0, t1, 0x31));
      _mm256_storeu_ps(r + 24, _mm256_permute2f128_ps(t2, t3, 0x31));
    }
    const __m256 bv = _mm256_set1_ps(bias[o]);
    float* yo = y + static_cast<size_t>(o) * length;
    const float* ro = residual ? residual + static_cast<size_t>(o) * length : nullptr;
    int s = 0;
    for (; s + 8 <= length; s += 8) {
      __m256 val = _mm256_add_ps(_mm256_loadu_ps(row.get() + s), bv);
      if (ro) val = _mm256_add_ps(val, _mm256_loadu_ps(ro + s));
      if (relu) val = _mm256_max_ps(val, zero);
      _mm256_storeu_ps(yo + s, val);
    }
    for (; s < length; ++s) {
      const float val = row[s] + bias[o] + (ro ? ro[s] : 0.0f);
      yo[s] = relu ? std::max(val, 0.0f) : val;
    }
  }
}

DLN_SIMD void stem_simd(const float* x, int length, const float* weight, const float* bias, int c_out, float* y) {
  const int conv_len = stem_conv_length(length);
  const int pooled = conv_len / 3;
  // xp[s + 3] = x[s]; the last pooled window reads up to index 3 * (3 * pooled - 1) + 6
  std::vector<float> xp(static_cast<size_t>(9 * pooled + 8) + length, 0.0f);
  std::memcpy(xp.data() + 3, x, sizeof(float) * length);
  const __m256 zero = _mm256_setzero_ps();
  for (int o = 0; o < c_out; o += 8) {
    __m256 w[7];
    alignas(32) float col[8];
    for (int k = 0; k < 7; ++k) {
      for (int l = 0; l < 8; ++l) col[l] = weight[(o + l) * 7 + k];
      w[k] = _mm256_load_ps(col);
    }
    const __m256 b = _mm256_loadu_ps(bias + o);
    for (int q = 0; q < pooled; ++q) {
      __m256 best = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
      for (int p = 3 * q; p < 3 * q + 3; ++p) {
        const float* xs = xp.data() + 3 * p;
        __m256 acc = b;
        for (int k = 0; k < 7; ++k) acc = _mm256_fmadd_ps(w[k], _mm256_broadcast_ss(xs + k), acc);
        best = _mm256_max_ps(best, acc);
      }
      _mm256_store_ps(col, _mm256_max_ps(best, zero));
      for (int l = 0; l < 8; ++l) y[static_cast<size_t>(o + l) * pooled + q] = col[l];
    }
  }
}

#else  // not x86, or DLN_PORTABLE_KERNELS: the scalar paths only (simd_available() is false)

void linear_f16_simd(const float* x, int rows, int in, const uint16_t* weight, const float* bias, int out, bool relu,
                     float* y) {
  linear_f16_scalar(x, rows, in, weight, bias, out, relu, y);
}
void linear_q8_simd(const float* x, int rows, int in, const int8_t* weight, const float* scales, const float* bias,
                    int out, bool relu, float* y) {
  linear_q8_scalar(x, rows, in, weight, scales, bias, out, relu, y);
}
void conv1d_k3_simd(const float* x, int c_in, int length, const float* weight, const float* bias, int c_out,
                    const float* residual, bool relu, float* y) {
  conv1d_k3_scalar(x, c_in, length, weight, bias, c_out, residual, relu, y);
}
void conv1d_k3_f43_simd(const float* x, int c_in, int length, const float* u, const float* bias, int c_out,
                        const float* residual, bool relu, float* y) {
  conv1d_k3_f43_scalar(x, c_in, length, u, bias, c_out, residual, relu, y);
}
void stem_simd(const float* x, int length, const float* weight, const float* bias, int c_out, float* y) {
  stem_scalar(x, length, weight, bias, c_out, y);
}

#endif  // DLN_X86_SIMD

}  // namespace

uint16_t float_to_half(float value) {
  uint32_t f;
  std::memcpy(&f, &value, sizeof f);
  const uint32_t sign = (f >> 16) & 0x8000u;
  const uint32_t abs = f & 0x7fffffffu;
  if (abs >= 0x7f800000u) return static_cast<uint16_t>(sign | 0x7c00u | (abs > 0x7f800000u ? 0x200u : 0u));
  if (abs >= 0x477ff000u) return static_cast<uint16_t>(sign | 0x7c00u);  // rounds to inf
  if (abs < 0x38800000u) {                                               // half subnormal or zero
    if (abs < 0x33000000u) return static_cast<uint16_t>(sign);           // below half the smallest subnormal
    const uint32_t mant = (abs & 0x7fffffu) | 0x800000u;
    const int shift = 126 - static_cast<int>(abs >> 23);  // 14..24
    uint32_t h = mant >> shift;
    const uint32_t rest = mant & ((1u << shift) - 1u), half_way = 1u << (shift - 1);
    if (rest > half_way || (rest == half_way && (h & 1u))) ++h;
    return static_cast<uint16_t>(sign | h);
  }
  uint32_t h = ((abs >> 13) - (112u << 10));
  const uint32_t rest = abs & 0x1fffu;
  if (rest > 0x1000u || (rest == 0x1000u && (h & 1u))) ++h;  // may carry into the exponent: correct
  return static_cast<uint16_t>(sign | h);
}

float half_to_float(uint16_t bits) {
  const uint32_t sign = static_cast<uint32_t>(bits & 0x8000u) << 16;
  const uint32_t exp = (bits >> 10) & 0x1fu;
  uint32_t mant = bits & 0x3ffu;
  uint32_t f;
  if (exp == 0x1fu) {
    f = sign | 0x7f800000u | (mant << 13);
  } else if (exp != 0) {
    f = sign | ((exp + 112u) << 23) | (mant << 13);
  } else if (mant == 0) {
    f = sign;
  } else {  // subnormal: normalise
    int e = -1;
    do {
      ++e;
      mant <<= 1;
    } while ((mant & 0x400u) == 0);
    f = sign | ((112u - static_cast<uint32_t>(e)) << 23) | ((mant & 0x3ffu) << 13);
  }
  float value;
  std::memcpy(&value, &f, sizeof value);
  return value;
}

bool simd_available() {
#if DLN_X86_SIMD
  static const bool available = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("f16c");
  }();
  return available;
#else
  return false;
#endif
}

void linear_f16(const float* x, int rows, int in, const uint16_t* weight, const float* bias, int out, bool relu,
                float* y, Path path) {
  require(rows >= 0 && in > 0 && out > 0, "linear_f16: rows >= 0, in > 0 and out > 0 required");
  require(x && weight && y, "linear_f16: null x, weight or y");
  if (use_simd(path)) linear_f16_simd(x, rows, in, weight, bias, out, relu, y);
  else linear_f16_scalar(x, rows, in, weight, bias, out, relu, y);
}

int q8_padded_in(int in) { return (in + kQ8Group - 1) / kQ8Group * kQ8Group; }

void linear_q8(const float* x, int rows, int in, const int8_t* weight, const float* scales, const float* bias,
               int out, bool relu, float* y, Path path) {
  require(rows >= 0 && in > 0 && out > 0, "linear_q8: rows >= 0, in > 0 and out > 0 required");
  require(x && weight && scales && y, "linear_q8: null x, weight, scales or y");
  if (use_simd(path)) linear_q8_simd(x, rows, in, weight, scales, bias, out, relu, y);
  else linear_q8_scalar(x, rows, in, weight, scales, bias, out, relu, y);
}

void conv1d_k3(const float* x, int c_in, int length, const float* weight, const float* bias, int c_out,
               const float* residual, bool relu, float* y, Path path) {
  require(c_in > 0 && c_out > 0 && length > 0, "conv1d_k3: c_in, c_out and length must be positive");
  require(x && weight && bias && y, "conv1d_k3: null x, weight, bias or y");
  if (use_simd(path)) conv1d_k3_simd(x, c_in, length, weight, bias, c_out, residual, relu, y);
  else conv1d_k3_scalar(x, c_in, length, weight, bias, c_out, residual, relu, y);
}

void winograd_f43_weights(const float* weight, int c_out, int c_in, float* u) {
  require(c_out > 0 && c_in > 0, "winograd_f43_weights: c_out and c_in must be positive");
  require(weight && u, "winograd_f43_weights: null weight or u");
  for (int o = 0; o < c_out; ++o) {
    for (int c = 0; c < c_in; ++c) {
      const float* g = weight + (static_cast<size_t>(o) * c_in + c) * 3;
      const double g0 = g[0], g1 = g[1], g2 = g[2];   // G g in double: one rounding per value
      const double uk[6] = {g0 / 4.0,
                            -(g0 + g1 + g2) / 6.0,
                            -(g0 - g1 + g2) / 6.0,
                            g0 / 24.0 + g1 / 12.0 + g2 / 6.0,
                            g0 / 24.0 - g1 / 12.0 + g2 / 6.0,
                            g2};
      for (int k = 0; k < 6; ++k) u[(static_cast<size_t>(k) * c_out + o) * c_in + c] = static_cast<float>(uk[k]);
    }
  }
}

void conv1d_k3_f43(const float* x, int c_in, int length, const float* u, const float* bias, int c_out,
                   const float* residual, bool relu, float* y, Path path) {
  require(c_in > 0 && c_out > 0 && length > 0, "conv1d_k3_f43: c_in, c_out and length must be positive");
  require(x && u && bias && y, "conv1d_k3_f43: null x, u, bias or y");
  if (use_simd(path) && c_out % 4 == 0) conv1d_k3_f43_simd(x, c_in, length, u, bias, c_out, residual, relu, y);
  else conv1d_k3_f43_scalar(x, c_in, length, u, bias, c_out, residual, relu, y);
}

int stem_conv_length(int length) { return (length + 2 * 3 - 7) / 3 + 1; }
int stem_pooled_length(int length) { return stem_conv_length(length) / 3; }

void stem_conv_maxpool(const float* x, int length, const float* weight, const float* bias, int c_out, float* y,
                       Path path) {
  require(length >= 7, "stem_conv_maxpool: length must be >= 7");
  require(c_out > 0, "stem_conv_maxpool: c_out must be positive");
  require(x && weight && bias && y, "stem_conv_maxpool: null x, weight, bias or y");
  if (use_simd(path) && c_out % 8 == 0) stem_simd(x, length, weight, bias, c_out, y);
  else stem_scalar(x, length, weight, bias, c_out, y);
}

void avg_pool3(const float* x, int channels, int length, float* y) {
  require(channels > 0 && length >= 3, "avg_pool3: channels > 0 and length >= 3 required");
  require(x && y, "avg_pool3: null x or y");
  const int pooled = length / 3;
  for (int c = 0; c < channels; ++c) {
    const float* xc = x + static_cast<size_t>(c) * length;
    float* yc = y + static_cast<size_t>(c) * pooled;
    for (int q = 0; q < pooled; ++q) yc[q] = (xc[3 * q] + xc[3 * q + 1] + xc[3 * q + 2]) / 3.0f;
  }
}

}  // namespace dln::kernels
