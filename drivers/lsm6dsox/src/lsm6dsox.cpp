// LSM6DSOX driver, see lsm6dsox.hpp. Every transfer goes through rd()/wr(), which count it
// and its failure; no function retries on its own (the application decides).
#include "drivers/lsm6dsox.hpp"

#include <cmath>

namespace drivers {
namespace l = lsm6dsox;

Lsm6dsox::Lsm6dsox(hal::I2c& bus, hal::Clock& clock, std::uint8_t addr,
                   const Lsm6dsoxConfig& config)
    : bus_(bus), clock_(clock), addr_(addr), config_(config) {}

hal::Status Lsm6dsox::rd(std::uint8_t reg, hal::Bytes out) {
  ++counters_.transfers;
  const hal::Status s = bus_.read_regs(addr_, reg, out);
  if (s != hal::Status::Ok) ++counters_.bus_errors;
  return s;
}

hal::Status Lsm6dsox::wr(std::uint8_t reg, std::uint8_t value) {
  ++counters_.transfers;
  const hal::Status s = bus_.write_reg(addr_, reg, value);
  if (s != hal::Status::Ok) ++counters_.bus_errors;
  return s;
}

hal::Status Lsm6dsox::probe() {
  std::uint8_t id = 0;
  const hal::Status s = rd(l::r(l::Reg::WHO_AM_I), hal::Bytes(&id, 1));
  if (s != hal::Status::Ok) return s;
  return id == l::kWhoAmIValue ? hal::Status::Ok : hal::Status::WrongId;
}

hal::Status Lsm6dsox::soft_reset() {
  hal::Status s = wr(l::r(l::Reg::CTRL3_C), l::bits::kSwReset | l::bits::kIfInc);
  if (s != hal::Status::Ok) return s;
  // SW_RESET self-clears within ~50 µs; poll it for up to 10 ms.
  for (int i = 0; i < 100; ++i) {
    clock_.sleep_us(100);
    std::uint8_t v = 0;
    s = rd(l::r(l::Reg::CTRL3_C), hal::Bytes(&v, 1));
    if (s != hal::Status::Ok) return s;
    if ((v & l::bits::kSwReset) == 0) return hal::Status::Ok;
  }
  return hal::Status::Timeout;
}

void Lsm6dsox::expected_block(std::uint8_t (&b)[kCheckLen]) const {
  b[0] = config_.drdy_int1 ? l::bits::kDataReadyPulsed : 0;   // COUNTER_BDR_REG1
  b[1] = 0;                                                    // COUNTER_BDR_REG2
  b[2] = config_.drdy_int1 ? l::bits::kInt1DrdyG : 0;         // INT1_CTRL
  b[3] = 0;                                                    // INT2_CTRL
  b[4] = l::kWhoAmIValue;                                      // WHO_AM_I
  b[5] = l::ctrl1_xl(config_.odr, config_.acc_fs);             // CTRL1_XL
  b[6] = l::ctrl2_g(config_.odr, config_.gyro_fs);             // CTRL2_G
  b[7] = l::bits::kBdu | l::bits::kIfInc;                      // CTRL3_C
}

hal::Status Lsm6dsox::init() {
  hal::Status s = probe();
  if (s != hal::Status::Ok) return s;
  if ((s = soft_reset()) != hal::Status::Ok) return s;
  stuck_.reset();
  std::uint8_t b[kCheckLen];
  expected_block(b);
  // Interface first (BDU so a burst never mixes two samples), then routing, then rates last
  // so the first data-ready edge comes with the final configuration.
  if ((s = wr(l::r(l::Reg::CTRL3_C), b[7])) != hal::Status::Ok) return s;
  if ((s = wr(l::r(l::Reg::CTRL9_XL), l::bits::kCtrl9Default | l::bits::kI3cDisable)) != hal::Status::Ok) return s;
  if ((s = wr(l::r(l::Reg::CTRL5_C), 0)) != hal::Status::Ok) return s;
  if ((s = wr(l::r(l::Reg::COUNTER_BDR_REG1), b[0])) != hal::Status::Ok) return s;
  if ((s = wr(l::r(l::Reg::INT1_CTRL), b[2])) != hal::Status::Ok) return s;
  if ((s = wr(l::r(l::Reg::CTRL1_XL), b[5])) != hal::Status::Ok) return s;
  if ((s = wr(l::r(l::Reg::CTRL2_G), b[6])) != hal::Status::Ok) return s;
  if ((s = check_config()) != hal::Status::Ok) return s;
  ++counters_.inits;
  return hal::Status::Ok;
}

hal::Status Lsm6dsox::check_config() {
  std::uint8_t got[kCheckLen] = {};
  const hal::Status s = rd(kCheckFirst, hal::Bytes(got, kCheckLen));
  if (s != hal::Status::Ok) return s;
  std::uint8_t want[kCheckLen];
  expected_block(want);
  for (std::size_t i = 0; i < kCheckLen; ++i) {
    if (i == 1) continue;  // COUNTER_BDR_REG2: batch counter threshold, not ours
    if (got[i] != want[i]) {
      ++counters_.config_mismatches;
      return i == 4 ? hal::Status::WrongId : hal::Status::ConfigMismatch;
    }
  }
  return hal::Status::Ok;
}

float Lsm6dsox::gyro_range_rad_s() const {
  return 32768.0f * l::gyro_mdps_per_lsb(config_.gyro_fs) * 1e-3f * kDegToRad;
}
float Lsm6dsox::acc_range_m_s2() const {
  return 32768.0f * l::acc_mg_per_lsb(config_.acc_fs) * 1e-3f * kStandardGravity;
}

hal::Status Lsm6dsox::read(ImuReading& out) {
  // STATUS_REG .. OUTZ_H_A in one burst: status, reserved, temperature, gyro, accelerometer.
  constexpr std::size_t kLen = l::r(l::Reg::OUTZ_H_A) - l::r(l::Reg::STATUS_REG) + 1;
  static_assert(kLen == 16, "STATUS_REG..OUTZ_H_A");
  std::uint8_t b[kLen] = {};
  const hal::Status s = rd(l::r(l::Reg::STATUS_REG), hal::Bytes(b, kLen));
  if (s != hal::Status::Ok) return s;
  if ((b[0] & (l::bits::kXlda | l::bits::kGda)) != (l::bits::kXlda | l::bits::kGda)) {
    ++counters_.not_ready;
    return hal::Status::NotReady;
  }
  const std::uint8_t* g = b + (l::r(l::Reg::OUTX_L_G) - l::r(l::Reg::STATUS_REG));
  const std::uint8_t* a = b + (l::r(l::Reg::OUTX_L_A) - l::r(l::Reg::STATUS_REG));
  for (int i = 0; i < 3; ++i) {
    out.raw[i] = le16(g + 2 * i);
    out.raw[3 + i] = le16(a + 2 * i);
  }
  const float gs = l::gyro_mdps_per_lsb(config_.gyro_fs) * 1e-3f * kDegToRad;
  const float as = l::acc_mg_per_lsb(config_.acc_fs) * 1e-3f * kStandardGravity;
  out.gyr_rad_s = {gs * out.raw[0], gs * out.raw[1], gs * out.raw[2]};
  out.acc_m_s2 = {as * out.raw[3], as * out.raw[4], as * out.raw[5]};
  out.gyro_saturated = at_full_scale(out.raw, 3);
  out.acc_saturated = at_full_scale(out.raw + 3, 3);
  if (stuck_.update(out.raw, config_.stuck_limit)) {
    ++counters_.stuck;
    return hal::Status::StuckData;
  }
  return hal::Status::Ok;
}

hal::Status Lsm6dsox::wait_flag(std::uint8_t flag, std::uint32_t timeout_us) {
  for (std::uint32_t waited = 0; waited <= timeout_us; waited += 1000) {
    std::uint8_t st = 0;
    const hal::Status s = rd(l::r(l::Reg::STATUS_REG), hal::Bytes(&st, 1));
    if (s != hal::Status::Ok) return s;
    if (st & flag) return hal::Status::Ok;
    clock_.sleep_us(1000);
  }
  return hal::Status::Timeout;
}

hal::Status Lsm6dsox::average(std::uint8_t first_reg, std::uint8_t flag, float (&avg)[3]) {
  // Discard the first sample after a change, then average the next kSamples.
  hal::Status s = wait_flag(flag, 50000);
  if (s != hal::Status::Ok) return s;
  std::uint8_t b[6];
  if ((s = rd(first_reg, hal::Bytes(b, 6))) != hal::Status::Ok) return s;
  float sum[3] = {0.0f, 0.0f, 0.0f};
  for (int n = 0; n < l::selftest::kSamples; ++n) {
    if ((s = wait_flag(flag, 50000)) != hal::Status::Ok) return s;
    if ((s = rd(first_reg, hal::Bytes(b, 6))) != hal::Status::Ok) return s;
    for (int i = 0; i < 3; ++i) sum[i] += static_cast<float>(le16(b + 2 * i));
  }
  for (int i = 0; i < 3; ++i) avg[i] = sum[i] / static_cast<float>(l::selftest::kSamples);
  return hal::Status::Ok;
}

hal::Status Lsm6dsox::self_test_body() {
  namespace st = l::selftest;
  hal::Status s;
  float off[3], on[3];
  // Accelerometer: ±4 g, 52 Hz, gyro off; positive self-test sign.
  if ((s = wr(l::r(l::Reg::CTRL2_G), 0)) != hal::Status::Ok) return s;
  if ((s = wr(l::r(l::Reg::CTRL1_XL), st::kCtrl1Xl)) != hal::Status::Ok) return s;
  clock_.sleep_us(st::kSettleUs);
  if ((s = average(l::r(l::Reg::OUTX_L_A), l::bits::kXlda, off)) != hal::Status::Ok) return s;
  if ((s = wr(l::r(l::Reg::CTRL5_C), l::bits::kStXlPositive)) != hal::Status::Ok) return s;
  clock_.sleep_us(st::kSettleUs);
  if ((s = average(l::r(l::Reg::OUTX_L_A), l::bits::kXlda, on)) != hal::Status::Ok) return s;
  bool pass = true;
  for (int i = 0; i < 3; ++i) {
    acc_shift_mg_[i] = std::fabs(on[i] - off[i]) * l::acc_mg_per_lsb(l::AccFs::G4);
    pass = pass && acc_shift_mg_[i] >= st::kAccMinMg && acc_shift_mg_[i] <= st::kAccMaxMg;
  }
  if ((s = wr(l::r(l::Reg::CTRL5_C), 0)) != hal::Status::Ok) return s;
  // Gyroscope: 2000 dps, 208 Hz, accelerometer off; positive sign.
  if ((s = wr(l::r(l::Reg::CTRL1_XL), 0)) != hal::Status::Ok) return s;
  if ((s = wr(l::r(l::Reg::CTRL2_G), st::kCtrl2G)) != hal::Status::Ok) return s;
  clock_.sleep_us(st::kSettleUs);
  if ((s = average(l::r(l::Reg::OUTX_L_G), l::bits::kGda, off)) != hal::Status::Ok) return s;
  if ((s = wr(l::r(l::Reg::CTRL5_C), l::bits::kStGPositive)) != hal::Status::Ok) return s;
  clock_.sleep_us(st::kSettleUs);
  if ((s = average(l::r(l::Reg::OUTX_L_G), l::bits::kGda, on)) != hal::Status::Ok) return s;
  for (int i = 0; i < 3; ++i) {
    gyro_shift_dps_[i] =
        std::fabs(on[i] - off[i]) * l::gyro_mdps_per_lsb(l::GyroFs::Dps2000) * 1e-3f;
    pass = pass && gyro_shift_dps_[i] >= st::kGyroMinDps && gyro_shift_dps_[i] <= st::kGyroMaxDps;
  }
  if ((s = wr(l::r(l::Reg::CTRL5_C), 0)) != hal::Status::Ok) return s;
  return pass ? hal::Status::Ok : hal::Status::SelfTestFailed;
}

hal::Status Lsm6dsox::self_test() {
  hal::Status s = probe();
  if (s != hal::Status::Ok) return s;
  // Datasheet procedure starts from BDU set and the other control registers cleared.
  if ((s = wr(l::r(l::Reg::CTRL3_C), l::bits::kBdu | l::bits::kIfInc)) != hal::Status::Ok) return s;
  if ((s = wr(l::r(l::Reg::INT1_CTRL), 0)) != hal::Status::Ok) return s;
  const hal::Status result = self_test_body();
  // Always leave the chip in its working configuration, whatever the outcome.
  const hal::Status re = init();
  if (result != hal::Status::Ok) return result;
  return re;
}

}  // namespace drivers
