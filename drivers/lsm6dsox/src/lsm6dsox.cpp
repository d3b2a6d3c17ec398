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
  if (config_.fifo) {
    // Both sensors batched at their ODR, a time stamp with every batch event, Continuous mode
    // (the newest words are kept when the host is late); no watermark, no compression.
    const auto odr = static_cast<std::uint8_t>(config_.odr);
    if ((s = wr(l::r(l::Reg::FIFO_CTRL1), 0)) != hal::Status::Ok) return s;
    if ((s = wr(l::r(l::Reg::FIFO_CTRL2), 0)) != hal::Status::Ok) return s;
    if ((s = wr(l::r(l::Reg::FIFO_CTRL3), l::fifo::fifo_ctrl3(odr, odr))) != hal::Status::Ok) return s;
    if ((s = wr(l::r(l::Reg::CTRL10_C), l::bits::kTimestampEn)) != hal::Status::Ok) return s;
    if ((s = wr(l::r(l::Reg::FIFO_CTRL4), l::fifo::fifo_ctrl4(l::fifo::kDecTs1, l::fifo::Mode::Continuous))) != hal::Status::Ok)
      return s;
  }
  slot_ = Slot{};
  fifo_fresh_ = true;
  have_ticks_ = false;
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
  if (config_.fifo) {
    std::uint8_t f[4] = {}, c10 = 0;
    hal::Status s2 = rd(l::r(l::Reg::FIFO_CTRL1), hal::Bytes(f, 4));
    if (s2 != hal::Status::Ok) return s2;
    if ((s2 = rd(l::r(l::Reg::CTRL10_C), hal::Bytes(&c10, 1))) != hal::Status::Ok) return s2;
    const auto odr = static_cast<std::uint8_t>(config_.odr);
    if (f[0] != 0 || f[1] != 0 || f[2] != l::fifo::fifo_ctrl3(odr, odr) ||
        f[3] != l::fifo::fifo_ctrl4(l::fifo::kDecTs1, l::fifo::Mode::Continuous) || c10 != l::bits::kTimestampEn) {
      ++counters_.config_mismatches;
      return hal::Status::ConfigMismatch;
    }
  }
  return hal::Status::Ok;
}

float Lsm6dsox::nominal_period_us() const {
  const float hz = l::odr_hz(static_cast<std::uint8_t>(config_.odr));
  return hz > 0.0f ? 1e6f / hz : 0.0f;
}

hal::Status Lsm6dsox::fifo_flush() {
  // Bypass empties the FIFO; then Continuous again.
  hal::Status s = wr(l::r(l::Reg::FIFO_CTRL4), l::fifo::fifo_ctrl4(l::fifo::kDecTs1, l::fifo::Mode::Bypass));
  if (s != hal::Status::Ok) return s;
  slot_ = Slot{};
  return wr(l::r(l::Reg::FIFO_CTRL4), l::fifo::fifo_ctrl4(l::fifo::kDecTs1, l::fifo::Mode::Continuous));
}

void Lsm6dsox::fifo_emit(FifoBatch& out) {
  const bool complete = slot_.g && slot_.a && slot_.ts;
  if (!complete) {
    // A slot missing a word: the oldest words of a slot overwritten in an overrun.
    ++out.discarded;
    ++counters_.fifo_discarded;
    slot_ = Slot{};
    return;
  }
  const float gs = l::gyro_mdps_per_lsb(config_.gyro_fs) * 1e-3f * kDegToRad;
  const float as = l::acc_mg_per_lsb(config_.acc_fs) * 1e-3f * kStandardGravity;
  // The 32-bit counter unwrapped (it wraps after 2^32 × 25 µs ≈ 29.8 h).
  if (!have_ticks_) ticks_ext_ = slot_.ticks;
  else ticks_ext_ += static_cast<std::uint32_t>(slot_.ticks - last_ticks_);
  have_ticks_ = true;
  last_ticks_ = slot_.ticks;
  push_fifo_sample(out, slot_.raw, gs, as, ticks_ext_ * 25, stuck_, config_.stuck_limit, counters_);
  slot_ = Slot{};
}

void Lsm6dsox::fifo_word(const std::uint8_t* w, FifoBatch& out) {
  const std::uint8_t tag = l::fifo::tag_sensor(w[0]);
  const std::uint8_t cnt = l::fifo::tag_cnt(w[0]);
  if (tag != l::fifo::kTagGyro && tag != l::fifo::kTagAcc && tag != l::fifo::kTagTimestamp) {
    ++counters_.fifo_bad_tags;
    return;
  }
  if (slot_.open && slot_.cnt != cnt) fifo_emit(out);  // a new time slot: the old one is incomplete
  if (!slot_.open) {
    slot_.open = true;
    slot_.cnt = cnt;
  }
  ++slot_.words;
  if (tag == l::fifo::kTagGyro) {
    slot_.g = true;
    for (int i = 0; i < 3; ++i) slot_.raw[i] = le16(w + 1 + 2 * i);
  } else if (tag == l::fifo::kTagAcc) {
    slot_.a = true;
    for (int i = 0; i < 3; ++i) slot_.raw[3 + i] = le16(w + 1 + 2 * i);
  } else {
    slot_.ts = true;
    slot_.ticks = static_cast<std::uint32_t>(w[1]) | (static_cast<std::uint32_t>(w[2]) << 8) |
                  (static_cast<std::uint32_t>(w[3]) << 16) | (static_cast<std::uint32_t>(w[4]) << 24);
  }
  if (slot_.g && slot_.a && slot_.ts) fifo_emit(out);
}

hal::Status Lsm6dsox::read_fifo(FifoBatch& out) {
  out.begin(true, fifo_fresh_);
  if (!config_.fifo) return hal::Status::Unsupported;
  std::uint8_t st[2] = {};
  hal::Status s = rd(l::r(l::Reg::FIFO_STATUS1), hal::Bytes(st, 2));
  if (s != hal::Status::Ok) return s;
  const unsigned level = st[0] | ((st[1] & l::bits::kDiffFifoHiMask) << 8);
  if (st[1] & (l::bits::kFifoOvrIa | l::bits::kOverRunLatched)) {
    out.overflow = true;
    ++counters_.fifo_overflows;
  }
  if (level > l::fifo::kDepthWords) {
    // DIFF_FIFO beyond the depth: the status read is not to be trusted; start the FIFO again.
    ++counters_.fifo_bad_count;
    out.overflow = true;
    const hal::Status f = fifo_flush();
    return f != hal::Status::Ok ? f : hal::Status::Corrupt;
  }
  if (level == 0) {
    ++counters_.not_ready;
    return hal::Status::NotReady;
  }
  constexpr std::size_t kWordsPerSample = 3;
  out.pending = static_cast<std::uint32_t>((level + slot_.words) / kWordsPerSample);
  unsigned done = 0;
  std::uint8_t buf[kBurstWords * l::fifo::kWordBytes];
  while (done < level) {
    const std::size_t room = kWordsPerSample * (FifoBatch::kMax - out.n);
    if (room <= slot_.words) break;
    std::size_t words = room - slot_.words;
    if (words > kBurstWords) words = kBurstWords;
    if (words > level - done) words = level - done;
    if ((s = rd(l::r(l::Reg::FIFO_DATA_OUT_TAG), hal::Bytes(buf, words * l::fifo::kWordBytes))) != hal::Status::Ok) {
      if (out.n > 0) fifo_fresh_ = false;
      return s;
    }
    done += static_cast<unsigned>(words);
    for (std::size_t i = 0; i < words; ++i) fifo_word(buf + i * l::fifo::kWordBytes, out);
  }
  out.more = done < level;
  if (out.n == 0 && !out.more) {
    ++counters_.not_ready;  // only part of a slot so far
    return hal::Status::NotReady;
  }
  if (out.n > 0) fifo_fresh_ = false;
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
  scale_imu(out, gs, as);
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
