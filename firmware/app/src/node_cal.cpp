// The node's calibration sessions behind `cal gyro`, `cal mag ...`, `cal acc ...`
// (docs/protocol.md section 11): bounded work per sample, the fitting code is firmware/calib's.
#include "app/node.hpp"
#include "app/text_writer.hpp"

namespace app {

bool Node::cal_busy() const { return false; }

bool Node::cal_allows(proto::Op) const { return false; }

Node::CalOutcome Node::handle_cal(const proto::Command&, proto::Reply& r, TextWriter&) {
  nack(r, proto::Reason::Unavailable, "calibration sessions not in this build");
  return CalOutcome::Answered;
}

}  // namespace app
