// Sixteen xyz triples at a time, as three vectors of their x, y and z: the form in which
// deform.cpp's AVX-512 normalising loops compute. Positions and normals are stored interleaved
// (glm::vec3 arrays). GCC vectorises plain loops over them, but for these loops it stores the
// results lane by lane (about fifty scalar stores per sixteen points), so they load and store
// whole blocks and shuffle between the layouts themselves, with GCC's vector extensions; with
// AVX-512 each shuffle is one two-source permute.
#pragma once

#include <cmath>
#include <cstddef>

#include <immintrin.h>

// GCC on x86-64 with AVX-512 only (the tails use its masked loads and stores). Every helper is always
// inlined and compiled for AVX-512: its callers are the AVX-512 versions of multi-versioned
// functions, and a helper left out of line would be compiled for the baseline. For the same
// reason no vector crosses a call, whatever -Wpsabi says about passing them.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#define MIEN_INLINE [[gnu::always_inline, gnu::target("arch=x86-64-v4")]] inline

namespace mien::xyz {

inline constexpr size_t kBlock = 16;  // triples per block

typedef float Lanes __attribute__((vector_size(64)));
typedef int LaneIndex __attribute__((vector_size(64)));

struct Block {
  Lanes x, y, z;
};

MIEN_INLINE Lanes splat(float value) {
  return Lanes{} + value;
}

#define MIEN_SHUFFLE2(a, b, ...) __builtin_shuffle(a, b, LaneIndex{__VA_ARGS__})

// 48 interleaved floats (x0 y0 z0 x1 …) in three vectors as x, y and z: the first shuffle takes
// what the first two vectors hold, the second the rest from the third.
MIEN_INLINE Block deinterleave(Lanes a, Lanes b, Lanes c) {
  const Lanes x = MIEN_SHUFFLE2(a, b, 0, 3, 6, 9, 12, 15, 18, 21, 24, 27, 30, 0, 0, 0, 0, 0);
  const Lanes y = MIEN_SHUFFLE2(a, b, 1, 4, 7, 10, 13, 16, 19, 22, 25, 28, 31, 0, 0, 0, 0, 0);
  const Lanes z = MIEN_SHUFFLE2(a, b, 2, 5, 8, 11, 14, 17, 20, 23, 26, 29, 0, 0, 0, 0, 0, 0);
  return {MIEN_SHUFFLE2(x, c, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 17, 20, 23, 26, 29),
          MIEN_SHUFFLE2(y, c, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 18, 21, 24, 27, 30),
          MIEN_SHUFFLE2(z, c, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 16, 19, 22, 25, 28, 31)};
}

// The inverse of deinterleave: each third interleaves x and y, then puts z in its slots.
struct Interleaved {
  Lanes a, b, c;
};
MIEN_INLINE Interleaved interleave(const Block& v) {
  const Lanes a = MIEN_SHUFFLE2(v.x, v.y, 0, 16, 0, 1, 17, 0, 2, 18, 0, 3, 19, 0, 4, 20, 0, 5);
  const Lanes b = MIEN_SHUFFLE2(v.x, v.y, 21, 0, 6, 22, 0, 7, 23, 0, 8, 24, 0, 9, 25, 0, 10, 26);
  const Lanes c = MIEN_SHUFFLE2(v.x, v.y, 0, 11, 27, 0, 12, 28, 0, 13, 29, 0, 14, 30, 0, 15, 31, 0);
  return {MIEN_SHUFFLE2(a, v.z, 0, 1, 16, 3, 4, 17, 6, 7, 18, 9, 10, 19, 12, 13, 20, 15),
          MIEN_SHUFFLE2(b, v.z, 0, 21, 2, 3, 22, 5, 6, 23, 8, 9, 24, 11, 12, 25, 14, 15),
          MIEN_SHUFFLE2(c, v.z, 26, 1, 2, 27, 4, 5, 28, 7, 8, 29, 10, 11, 30, 13, 14, 31)};
}

#undef MIEN_SHUFFLE2

// Loads and stores of the first `floats` of 48 (all 48 unless told): masked, so that a block
// at the end of a run reads and writes nothing past it.
MIEN_INLINE __mmask16 mask_of(size_t floats) {
  return floats >= 16 ? __mmask16(0xffff) : __mmask16((1u << floats) - 1u);
}
MIEN_INLINE Block load_block(const float* p, size_t floats = 48) {
  return deinterleave(_mm512_maskz_loadu_ps(mask_of(floats), p),
                      _mm512_maskz_loadu_ps(mask_of(floats > 16 ? floats - 16 : 0), p + 16),
                      _mm512_maskz_loadu_ps(mask_of(floats > 32 ? floats - 32 : 0), p + 32));
}
MIEN_INLINE void store_block(float* p, const Block& v, size_t floats = 48) {
  const Interleaved out = interleave(v);
  _mm512_mask_storeu_ps(p, mask_of(floats), out.a);
  _mm512_mask_storeu_ps(p + 16, mask_of(floats > 16 ? floats - 16 : 0), out.b);
  _mm512_mask_storeu_ps(p + 32, mask_of(floats > 32 ? floats - 32 : 0), out.c);
}

// out[i] = op(in[i]) for `count` triples in blocks of 16, the last one masked; `in` may be
// `out`.
template <class Op>
MIEN_INLINE void for_each_block(const float* in, float* out, size_t count, Op op) {
  size_t i = 0;
  for (; i + kBlock <= count; i += kBlock) store_block(out + 3 * i, op(load_block(in + 3 * i)));
  if (i < count) {
    const size_t floats = 3 * (count - i);
    store_block(out + 3 * i, op(load_block(in + 3 * i, floats)), floats);
  }
}

// An affine map given as a row-major 3×4 matrix.
MIEN_INLINE Block transform(const float (&m)[12], const Block& p) {
  return {m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3], m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7],
          m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11]};
}

// Unit length; (0, 0, 1) for a zero vector.
MIEN_INLINE Block normalized(const Block& v) {
  const Lanes length_squared = v.x * v.x + v.y * v.y + v.z * v.z;
  Lanes inverse;
  for (size_t k = 0; k < kBlock; ++k) inverse[k] = 1.0f / std::sqrt(length_squared[k]);
  const auto nonzero = length_squared > 0.0f;
  const Lanes scale = nonzero ? inverse : Lanes{};
  return {v.x * scale, v.y * scale, nonzero ? v.z * scale : splat(1.0f)};
}

}  // namespace mien::xyz

#undef MIEN_INLINE
#pragma GCC diagnostic pop
