// marg::formats + marg::core + marg::proto: read a recording, run AGOF over it, score it with
// BROAD's metric, and send the last orientation through a wire frame and back.
#include <cstdio>
#include <cstdint>

#include "marg/agof.hpp"
#include "marg_host/metrics.hpp"
#include "marg_host/recording.hpp"
#include "proto/decoder.hpp"
#include "proto/frame.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: recording_demo FILE.csv[.gz]\n");
    return 2;
  }
  marg_host::Recording rec;
  marg_host::ReadError err;
  if (!marg_host::load_recording(argv[1], rec, err)) {
    std::fprintf(stderr, "%s\n", err.str().c_str());
    return 1;
  }
  marg::Agof agof;
  marg_host::SampleConverter conv;
  marg_host::ErrorAccumulator acc;
  for (std::size_t i = 0; i < rec.rows.size(); ++i) {
    (void)agof.update(conv.convert(rec.rows[i]));
    if (agof.initialised() && marg_host::counts(rec, i))
      acc.add(marg_host::sample_error(agof.orientation().cast<double>(), marg_host::truth_nwu(rec, i)));
  }
  const marg_host::SampleError e = acc.rms();
  std::printf("%s: %zu samples scored, total RMSE %.2f deg\n", rec.name.c_str(), acc.count(), e.total);

  proto::Frame f;
  const marg::Quat& q = agof.orientation();
  const float qa[4] = {q[0], q[1], q[2], q[3]};
  proto::set_quat(f, qa);
  f.seq = 1;
  std::uint8_t wire[proto::kMaxWireBytes];
  const std::size_t n = proto::encode(f, hal::Bytes(wire, sizeof wire));
  proto::Decoder dec;
  int frames = 0;
  dec.feed(hal::ConstBytes(wire, n), [&](const proto::Frame& g) { frames += g.q[0] == f.q[0] ? 1 : 0; });
  std::printf("frame: %zu bytes on the wire, decoded %d\n", n, frames);
  return (acc.count() > 0 && frames == 1) ? 0 : 1;
}
