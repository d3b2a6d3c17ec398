// A bounded text writer for the node's text output and command replies: integers, fixed-
// point decimals and hex by hand (no printf, no heap). Writes past cap are counted but not
// stored, so size() > cap tells the caller the text did not fit.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

namespace app {

class TextWriter {
 public:
  TextWriter(char* buf, std::size_t cap) : buf_(buf), cap_(cap) {}
  void ch(char c) {
    if (n_ < cap_) buf_[n_] = c;
    ++n_;
  }
  void str(const char* s) {
    while (*s != '\0') ch(*s++);
  }
  void u64(std::uint64_t v) {
    if (v <= 0xFFFFFFFFu) {  // 32-bit division where it suffices (an M0 has no 64-bit divide)
      digits(static_cast<std::uint32_t>(v));
    } else {
      digits(v);
    }
  }
  void u32(std::uint32_t v) { digits(v); }
  void i64(std::int64_t v) {
    if (v < 0) {
      ch('-');
      u64(static_cast<std::uint64_t>(-(v + 1)) + 1u);
    } else {
      u64(static_cast<std::uint64_t>(v));
    }
  }
  /// v with `decimals` digits after the point (1..6), clamped to ±1000 (±1e5 for ≤ 3 digits); "nan" if not finite.
  void fixed(float v, int decimals = 6) {
    if (!std::isfinite(v)) {
      str("nan");
      return;
    }
    const float lim = decimals > 3 ? 1000.0f : 1.0e5f;  // keeps the scaled value in 32 bits
    if (v > lim) v = lim;
    if (v < -lim) v = -lim;
    std::uint64_t scale = 1;
    for (int i = 0; i < decimals; ++i) scale *= 10u;
    const long scaled = std::lround(v * static_cast<float>(scale));  // float, as the text lines always were
    if (scaled < 0) ch('-');
    const auto a = static_cast<std::uint64_t>(scaled < 0 ? -scaled : scaled);
    if (a <= 0xFFFFFFFFu && scale <= 0xFFFFFFFFu) {  // always, for 1..6 decimals: 32-bit digits
      point(static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(scale));
    } else {
      point(a, scale);
    }
  }
  void hex(std::uint32_t v, int digits = 8) {
    ch('0');
    ch('x');
    for (int shift = 4 * (digits - 1); shift >= 0; shift -= 4) {
      const unsigned d = (v >> static_cast<unsigned>(shift)) & 0xFu;
      ch(static_cast<char>(d < 10u ? '0' + static_cast<int>(d) : 'a' + static_cast<int>(d - 10u)));
    }
  }
  [[nodiscard]] std::size_t size() const { return n_; }

 private:
  template <typename U>
  void digits(U v) {
    char tmp[20];
    int k = 0;
    do {
      tmp[k++] = static_cast<char>('0' + static_cast<int>(v % 10u));
      v /= 10u;
    } while (v != 0u);
    while (k > 0) ch(tmp[--k]);
  }
  /// a / scale, a point, then the digits of a % scale (scale a power of ten).
  template <typename U>
  void point(U a, U scale) {
    digits(a / scale);
    ch('.');
    U frac = a % scale;
    for (U div = scale / 10u; div > 0u; div /= 10u) {
      ch(static_cast<char>('0' + static_cast<int>(frac / div)));
      frac %= div;
    }
  }

  char* buf_;
  std::size_t cap_;
  std::size_t n_ = 0;
};

}  // namespace app
