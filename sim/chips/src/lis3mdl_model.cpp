// LIS3MDL model: see lis3mdl_model.hpp.
#include "sim/lis3mdl_model.hpp"

#include <cmath>

namespace sim {
namespace m = drivers::lis3mdl;

Lis3mdlModel::Lis3mdlModel(VirtualClock& clock) : RegisterModel(clock) {
  power_on_reset();
  clock_.add(*this);
}

Lis3mdlModel::~Lis3mdlModel() { clock_.remove(*this); }

void Lis3mdlModel::power_on_reset() {
  regs_.fill(0);
  regs_[m::r(m::Reg::WHO_AM_I)] = m::kWhoAmIValue;
  regs_[m::r(m::Reg::CTRL_REG1)] = m::bits::kCtrl1Default;
  regs_[m::r(m::Reg::CTRL_REG3)] = m::bits::kCtrl3Default;
  next_tick_ = kNever;
}

double Lis3mdlModel::lsb_uT() const {
  const auto fs = static_cast<m::Fs>((regs_[m::r(m::Reg::CTRL_REG2)] >> m::bits::kFsShift) & 0x3u);
  return 100.0 / static_cast<double>(m::lsb_per_gauss(fs));
}

double Lis3mdlModel::period_us() const {
  const std::uint8_t md = regs_[m::r(m::Reg::CTRL_REG3)] & 0x03u;
  if (md == m::bits::kMdPowerDown || md == 0x02u) return 0.0;
  const std::uint8_t c1 = regs_[m::r(m::Reg::CTRL_REG1)];
  const double hz = (c1 & m::bits::kFastOdr)
                        ? static_cast<double>(m::fast_odr_hz(static_cast<m::Mode>((c1 >> m::bits::kOmShift) & 0x3u)))
                        : static_cast<double>(m::do_hz(static_cast<std::uint8_t>((c1 >> m::bits::kDoShift) & 0x7u)));
  return 1e6 / hz;
}

void Lis3mdlModel::reschedule() {
  const double p = period_us();
  next_tick_ = p > 0.0 ? clock_.now_us() + static_cast<std::int64_t>(std::llround(p)) : kNever;
}

std::int64_t Lis3mdlModel::next_event_us() const { return external_ ? kNever : next_tick_; }

void Lis3mdlModel::run_event(std::int64_t t_us) {
  (void)t_us;
  convert();
  if (fault_active(FaultKind::Overrun)) convert();
  const double p = period_us();
  next_tick_ = p > 0.0 ? next_tick_ + static_cast<std::int64_t>(std::llround(p)) : kNever;
}

void Lis3mdlModel::external_sample() {
  convert();
  if (fault_active(FaultKind::Overrun)) convert();  // the first set overwritten unread: ZYXOR
}

void Lis3mdlModel::convert() {
  apply_time_faults();
  std::uint8_t& md = regs_[m::r(m::Reg::CTRL_REG3)];
  if ((md & 0x03u) >= 0x02u) return;  // power-down
  ++conversions_;
  std::uint8_t& status = regs_[m::r(m::Reg::STATUS_REG)];
  if (!fault_active(FaultKind::Stuck)) {
    const bool st = regs_[m::r(m::Reg::CTRL_REG1)] & m::bits::kSelfTest;
    const double lsb = lsb_uT();
    for (int i = 0; i < 3; ++i) {
      const double v = field_[static_cast<std::size_t>(i)] + (st ? kStGauss[i] * 100.0 * st_scale_ : 0.0) +
                       dither_.next(noise_lsb_) * lsb;
      put_le16(&regs_[m::r(m::Reg::OUT_X_L) + 2 * i], quantise(v, lsb));
    }
  }
  if (status & m::bits::kZyxda) status |= 0xF0u;  // previous set not read: overrun
  status |= 0x0Fu;
  if ((md & 0x03u) == m::bits::kMdSingle) md = static_cast<std::uint8_t>((md & ~0x03u) | m::bits::kMdPowerDown);
  if (!fault_active(FaultKind::NoDrdy)) drdy_.rising_edge(clock_.now_us());
}

void Lis3mdlModel::write_register(std::uint16_t reg, std::uint8_t v) {
  const auto r8 = static_cast<std::uint8_t>(reg);
  if (r8 == m::r(m::Reg::WHO_AM_I) || (r8 >= m::r(m::Reg::STATUS_REG) && r8 <= m::r(m::Reg::TEMP_OUT_H))) return;
  if (r8 == m::r(m::Reg::CTRL_REG2) && (v & m::bits::kSoftRst)) {
    power_on_reset();
    return;
  }
  regs_[r8] = v;
  if (r8 == m::r(m::Reg::CTRL_REG1) || r8 == m::r(m::Reg::CTRL_REG3)) reschedule();
}

void Lis3mdlModel::after_read(std::uint16_t first, std::size_t n, std::uint8_t sub) {
  const std::size_t last = (sub & m::kAutoIncrement) ? first + n - 1 : first;
  if (first <= m::r(m::Reg::OUT_Z_H) && last >= m::r(m::Reg::OUT_X_L)) regs_[m::r(m::Reg::STATUS_REG)] = 0;
}

}  // namespace sim
