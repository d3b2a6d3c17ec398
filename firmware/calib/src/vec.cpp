// Direction names (see vec.hpp).
#include "calib/vec.hpp"

namespace calib {

const char* direction_name(int d) {
  static const char* const kNames[kDirections] = {"+x", "-x", "+y", "-y", "+z", "-z"};
  return d >= 0 && d < kDirections ? kNames[d] : "?";
}

std::uint32_t direction_list(std::uint32_t mask, char* buf, std::uint32_t n) {
  if (n == 0) return 0;
  std::uint32_t k = 0;
  for (int d = 0; d < kDirections; ++d) {
    if (((mask >> d) & 1u) == 0) continue;
    const char* sep = k > 0 ? ", " : "";
    for (const char* p = sep; *p != '\0' && k + 1 < n; ++p) buf[k++] = *p;
    for (const char* p = direction_name(d); *p != '\0' && k + 1 < n; ++p) buf[k++] = *p;
  }
  buf[k] = '\0';
  return k;
}

}  // namespace calib
