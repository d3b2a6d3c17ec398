// Integer arithmetic for the fixed-point cores: saturating narrowing, rounding shifts, the
// three product widths the fixed AGOF core is written in, integer square root, block
// floating point (shift a vector to a 15-bit mantissa) and unit vectors.
//
// Cost classes (Cortex-M0/M0+, no 32×32→64 instruction, no divider):
//   mul16      |a|,|b| ≤ 2^15, product in int32: one MULS.
//   mul32x16   int32 × (|b| ≤ 2^15), exact int64 result: two MULS (split of a into 16-bit
//              halves), no library call. On other targets one widening multiply.
//   mul64      int32 × int32 → int64: four MULS and the 64-bit adds on M0, inline (the
//              compiler would call the generic 64×64 __aeabi_lmul). Used only where the
//              accuracy needs 30-bit × 30-bit operands (see docs/fixed-point.md).
// Every helper is exact or rounds in one documented way, so a result is the same bits on
// every compiler and target (bit-exact replay).
#pragma once

#include <cstddef>
#include <cstdint>

namespace marg::fx {

using i32 = std::int32_t;
using i64 = std::int64_t;
using u32 = std::uint32_t;
using u64 = std::uint64_t;

// Right shifts of negative values are arithmetic on every compiler this project supports
// (GCC, Clang, for x86-64 and ARM); C++20 makes it the rule. Checked, not assumed.
static_assert((-5 >> 1) == -3, "arithmetic right shift of negative values required");
static_assert((static_cast<i64>(-5) >> 1) == -3, "arithmetic right shift required");

constexpr i32 kI32Max = 2147483647;
constexpr i32 kI32Min = -kI32Max - 1;
constexpr i32 kOneQ30 = 1 << 30;
constexpr i32 kOneQ15 = 1 << 15;

/// v saturated to int32. Written on the two 32-bit halves (v fits when its high word is the
/// sign extension of its low word): a few instructions on a 32-bit core instead of two
/// 64-bit comparisons.
[[nodiscard]] constexpr i32 sat32(i64 v) {
  const i32 lo = static_cast<i32>(static_cast<u32>(static_cast<u64>(v)));
  const i32 hi = static_cast<i32>(v >> 32);
  if (hi == (lo >> 31)) return lo;
  return hi < 0 ? kI32Min : kI32Max;
}
[[nodiscard]] constexpr i32 add_sat(i32 a, i32 b) {
  i32 r = 0;
  if (__builtin_add_overflow(a, b, &r)) return b > 0 ? kI32Max : kI32Min;
  return r;
}
[[nodiscard]] constexpr i32 sub_sat(i32 a, i32 b) {
  i32 r = 0;
  if (__builtin_sub_overflow(a, b, &r)) return b < 0 ? kI32Max : kI32Min;
  return r;
}
[[nodiscard]] constexpr i64 abs64(i64 v) { return v < 0 ? -v : v; }  // callers keep v > INT64_MIN
[[nodiscard]] constexpr u32 uabs32(i32 v) {
  return v < 0 ? static_cast<u32>(0u - static_cast<u32>(v)) : static_cast<u32>(v);
}
[[nodiscard]] constexpr i32 clamp32(i32 v, i32 lim) { return v > lim ? lim : (v < -lim ? -lim : v); }
[[nodiscard]] constexpr i64 clamp64(i64 v, i64 lim) { return v > lim ? lim : (v < -lim ? -lim : v); }

/// Left shift without the undefined behaviour of shifting a negative signed value.
[[nodiscard]] constexpr i64 shl64(i64 v, int s) {
  return static_cast<i64>(static_cast<u64>(v) << s);
}

/// v / 2^s rounded to nearest, ties toward +∞ (s ≥ 1; s ≤ 0 is an exact left shift). As
/// ((v >> (s−1)) + 1) >> 1, which is floor((v + 2^(s−1)) / 2^s) without its overflow and
/// with one variable shift (a library-length sequence on Thumb-1) instead of two.
[[nodiscard]] constexpr i64 rshr64(i64 v, int s) {
  if (s <= 0) return shl64(v, -s);
  return ((v >> (s - 1)) + 1) >> 1;
}
[[nodiscard]] constexpr i32 rshr32(i64 v, int s) { return sat32(rshr64(v, s)); }
/// The same for an int32 value, in 32-bit operations (same bits as the int64 form).
[[nodiscard]] constexpr i32 rshr32(i32 v, int s) {
  if (s <= 0) {  // saturating left shift, in 32 bits
    const int l = -s;
    if (v == 0) return 0;
    if (l < 31) {
      const i32 r = static_cast<i32>(static_cast<u32>(v) << l);
      if ((r >> l) == v) return r;
    }
    return v < 0 ? kI32Min : kI32Max;
  }
  if (s > 31) return 0;  // |v| < 2^31 ≤ 2^(s−1): rounds to 0
  return ((v >> (s - 1)) + 1) >> 1;
}

/// n / d rounded to nearest (ties away from zero), d > 0.
[[nodiscard]] constexpr i64 div_round(i64 n, i64 d) {
  return n >= 0 ? (n + d / 2) / d : -((-n + d / 2) / d);
}

/// rshr64(v, s) for 1 ≤ s ≤ 63 when the result fits 31 bits (|v| < 2^(s+30)), in 32-bit
/// operations on the two halves of v (a variable 64-bit shift is a long sequence on Thumb-1).
/// Same bits as rshr64: floor(v / 2^(s−1)) then halved with rounding up.
[[nodiscard]] constexpr i32 rshr64_to32(i64 v, int s) {
  const int k = s - 1;
  const u32 lo = static_cast<u32>(static_cast<u64>(v));
  const i32 hi = static_cast<i32>(v >> 32);
  i32 t = 0;
  if (k >= 32) t = hi >> (k - 32);
  else if (k == 0) t = static_cast<i32>(lo);
  else t = static_cast<i32>((lo >> k) | (static_cast<u32>(hi) << (32 - k)));
  return (t >> 1) + (t & 1);
}

/// Number of significant bits of a 32-bit x (0 for 0), in 32-bit operations.
[[nodiscard]] constexpr int bit_length32(u32 x) {
  int n = 0;
  if (x >> 16) { n += 16; x >>= 16; }
  if (x >> 8) { n += 8; x >>= 8; }
  if (x >> 4) { n += 4; x >>= 4; }
  if (x >> 2) { n += 2; x >>= 2; }
  if (x >> 1) { n += 1; x >>= 1; }
  return n + static_cast<int>(x);
}

/// Number of significant bits of x (0 for 0): bit_length(1) = 1, bit_length(2^k) = k+1.
[[nodiscard]] constexpr int bit_length(u64 x) {
  const u32 hi = static_cast<u32>(x >> 32);
  return hi != 0u ? 32 + bit_length32(hi) : bit_length32(static_cast<u32>(x));
}

/// block_bits() for int32 values in 32-bit operations: out[i] = round(v[i] / 2^shift) with
/// the largest |out| in [2^(bits−1), 2^bits]. False (out zero, shift 0) for all-zero v.
template <std::size_t N>
[[nodiscard]] constexpr bool block_bits32(const i32 (&v)[N], i32 (&out)[N], int& shift, int bits) {
  u32 m = 0;
  for (std::size_t i = 0; i < N; ++i) {
    const u32 a = uabs32(v[i]);
    m = a > m ? a : m;
  }
  shift = 0;
  if (m == 0) {
    for (std::size_t i = 0; i < N; ++i) out[i] = 0;
    return false;
  }
  shift = bit_length32(m) - bits;
  if (shift <= 0) {  // every |v| < 2^(bits−1) scaled up: a plain left shift
    for (std::size_t i = 0; i < N; ++i) out[i] = static_cast<i32>(static_cast<u32>(v[i]) << -shift);
  } else {
    for (std::size_t i = 0; i < N; ++i) out[i] = ((v[i] >> (shift - 1)) + 1) >> 1;
  }
  return true;
}

/// 16×16 → 32: both operands must satisfy |x| ≤ 2^15 (then |a·b| ≤ 2^30).
[[nodiscard]] constexpr i32 mul16(i32 a, i32 b) { return a * b; }

/// int32 × (|b| ≤ 2^15) → exact int64 from two 32-bit products: a = hi·2^16 + lo with
/// lo ∈ [0, 2^16), so |hi·b| ≤ 2^30 and |lo·b| < 2^31 both fit int32.
[[nodiscard]] constexpr i64 mul32x16_split(i32 a, i32 b) {
  const i32 hi = a >> 16;
  const i32 lo = static_cast<i32>(static_cast<u32>(a) & 0xFFFFu);
  return shl64(static_cast<i64>(hi * b), 16) + static_cast<i64>(lo * b);
}

/// ARMv6-M (Cortex-M0/M0+) has no 32×32 → 64 multiply: there the wide products below use
/// their split forms (16×16 MULS inline, no call to the generic 64×64 __aeabi_lmul); elsewhere
/// one widening multiply. Exact either way, so bit-identical.
#if defined(__ARM_ARCH_6M__)
inline constexpr bool kSplitProducts = true;
#else
inline constexpr bool kSplitProducts = false;
#endif

/// int32 × (|b| ≤ 2^15) → exact int64.
[[nodiscard]] constexpr i64 mul32x16(i32 a, i32 b) {
  if constexpr (kSplitProducts) return mul32x16_split(a, b);
  return static_cast<i64>(a) * b;
}

/// int32 × int32 → exact int64 from four 16×16 products: a = ah·2^16 + al, b = bh·2^16 + bl
/// with al, bl ∈ [0, 2^16): |ah·bh| ≤ 2^30, |ah·bl|, |al·bh| < 2^31 and al·bl < 2^32 (unsigned).
[[nodiscard]] constexpr i64 mul64_split(i32 a, i32 b) {
  const i32 ah = a >> 16, bh = b >> 16;
  const u32 al = static_cast<u32>(a) & 0xFFFFu, bl = static_cast<u32>(b) & 0xFFFFu;
  const i64 mid = static_cast<i64>(ah * static_cast<i32>(bl)) + static_cast<i64>(static_cast<i32>(al) * bh);
  return shl64(static_cast<i64>(ah * bh), 32) + shl64(mid, 16) + static_cast<i64>(al * bl);
}

/// a² as int64 from three 16×16 products (a = ah·2^16 + al: ah², 2·ah·al, al²). Exact.
[[nodiscard]] constexpr i64 sq64_split(i32 a) {
  const i32 ah = a >> 16;
  const u32 al = static_cast<u32>(a) & 0xFFFFu;
  return shl64(static_cast<i64>(ah * ah), 32) + shl64(static_cast<i64>(ah * static_cast<i32>(al)), 17) +
         static_cast<i64>(al * al);
}
/// a² as int64.
[[nodiscard]] constexpr i64 sq64(i32 a) {
  if constexpr (kSplitProducts) return sq64_split(a);
  return static_cast<i64>(a) * a;
}

/// int32 × int32 → int64.
[[nodiscard]] constexpr i64 mul64(i32 a, i32 b) {
  if constexpr (kSplitProducts) return mul64_split(a, b);
  return static_cast<i64>(a) * b;
}

/// floor(√x), digit by digit (no multiply, no divide); rounded to nearest when `nearest`. One
/// method for both widths: isqrt32 is it; isqrt64 below gives its u64 digits in 32-bit words.
template <typename U>
[[nodiscard]] constexpr U isqrt_digits(U x, bool nearest) {
  U rem = x, root = 0;
  U bit = static_cast<U>(1) << (sizeof(U) * 8 - 2);
  while (bit > rem) bit >>= 2;
  while (bit != 0) {
    if (rem >= root + bit) {
      rem -= root + bit;
      root = (root >> 1) + bit;
    } else {
      root >>= 1;
    }
    bit >>= 2;
  }
  // rem = x − root²; round up when x > root² + root, i.e. √x ≥ root + ½.
  if (nearest && rem > root) ++root;
  return root;
}
[[nodiscard]] constexpr u32 isqrt32(u32 x, bool nearest = true) { return isqrt_digits<u32>(x, nearest); }
/// The same digits as isqrt_digits<u64> (root and remainder, so the same result), in 32-bit
/// words where they fit, for 32-bit cores without 64-bit registers: the high word's root by
/// isqrt32, then the low word two bits a step (root r → 2r or 2r + 1: subtract 4r + 1 from
/// the remainder 4·rem + the next two bits when it fits). The remainder stays ≤ 2r, so it fits
/// 32 bits for 14 of the 16 low steps; the last two run in 64 bits.
[[nodiscard]] constexpr u64 isqrt64(u64 x, bool nearest = true) {
  const u32 hi = static_cast<u32>(x >> 32), lo = static_cast<u32>(x);
  u32 root = isqrt32(hi, false);  // < 2^16
  u32 rem = hi - root * root;     // ≤ 2·root
  for (int i = 15; i >= 2; --i) {
    rem = (rem << 2) | ((lo >> (2 * i)) & 3u);  // < 2^(19+k) after k low steps: ≤ 2^32 for k ≤ 13
    const u32 trial = (root << 2) | 1u;
    root <<= 1;
    if (rem >= trial) {
      rem -= trial;
      root |= 1u;
    }
  }
  u64 rem64 = rem, root64 = root;
  for (int i = 1; i >= 0; --i) {
    rem64 = (rem64 << 2) | ((lo >> (2 * i)) & 3u);
    const u64 trial = (root64 << 2) | 1u;
    root64 <<= 1;
    if (rem64 >= trial) {
      rem64 -= trial;
      root64 |= 1u;
    }
  }
  // rem = x − root²; round up when x > root² + root (as isqrt_digits).
  if (nearest && rem64 > root64) ++root64;
  return root64;
}

/// Shift that brings the largest magnitude m (> 0) into [2^(bits−1), 2^bits) as a mantissa:
/// value = mantissa · 2^shift. Negative shift = the values are small and get shifted left.
[[nodiscard]] constexpr int block_shift(u64 m, int bits) { return bit_length(m) - bits; }

/// Block floating point: out[i] = round(v[i] / 2^shift) with the largest |out| in
/// [2^(bits−1), 2^bits] (bits-bit mantissas, one shared exponent; bits ≤ 31). False (out
/// zero, shift 0) for all-zero v.
template <std::size_t N>
[[nodiscard]] constexpr bool block_bits(const i64 (&v)[N], i32 (&out)[N], int& shift, int bits) {
  u64 m = 0;
  for (std::size_t i = 0; i < N; ++i) {
    const u64 a = static_cast<u64>(abs64(v[i]));
    m = a > m ? a : m;
  }
  shift = 0;
  if (m == 0) {
    for (std::size_t i = 0; i < N; ++i) out[i] = 0;
    return false;
  }
  shift = block_shift(m, bits);  // m >> shift ∈ [2^(bits−1), 2^bits); rounding may reach 2^bits
  if (shift <= 0 || bits > 30) {
    for (std::size_t i = 0; i < N; ++i) out[i] = sat32(rshr64(v[i], shift));
  } else {
    for (std::size_t i = 0; i < N; ++i) out[i] = rshr64_to32(v[i], shift);
  }
  return true;
}

/// 15-bit mantissas (|out| ≤ 2^15, the 16×16 product contract).
template <std::size_t N>
[[nodiscard]] constexpr bool block15(const i64 (&v)[N], i32 (&out)[N], int& shift) {
  return block_bits<N>(v, out, shift, 15);
}

/// 2^15 · w/|w| from 15-bit mantissas w (|w_i| ≤ 2^15, not all zero): 16×16 products, a
/// 32-bit square root and one 32-bit division (the reciprocal of |w|).
template <std::size_t N>
constexpr void unit15_of_mantissas(const i32 (&w)[N], i32 (&out)[N]) {
  static_assert(N <= 4, "sum of squares kept below 2^33");
  u64 n2 = 0;
  for (std::size_t i = 0; i < N; ++i) n2 += static_cast<u64>(static_cast<i64>(mul16(w[i], w[i])));
  // n2 ≤ N·2^30 ≤ 2^32, and 2^32 only when all four mantissas are ±2^15 (then |w| = 2^16).
  const u32 n = n2 > 0xFFFFFFFFu ? (1u << 16) : isqrt32(static_cast<u32>(n2));  // ∈ [2^14, 2^16]
  const u32 r = (static_cast<u32>(1) << 31) / n;  // 2^31/|w| ∈ [2^15, 2^17]
  for (std::size_t i = 0; i < N; ++i) {
    // |w|·r ≤ 2^15 · 2^17 = 2^32: unsigned; 2^15·w/|w| = w·r / 2^16.
    const u32 p = uabs32(w[i]) * r;
    const i32 mag = static_cast<i32>((p + (1u << 15)) >> 16);
    out[i] = w[i] < 0 ? -mag : mag;
  }
}

/// 15-bit block mantissas of an int64 vector (block15) or of an int32 one (in 32-bit operations).
/// An int64 vector whose elements all fit int32 takes the 32-bit form: block_bits() and
/// block_bits32() pick the same shift and round alike, so the mantissas are the same.
template <std::size_t N>
constexpr bool block_mantissas15(const i64 (&v)[N], i32 (&w)[N], int& sh) {
  i32 v32[N];  // written before use
  for (std::size_t i = 0; i < N; ++i) {
    if (v[i] < kI32Min || v[i] > kI32Max) return block15<N>(v, w, sh);
    v32[i] = static_cast<i32>(v[i]);
  }
  return block_bits32<N>(v32, w, sh, 15);
}
template <std::size_t N>
constexpr bool block_mantissas15(const i32 (&v)[N], i32 (&w)[N], int& sh) { return block_bits32<N>(v, w, sh, 15); }

/// Unit vector with 15-bit precision: out = round(2^15 · v/|v|) (Q15, |out[i]| ≤ 2^15), from an
/// int64 or int32 vector. False for v = 0.
template <typename T, std::size_t N>
[[nodiscard]] constexpr bool unit15(const T (&v)[N], i32 (&out)[N]) {
  i32 w[N];  // block_mantissas15() writes every element
  int sh = 0;
  if (!block_mantissas15<N>(v, w, sh)) {
    for (std::size_t i = 0; i < N; ++i) out[i] = 0;
    return false;
  }
  unit15_of_mantissas<N>(w, out);
  return true;
}

/// Unit vector with full Q30 precision (64-bit products; for the state quaternion, the
/// initialisation and other rare or precision-critical paths). v may be any int64 vector
/// with |v[i]| < 2^62. False for v = 0.
template <std::size_t N>
[[nodiscard]] constexpr bool unit30(const i64 (&v)[N], i32 (&out)[N]) {
  static_assert(N <= 4, "sum of squares below 2^64");
  u64 m = 0;
  for (std::size_t i = 0; i < N; ++i) {
    const u64 a = static_cast<u64>(abs64(v[i]));
    m = a > m ? a : m;
  }
  if (m == 0) {
    for (std::size_t i = 0; i < N; ++i) out[i] = 0;
    return false;
  }
  // Bring the largest magnitude to [2^30, 2^31): squares < 2^62, the sum of four < 2^64.
  const int sh = block_shift(m, 31);
  i32 w[N];  // block_bits*() writes every element
  for (std::size_t i = 0; i < N; ++i) w[i] = sat32(rshr64(v[i], sh));
  u64 n2 = 0;
  for (std::size_t i = 0; i < N; ++i) n2 += static_cast<u64>(mul64(w[i], w[i]));
  const u64 n = isqrt64(n2);                        // ∈ [2^30, 2^32)
  const u64 r = (static_cast<u64>(1) << 62) / n;    // 2^62/|w| ∈ (2^30, 2^32]
  for (std::size_t i = 0; i < N; ++i) {
    // |w|·r < 2^31 · 2^32: unsigned 64 (the reciprocal product, 64-bit).
    const u64 p = static_cast<u64>(uabs32(w[i])) * r;
    const i64 mag = static_cast<i64>((p + (static_cast<u64>(1) << 31)) >> 32);
    out[i] = sat32(w[i] < 0 ? -mag : mag);
  }
  return true;
}

/// Unit quaternion (or vector) from a nearly unit Q30 one, as after one integration step:
/// with e = |v|² − 1, 1/|v| = 1 − e/2 + 3e²/8 − 5e³/16 + O(e⁴), which for |e| < 2^-7 is within
/// 2^-29 of the exact value; ten 64-bit products, no square root and no division. Anything
/// farther from unit length goes through unit30(). False for v = 0.
template <std::size_t N>
[[nodiscard]] constexpr bool renorm30(const i64 (&v)[N], i32 (&out)[N]) {
  static_assert(N <= 4, "sum of squares below 2^64");
  constexpr i64 kLim = static_cast<i64>(1) << 31;
  bool near = true;
  for (std::size_t i = 0; i < N; ++i) near = near && v[i] < kLim && v[i] > -kLim;
  if (near) {
    u64 n2 = 0;  // Q60, < 4·2^62
    for (std::size_t i = 0; i < N; ++i) n2 += static_cast<u64>(sq64(static_cast<i32>(v[i])));
    const u64 one = static_cast<u64>(1) << 60;
    const u64 lim = static_cast<u64>(1) << 53;  // |e| < 2^-7
    if (n2 < one + lim && n2 + lim > one) {
      const i32 e = static_cast<i32>(rshr64(static_cast<i64>(n2 - one), 30));  // Q30, |e| ≤ 2^23
      const i32 e2 = static_cast<i32>(rshr64(sq64(e), 30));
      const i32 e3 = static_cast<i32>(rshr64(mul64(e2, e), 30));
      const i32 r = kOneQ30 - static_cast<i32>(rshr64(e, 1)) + static_cast<i32>(rshr64(3 * static_cast<i64>(e2), 3)) -
                    static_cast<i32>(rshr64(5 * static_cast<i64>(e3), 4));
      for (std::size_t i = 0; i < N; ++i) out[i] = sat32(rshr64(mul64(static_cast<i32>(v[i]), r), 30));
      return true;
    }
  }
  return unit30<N>(v, out);
}

/// A coefficient in [0, 2) held as a 15-bit mantissa and a shift (c = m / 2^sh), so that
/// c · x for a 32-bit x is one mul32x16 (two MULS on M0) with ~2^-15 relative precision.
struct Coef {
  i32 m = 0;
  int sh = 0;
  /// From v / 2^q, v ≥ 0 (v = 0 gives the zero coefficient).
  [[nodiscard]] static constexpr Coef from(i64 v, int q) {
    Coef c;
    if (v <= 0) return c;
    const int s = block_shift(static_cast<u64>(v), 15);  // v >> s ∈ [2^14, 2^15)
    if (q - s > 62) return c;  // below 2^-47: rounds every product to 0 anyway
    c.m = static_cast<i32>(rshr64(v, s));
    c.sh = q - s;
    return c;
  }
  /// c · x rounded, as int64. For c < 2^-1 (sh ≥ 16, the low-pass and bias gains) in 32-bit
  /// operations: with x = xh·2^16 + xl, c·x = (xh·m + xl·m/2^16) / 2^(sh−16), the low half
  /// rounded first, then the sum (within one LSB of round(c·x); no 64-bit shift, which is a
  /// long sequence on Thumb-1). Otherwise exactly round(c·x) from the 64-bit product.
  [[nodiscard]] constexpr i64 mul(i32 x) const {
    if (sh >= 16) {
      const i32 xh = x >> 16;
      const u32 xl = static_cast<u32>(x) & 0xFFFFu;
      const i32 lo = static_cast<i32>((xl * static_cast<u32>(m) + 0x8000u) >> 16);  // xl·m < 2^31
      return rshr32(static_cast<i32>(xh * m + lo), sh - 16);  // |xh·m| ≤ 2^30
    }
    return rshr64(mul32x16(x, m), sh);
  }
};

}  // namespace marg::fx
