// Output line formatting: see line_format.hpp.
#include "app/line_format.hpp"

#include "app/text_writer.hpp"

namespace app {

std::size_t format_line(char* buf, std::size_t cap, std::uint32_t seq, std::int64_t t_us,
                        const float (&q)[4], std::uint32_t flags) {
  TextWriter w(buf, cap);
  w.u64(seq);
  w.ch(',');
  w.i64(t_us);
  for (float c : q) {
    w.ch(',');
    w.fixed(c, 6);
  }
  w.ch(',');
  w.hex(flags);
  w.ch('\n');
  return w.size() <= cap ? w.size() : 0;
}

}  // namespace app
