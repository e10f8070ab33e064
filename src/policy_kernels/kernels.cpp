#include "dln/policy_kernels/kernels.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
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
  static const bool available = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("f16c");
  }();
  return available;
}

void linear_f16(const float* x, int rows, int in, const uint16_t* weight, const float* bias, int out, bool relu,
                float* y, Path path) {
  require(rows >= 0 && in > 0 && out > 0, "linear_f16: rows >= 0, in > 0 and out > 0 required");
  require(x && weight && y, "linear_f16: null x, weight or y");
  if (use_simd(path)) linear_f16_simd(x, rows, in, weight, bias, out, relu, y);
  else linear_f16_scalar(x, rows, in, weight, bias, out, relu, y);
}

void conv1d_k3(const float* x, int c_in, int length, const float* weight, const float* bias, int c_out,
               const float* residual, bool relu, float* y, Path path) {
  require(c_in > 0 && c_out > 0 && length > 0, "conv1d_k3: c_in, c_out and length must be positive");
  require(x && weight && bias && y, "conv1d_k3: null x, weight, bias or y");
  if (use_simd(path)) conv1d_k3_simd(x, c_in, length, weight, bias, c_out, residual, relu, y);
  else conv1d_k3_scalar(x, c_in, length, weight, bias, c_out, residual, relu, y);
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
