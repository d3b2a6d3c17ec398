// ICM-20948 driver, see icm20948.hpp.
#include "drivers/icm20948.hpp"

#include <cmath>

namespace drivers {
namespace c = icm20948;
namespace {
constexpr std::uint8_t kFifoEn2 =
    c::bits::kAccelFifoEn | c::bits::kGyroZFifoEn | c::bits::kGyroYFifoEn | c::bits::kGyroXFifoEn;
}  // namespace

Icm20948::Icm20948(hal::I2c& bus, hal::Clock& clock, std::uint8_t addr, const Icm20948Config& config)
    : bus_(bus), clock_(clock), addr_(addr), config_(config) {}

hal::Status Icm20948::select_bank(std::uint8_t bank) {
  if (bank_ == bank) return hal::Status::Ok;
  ++counters_.transfers;
  const hal::Status s = bus_.write_reg(addr_, c::kRegBankSel, c::bank_sel(bank));
  if (s != hal::Status::Ok) {
    ++counters_.bus_errors;
    bank_ = 0xFF;
    return s;
  }
  bank_ = bank;
  return s;
}

hal::Status Icm20948::rd(c::Reg reg, hal::Bytes out) {
  hal::Status s = select_bank(reg.bank);
  if (s != hal::Status::Ok) return s;
  ++counters_.transfers;
  s = bus_.read_regs(addr_, reg.addr, out);
  if (s != hal::Status::Ok) {
    ++counters_.bus_errors;
    bank_ = 0xFF;  // we no longer know what the chip did
  }
  return s;
}

hal::Status Icm20948::wr(c::Reg reg, std::uint8_t value) {
  hal::Status s = select_bank(reg.bank);
  if (s != hal::Status::Ok) return s;
  ++counters_.transfers;
  s = bus_.write_reg(addr_, reg.addr, value);
  if (s != hal::Status::Ok) {
    ++counters_.bus_errors;
    bank_ = 0xFF;
  }
  return s;
}

hal::Status Icm20948::probe() {
  bank_ = 0xFF;  // a probe must not trust the cache (the chip may have reset)
  std::uint8_t id = 0;
  const hal::Status s = rd(c::reg::WHO_AM_I, hal::Bytes(&id, 1));
  if (s != hal::Status::Ok) return s;
  return id == c::kWhoAmIValue ? hal::Status::Ok : hal::Status::WrongId;
}

float Icm20948::gyro_range_rad_s() const {
  return 32768.0f / c::gyro_lsb_per_dps(config_.gyro_fs) * kDegToRad;
}
float Icm20948::acc_range_m_s2() const {
  return 32768.0f / c::acc_lsb_per_g(config_.acc_fs) * kStandardGravity;
}

hal::Status Icm20948::init() {
  hal::Status s = probe();
  if (s != hal::Status::Ok) return s;
  if ((s = wr(c::reg::PWR_MGMT_1, c::bits::kDeviceReset)) != hal::Status::Ok) return s;
  bank_ = 0;  // reset selects bank 0
  bool done = false;
  for (int i = 0; i < 20 && !done; ++i) {
    clock_.sleep_us(1000);
    std::uint8_t v = 0;
    if (rd(c::reg::PWR_MGMT_1, hal::Bytes(&v, 1)) == hal::Status::Ok) done = (v & c::bits::kDeviceReset) == 0;
  }
  if (!done) return hal::Status::Timeout;
  stuck_.reset();
  if ((s = wr(c::reg::PWR_MGMT_1, c::bits::kClkSelAuto)) != hal::Status::Ok) return s;  // wake
  clock_.sleep_us(1000);
  if ((s = wr(c::reg::PWR_MGMT_2, 0)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::USER_CTRL, 0)) != hal::Status::Ok) return s;  // I2C master off for bypass
  if ((s = wr(c::reg::INT_PIN_CFG, config_.bypass ? c::bits::kBypassEn : 0)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::INT_ENABLE_1, config_.drdy_int1 ? c::bits::kRawData0Rdy : 0)) != hal::Status::Ok) return s;
  const auto gfs = static_cast<unsigned>(config_.gyro_fs);
  const auto afs = static_cast<unsigned>(config_.acc_fs);
  if ((s = wr(c::reg::GYRO_CONFIG_2, 0)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::ACCEL_CONFIG_2, 0)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::GYRO_SMPLRT_DIV, config_.smplrt_div)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::ACCEL_SMPLRT_DIV_1, 0)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::ACCEL_SMPLRT_DIV_2, config_.smplrt_div)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::ACCEL_CONFIG, c::config_1(config_.acc_dlpf, afs, true))) != hal::Status::Ok) return s;
  if (config_.fifo) {
    // Empty, snapshot mode, accelerometer + gyro, then on; before the rate that starts it.
    if ((s = wr(c::reg::FIFO_RST, c::bits::kFifoAll)) != hal::Status::Ok) return s;
    if ((s = wr(c::reg::FIFO_RST, 0)) != hal::Status::Ok) return s;
    if ((s = wr(c::reg::FIFO_MODE, c::bits::kFifoSnapshot)) != hal::Status::Ok) return s;
    if ((s = wr(c::reg::FIFO_EN_2, kFifoEn2)) != hal::Status::Ok) return s;
    if ((s = wr(c::reg::USER_CTRL, c::bits::kFifoEn)) != hal::Status::Ok) return s;
  }
  fifo_fresh_ = true;
  fifo_reset_pending_ = false;
  if ((s = wr(c::reg::GYRO_CONFIG_1, c::config_1(config_.gyro_dlpf, gfs, true))) != hal::Status::Ok) return s;
  if ((s = select_bank(0)) != hal::Status::Ok) return s;
  if ((s = check_config()) != hal::Status::Ok) return s;
  ++counters_.inits;
  return hal::Status::Ok;
}

hal::Status Icm20948::check_config() {
  // Bank 0: WHO_AM_I .. INT_ENABLE_1 in one burst.
  std::uint8_t b0[0x12] = {};
  hal::Status s = rd(c::reg::WHO_AM_I, hal::Bytes(b0, sizeof b0));
  if (s != hal::Status::Ok) return s;
  if (b0[0x00] != c::kWhoAmIValue) {
    ++counters_.config_mismatches;
    return hal::Status::WrongId;
  }
  bool ok = b0[0x03] == (config_.fifo ? c::bits::kFifoEn : 0) && b0[0x06] == c::bits::kClkSelAuto && b0[0x07] == 0 &&
            b0[0x0F] == (config_.bypass ? c::bits::kBypassEn : 0) &&
            b0[0x11] == (config_.drdy_int1 ? c::bits::kRawData0Rdy : 0);
  // Bank 2: GYRO_SMPLRT_DIV .. GYRO_CONFIG_2 and ACCEL_SMPLRT_DIV_1 .. ACCEL_CONFIG_2.
  std::uint8_t g[3] = {}, a[6] = {};
  if (ok) {
    if ((s = rd(c::reg::GYRO_SMPLRT_DIV, hal::Bytes(g, 3))) != hal::Status::Ok) return s;
    if ((s = rd(c::reg::ACCEL_SMPLRT_DIV_1, hal::Bytes(a, 6))) != hal::Status::Ok) return s;
    ok = g[0] == config_.smplrt_div &&
         g[1] == c::config_1(config_.gyro_dlpf, static_cast<unsigned>(config_.gyro_fs), true) &&
         g[2] == 0 && a[0] == 0 && a[1] == config_.smplrt_div &&
         a[4] == c::config_1(config_.acc_dlpf, static_cast<unsigned>(config_.acc_fs), true) && a[5] == 0;
  }
  if ((s = select_bank(0)) != hal::Status::Ok) return s;
  if (ok && config_.fifo) {
    std::uint8_t f[3] = {};  // FIFO_EN_2, FIFO_RST, FIFO_MODE
    if ((s = rd(c::reg::FIFO_EN_2, hal::Bytes(f, 3))) != hal::Status::Ok) return s;
    ok = f[0] == kFifoEn2 && f[1] == 0 && f[2] == c::bits::kFifoSnapshot;
  }
  if (!ok) {
    ++counters_.config_mismatches;
    return hal::Status::ConfigMismatch;
  }
  return hal::Status::Ok;
}

float Icm20948::nominal_period_us() const { return 1e6f / c::gyro_odr_hz(config_.smplrt_div); }

hal::Status Icm20948::fifo_reset() {
  hal::Status s = wr(c::reg::FIFO_RST, c::bits::kFifoAll);
  if (s != hal::Status::Ok) return s;
  fifo_reset_pending_ = false;
  return wr(c::reg::FIFO_RST, 0);
}

hal::Status Icm20948::read_fifo(FifoBatch& out) {
  out.begin(false, fifo_fresh_);
  if (!config_.fifo) return hal::Status::Unsupported;
  std::uint8_t ov = 0, cnt[2] = {};
  hal::Status s = rd(c::reg::INT_STATUS_2, hal::Bytes(&ov, 1));
  if (s != hal::Status::Ok) return s;
  if ((s = rd(c::reg::FIFO_COUNTH, hal::Bytes(cnt, 2))) != hal::Status::Ok) return s;
  if (ov & c::bits::kFifoAll) {
    out.overflow = true;
    fifo_reset_pending_ = true;  // the tail may hold a cut sample: reset after the whole ones
    ++counters_.fifo_overflows;
  }
  const unsigned count = (static_cast<unsigned>(cnt[0]) << 8) | cnt[1];
  if (count > c::fifo::kDepthBytes) {
    // FIFO_CNT beyond the depth (bits 7:5 of FIFO_COUNTH set, or > 4096): not to be trusted.
    ++counters_.fifo_bad_count;
    out.overflow = true;
    const hal::Status f = fifo_reset();
    return f != hal::Status::Ok ? f : hal::Status::Corrupt;
  }
  const unsigned whole = count / static_cast<unsigned>(c::fifo::kSampleBytes);
  out.pending = whole;
  unsigned take = whole < FifoBatch::kMax ? whole : static_cast<unsigned>(FifoBatch::kMax);
  std::uint8_t buf[kBurstSamples * c::fifo::kSampleBytes];
  const float gs = kDegToRad / c::gyro_lsb_per_dps(config_.gyro_fs);
  const float as = kStandardGravity / c::acc_lsb_per_g(config_.acc_fs);
  while (out.n < take) {
    std::size_t k = take - out.n;
    if (k > kBurstSamples) k = kBurstSamples;
    if ((s = rd(c::reg::FIFO_R_W, hal::Bytes(buf, k * c::fifo::kSampleBytes))) != hal::Status::Ok) {
      if (out.n > 0) fifo_fresh_ = false;
      return s;
    }
    for (std::size_t j = 0; j < k; ++j) {
      const std::uint8_t* b = buf + j * c::fifo::kSampleBytes;
      std::int16_t raw[6];
      for (int i = 0; i < 3; ++i) {
        raw[3 + i] = be16(b + 2 * i);
        raw[i] = be16(b + 6 + 2 * i);
      }
      push_fifo_sample(out, raw, gs, as, 0, stuck_, config_.stuck_limit, counters_);
    }
  }
  out.more = whole > take;
  if (!out.more && fifo_reset_pending_) {
    // After an overflow the bytes past the whole samples may be a cut sample: start clean.
    const unsigned rest = count - take * static_cast<unsigned>(c::fifo::kSampleBytes);
    if (rest > 0) {
      ++out.discarded;
      ++counters_.fifo_discarded;
    }
    if ((s = fifo_reset()) != hal::Status::Ok) return s;
  }
  if (out.n == 0) {
    ++counters_.not_ready;
    return hal::Status::NotReady;
  }
  fifo_fresh_ = false;
  return hal::Status::Ok;
}

hal::Status Icm20948::read(ImuReading& out) {
  std::uint8_t st = 0;
  hal::Status s = rd(c::reg::INT_STATUS_1, hal::Bytes(&st, 1));
  if (s != hal::Status::Ok) return s;
  if ((st & c::bits::kRawData0Rdy) == 0) {
    ++counters_.not_ready;
    return hal::Status::NotReady;
  }
  std::uint8_t b[12] = {};  // ACCEL_XOUT_H .. GYRO_ZOUT_L
  if ((s = rd(c::reg::ACCEL_XOUT_H, hal::Bytes(b, sizeof b))) != hal::Status::Ok) return s;
  for (int i = 0; i < 3; ++i) {
    out.raw[3 + i] = be16(b + 2 * i);
    out.raw[i] = be16(b + 6 + 2 * i);
  }
  const float gs = kDegToRad / c::gyro_lsb_per_dps(config_.gyro_fs);
  const float as = kStandardGravity / c::acc_lsb_per_g(config_.acc_fs);
  scale_imu(out, gs, as);
  if (stuck_.update(out.raw, config_.stuck_limit)) {
    ++counters_.stuck;
    return hal::Status::StuckData;
  }
  return hal::Status::Ok;
}

hal::Status Icm20948::average(float (&gyro)[3], float (&acc)[3]) {
  hal::Status s;
  for (int i = 0; i < 3; ++i) gyro[i] = acc[i] = 0.0f;
  for (int n = -1; n < c::selftest::kSamples; ++n) {  // n = -1: discarded
    bool ready = false;
    for (int t = 0; t < 50 && !ready; ++t) {
      std::uint8_t st = 0;
      if ((s = rd(c::reg::INT_STATUS_1, hal::Bytes(&st, 1))) != hal::Status::Ok) return s;
      ready = (st & c::bits::kRawData0Rdy) != 0;
      if (!ready) clock_.sleep_us(1000);
    }
    if (!ready) return hal::Status::Timeout;
    std::uint8_t b[12] = {};
    if ((s = rd(c::reg::ACCEL_XOUT_H, hal::Bytes(b, sizeof b))) != hal::Status::Ok) return s;
    if (n < 0) continue;
    for (int i = 0; i < 3; ++i) {
      acc[i] += static_cast<float>(be16(b + 2 * i));
      gyro[i] += static_cast<float>(be16(b + 6 + 2 * i));
    }
  }
  for (int i = 0; i < 3; ++i) {
    gyro[i] /= static_cast<float>(c::selftest::kSamples);
    acc[i] /= static_cast<float>(c::selftest::kSamples);
  }
  return hal::Status::Ok;
}

hal::Status Icm20948::self_test_body() {
  namespace st = c::selftest;
  hal::Status s;
  // 250 dps / ±2 g, DLPF on, INT off.
  if ((s = wr(c::reg::INT_ENABLE_1, 0)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::GYRO_CONFIG_1, c::config_1(1, 0, true))) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::ACCEL_CONFIG, c::config_1(1, 0, true))) != hal::Status::Ok) return s;
  clock_.sleep_us(st::kSettleUs);
  float g_off[3], a_off[3], g_on[3], a_on[3];
  if ((s = average(g_off, a_off)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::GYRO_CONFIG_2, c::bits::kGyroCtenXyz)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::ACCEL_CONFIG_2, c::bits::kAccelStEnXyz)) != hal::Status::Ok) return s;
  clock_.sleep_us(st::kSettleUs);
  if ((s = average(g_on, a_on)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::GYRO_CONFIG_2, 0)) != hal::Status::Ok) return s;
  if ((s = wr(c::reg::ACCEL_CONFIG_2, 0)) != hal::Status::Ok) return s;
  std::uint8_t gcode[3] = {}, acode[3] = {};
  if ((s = rd(c::reg::SELF_TEST_X_GYRO, hal::Bytes(gcode, 3))) != hal::Status::Ok) return s;
  if ((s = rd(c::reg::SELF_TEST_X_ACCEL, hal::Bytes(acode, 3))) != hal::Status::Ok) return s;
  if ((s = select_bank(0)) != hal::Status::Ok) return s;
  bool pass = true;
  for (int i = 0; i < 3; ++i) {
    const float g_resp = g_on[i] - g_off[i];
    const float a_resp = a_on[i] - a_off[i];
    if (gcode[i] != 0) {
      const float otp = st::kOtpBase * std::pow(1.01f, static_cast<float>(gcode[i]) - 1.0f);
      ratios_[i] = g_resp / otp;
      pass = pass && ratios_[i] >= st::kGyroMinRatio;
    } else {
      ratios_[i] = 0.0f;
      pass = pass && std::fabs(g_resp) / c::gyro_lsb_per_dps(c::GyroFs::Dps250) >= st::kGyroMinDps;
    }
    if (acode[i] != 0) {
      const float otp = st::kOtpBase * std::pow(1.01f, static_cast<float>(acode[i]) - 1.0f);
      ratios_[3 + i] = a_resp / otp;
      pass = pass && ratios_[3 + i] >= st::kAccMinRatio && ratios_[3 + i] <= st::kAccMaxRatio;
    } else {
      ratios_[3 + i] = 0.0f;
      const float mg = std::fabs(a_resp) / c::acc_lsb_per_g(c::AccFs::G2) * 1000.0f;
      pass = pass && mg >= st::kAccMinMg && mg <= st::kAccMaxMg;
    }
  }
  return pass ? hal::Status::Ok : hal::Status::SelfTestFailed;
}

hal::Status Icm20948::self_test() {
  hal::Status s = init();  // awake, rates set, INT routing known
  if (s != hal::Status::Ok) return s;
  const hal::Status result = self_test_body();
  const hal::Status re = init();
  if (result != hal::Status::Ok) return result;
  return re;
}

}  // namespace drivers
