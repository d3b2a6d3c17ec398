// LIS3MDL driver, see lis3mdl.hpp.
#include "drivers/lis3mdl.hpp"

#include <cmath>

namespace drivers {
namespace m = lis3mdl;

Lis3mdl::Lis3mdl(hal::I2c& bus, hal::Clock& clock, std::uint8_t addr, const Lis3mdlConfig& config)
    : bus_(bus), clock_(clock), addr_(addr), config_(config) {}

hal::Status Lis3mdl::rd(std::uint8_t reg, hal::Bytes out) {
  ++counters_.transfers;
  // Multi-byte reads need the auto-increment bit in the sub-address.
  const auto sub = static_cast<std::uint8_t>(out.size() > 1 ? (reg | m::kAutoIncrement) : reg);
  const hal::Status s = bus_.read_regs(addr_, sub, out);
  if (s != hal::Status::Ok) ++counters_.bus_errors;
  return s;
}

hal::Status Lis3mdl::wr(std::uint8_t reg, std::uint8_t value) {
  ++counters_.transfers;
  const hal::Status s = bus_.write_reg(addr_, reg, value);
  if (s != hal::Status::Ok) ++counters_.bus_errors;
  return s;
}

hal::Status Lis3mdl::probe() {
  std::uint8_t id = 0;
  const hal::Status s = rd(m::r(m::Reg::WHO_AM_I), hal::Bytes(&id, 1));
  if (s != hal::Status::Ok) return s;
  return id == m::kWhoAmIValue ? hal::Status::Ok : hal::Status::WrongId;
}

void Lis3mdl::expected(std::uint8_t (&c)[kCtrlLen]) const {
  c[0] = m::ctrl1(config_.mode, config_.odr, config_.fast_odr, false);
  c[1] = m::ctrl2(config_.fs);
  c[2] = m::bits::kMdContinuous;
  c[3] = m::ctrl4(config_.mode);
  c[4] = m::bits::kBdu;
}

// The output limit, not the nominal range: ±4 gauss at 6842 LSB/gauss saturates at 4.79 gauss.
float Lis3mdl::range_uT() const { return 32768.0f / m::lsb_per_gauss(config_.fs) * kUtPerGauss; }

hal::Status Lis3mdl::init() {
  hal::Status s = probe();
  if (s != hal::Status::Ok) return s;
  if ((s = wr(m::r(m::Reg::CTRL_REG2), m::bits::kSoftRst)) != hal::Status::Ok) return s;
  bool cleared = false;
  for (int i = 0; i < 100 && !cleared; ++i) {
    clock_.sleep_us(100);
    std::uint8_t v = 0;
    if ((s = rd(m::r(m::Reg::CTRL_REG2), hal::Bytes(&v, 1))) != hal::Status::Ok) return s;
    cleared = (v & m::bits::kSoftRst) == 0;
  }
  if (!cleared) return hal::Status::Timeout;
  stuck_.reset();
  last_ = MagReading{};
  std::uint8_t c[kCtrlLen];
  expected(c);
  // Range, Z mode and BDU before the rate; continuous mode last starts conversions.
  if ((s = wr(m::r(m::Reg::CTRL_REG2), c[1])) != hal::Status::Ok) return s;
  if ((s = wr(m::r(m::Reg::CTRL_REG4), c[3])) != hal::Status::Ok) return s;
  if ((s = wr(m::r(m::Reg::CTRL_REG5), c[4])) != hal::Status::Ok) return s;
  if ((s = wr(m::r(m::Reg::CTRL_REG1), c[0])) != hal::Status::Ok) return s;
  if ((s = wr(m::r(m::Reg::CTRL_REG3), c[2])) != hal::Status::Ok) return s;
  if ((s = check_config()) != hal::Status::Ok) return s;
  ++counters_.inits;
  return hal::Status::Ok;
}

hal::Status Lis3mdl::check_config() {
  std::uint8_t got[kCtrlLen] = {};
  const hal::Status s = rd(m::r(m::Reg::CTRL_REG1), hal::Bytes(got, kCtrlLen));
  if (s != hal::Status::Ok) return s;
  std::uint8_t want[kCtrlLen];
  expected(want);
  for (std::size_t i = 0; i < kCtrlLen; ++i) {
    if (got[i] != want[i]) {
      ++counters_.config_mismatches;
      return hal::Status::ConfigMismatch;
    }
  }
  return hal::Status::Ok;
}

hal::Status Lis3mdl::read(MagReading& out) {
  constexpr std::size_t kLen = m::r(m::Reg::OUT_Z_H) - m::r(m::Reg::STATUS_REG) + 1;
  static_assert(kLen == 7, "STATUS_REG..OUT_Z_H");
  std::uint8_t b[kLen] = {};
  const hal::Status s = rd(m::r(m::Reg::STATUS_REG), hal::Bytes(b, kLen));
  if (s != hal::Status::Ok) return s;
  if ((b[0] & m::bits::kZyxda) == 0) {
    ++counters_.not_ready;
    out = last_;
    out.fresh = false;
    return hal::Status::Ok;
  }
  MagReading r;
  r.fresh = true;
  r.overrun = (b[0] & m::bits::kZyxor) != 0;
  for (int i = 0; i < 3; ++i) r.raw[i] = le16(b + 1 + 2 * i);
  r.overflow = at_full_scale(r.raw, 3);
  const float k = kUtPerGauss / m::lsb_per_gauss(config_.fs);
  r.field_uT = {k * r.raw[0], k * r.raw[1], k * r.raw[2]};
  last_ = r;
  out = r;
  if (stuck_.update(r.raw, config_.stuck_limit)) {
    ++counters_.stuck;
    return hal::Status::StuckData;
  }
  return hal::Status::Ok;
}

hal::Status Lis3mdl::average(float (&avg)[3]) {
  hal::Status s;
  float sum[3] = {0.0f, 0.0f, 0.0f};
  for (int n = -1; n < m::selftest::kSamples; ++n) {  // n = -1: discarded
    std::uint8_t b[7] = {};
    bool ready = false;
    for (int t = 0; t < 50 && !ready; ++t) {
      if ((s = rd(m::r(m::Reg::STATUS_REG), hal::Bytes(b, 7))) != hal::Status::Ok) return s;
      ready = (b[0] & m::bits::kZyxda) != 0;
      if (!ready) clock_.sleep_us(2000);
    }
    if (!ready) return hal::Status::Timeout;
    if (n < 0) continue;
    for (int i = 0; i < 3; ++i) sum[i] += static_cast<float>(le16(b + 1 + 2 * i));
  }
  for (int i = 0; i < 3; ++i) avg[i] = sum[i] / static_cast<float>(m::selftest::kSamples);
  return hal::Status::Ok;
}

hal::Status Lis3mdl::self_test_body() {
  namespace st = m::selftest;
  hal::Status s;
  if ((s = wr(m::r(m::Reg::CTRL_REG1), st::kCtrl1Off)) != hal::Status::Ok) return s;
  if ((s = wr(m::r(m::Reg::CTRL_REG2), st::kCtrl2)) != hal::Status::Ok) return s;
  if ((s = wr(m::r(m::Reg::CTRL_REG3), m::bits::kMdContinuous)) != hal::Status::Ok) return s;
  clock_.sleep_us(20000);
  float off[3], on[3];
  if ((s = average(off)) != hal::Status::Ok) return s;
  if ((s = wr(m::r(m::Reg::CTRL_REG1), st::kCtrl1On)) != hal::Status::Ok) return s;
  clock_.sleep_us(st::kSettleUs);
  if ((s = average(on)) != hal::Status::Ok) return s;
  bool pass = true;
  for (int i = 0; i < 3; ++i) {
    shift_gauss_[i] = std::fabs(on[i] - off[i]) / m::lsb_per_gauss(m::Fs::Gauss12);
    pass = pass && shift_gauss_[i] >= st::kMinGauss[i] && shift_gauss_[i] <= st::kMaxGauss[i];
  }
  if ((s = wr(m::r(m::Reg::CTRL_REG1), st::kCtrl1Off)) != hal::Status::Ok) return s;
  return pass ? hal::Status::Ok : hal::Status::SelfTestFailed;
}

hal::Status Lis3mdl::self_test() {
  hal::Status s = probe();
  if (s != hal::Status::Ok) return s;
  const hal::Status result = self_test_body();
  const hal::Status re = init();
  if (result != hal::Status::Ok) return result;
  return re;
}

}  // namespace drivers
