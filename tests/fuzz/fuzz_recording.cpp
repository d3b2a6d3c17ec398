// libFuzzer harness: the recording reader (marg_host::RecordingReader) on arbitrary file
// content, plain or gzip'd (the reader detects gzip from the content). The input is written
// to an in-memory file (memfd) and opened by its /proc path, so the reader's real zlib path
// runs. Checks: every row it returns has a finite, strictly increasing time; a refusal names
// a line and a reason; a plain file is never read past a NUL byte as if it were text.
#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "fuzz_check.hpp"
#include "marg_host/recording.hpp"

namespace {

int memfd() {
  static const int fd = memfd_create("marg-fuzz-recording", 0);
  FUZZ_CHECK(fd >= 0);
  return fd;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const int fd = memfd();
  FUZZ_CHECK(ftruncate(fd, 0) == 0);
  FUZZ_CHECK(pwrite(fd, data, size, 0) == static_cast<ssize_t>(size));
  const std::string path = "/proc/self/fd/" + std::to_string(fd);

  const bool gzip = size >= 2 && data[0] == 0x1f && data[1] == 0x8b;
  std::size_t newlines = 0;
  for (std::size_t i = 0; i < size; ++i) newlines += data[i] == '\n';

  marg_host::RecordingReader r;
  bool ok = r.open(path);
  std::size_t rows = 0;
  double prev_t = -INFINITY;
  if (ok) {
    marg_host::RecordingRow row;
    while (r.next(row)) {
      FUZZ_CHECK(std::isfinite(row.t_s));
      FUZZ_CHECK(row.t_s > prev_t);
      FUZZ_CHECK(row.mag_new >= -1 && row.mag_new <= 1);
      prev_t = row.t_s;
      ++rows;
    }
    ok = !r.failed();
  }
  if (!ok) {
    FUZZ_CHECK(r.failed());
    FUZZ_CHECK(!r.error().message.empty());
    FUZZ_CHECK(r.error().str().find(path) == 0);
  }
  if (!gzip) {
    // Each row and the header take a line of their own.
    FUZZ_CHECK(r.line() <= newlines + 1);
    FUZZ_CHECK(rows + 1 <= newlines + 1);
    // A NUL byte is no text: the file is refused, not cut short or glued to the next line.
    if (std::memchr(data, 0, size) != nullptr) FUZZ_CHECK(!ok);
  }
  return 0;
}
