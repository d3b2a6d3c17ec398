// ICM-20948 and AK09916 drivers against their models (the magnetometer behind I2C bypass).
#include <gtest/gtest.h>

#include <cmath>

#include "drivers/ak09916.hpp"
#include "drivers/icm20948.hpp"
#include "sim/bus.hpp"
#include "sim/icm20948_model.hpp"
#include "sim/irq.hpp"

namespace {
namespace c = drivers::icm20948;
namespace k = drivers::ak09916;
using hal::Status;

class Icm20948Test : public ::testing::Test {
 protected:
  Icm20948Test() : icm(clock), ak(clock, icm), imu(bus, clock), mag(bus, clock) {
    bus.attach(c::kAddrAd0Low, icm);
    bus.attach(k::kAddr, ak);
  }
  sim::Fault fault(sim::FaultKind kind, int reg = -1, std::uint32_t count = 0) {
    sim::Fault f;
    f.kind = kind;
    f.reg = reg;
    f.count = count;
    f.from_us = clock.now_us();
    return f;
  }
  Status sample(const sim::Vec3d& g, const sim::Vec3d& a, drivers::ImuReading& r) {
    icm.set_motion(g, a);
    icm.external_sample();
    return imu.read(r);
  }
  Status msample(const sim::Vec3d& b, drivers::MagReading& r) {
    ak.set_field(b);
    ak.external_sample();
    return mag.read(r);
  }
  sim::VirtualClock clock;
  sim::VirtualBus bus;
  sim::Icm20948Model icm;
  sim::Ak09916Model ak;
  drivers::Icm20948 imu;
  drivers::Ak09916 mag;
};

TEST_F(Icm20948Test, IdentityAndBypass) {
  EXPECT_EQ(imu.probe(), Status::Ok);
  EXPECT_EQ(mag.probe(), Status::Nack);  // behind the ICM-20948 until bypass is on
  ASSERT_EQ(imu.init(), Status::Ok);
  EXPECT_EQ(mag.probe(), Status::Ok);
  icm.faults().add(fault(sim::FaultKind::WrongId));
  EXPECT_EQ(imu.probe(), Status::WrongId);
  ak.faults().add(fault(sim::FaultKind::WrongId));
  EXPECT_EQ(mag.probe(), Status::WrongId);
}

TEST_F(Icm20948Test, InitWritesConfiguration) {
  ASSERT_EQ(imu.init(), Status::Ok);
  EXPECT_EQ(icm.peek_banked(c::reg::PWR_MGMT_1), 0x01);  // awake, auto clock
  EXPECT_EQ(icm.peek_banked(c::reg::PWR_MGMT_2), 0x00);
  EXPECT_EQ(icm.peek_banked(c::reg::INT_PIN_CFG), 0x02);  // bypass, pulsed INT1
  EXPECT_EQ(icm.peek_banked(c::reg::INT_ENABLE_1), 0x01);
  EXPECT_EQ(icm.peek_banked(c::reg::GYRO_SMPLRT_DIV), 2);
  EXPECT_EQ(icm.peek_banked(c::reg::GYRO_CONFIG_1), 0x07);  // 2000 dps, FCHOICE
  EXPECT_EQ(icm.peek_banked(c::reg::ACCEL_SMPLRT_DIV_2), 2);
  EXPECT_EQ(icm.peek_banked(c::reg::ACCEL_CONFIG), 0x07);   // ±16 g, FCHOICE
  ASSERT_EQ(mag.init(), Status::Ok);
  EXPECT_EQ(ak.peek(k::r(k::Reg::CNTL2)), 0x08);  // continuous 100 Hz
  EXPECT_EQ(imu.check_config(), Status::Ok);
  EXPECT_EQ(mag.check_config(), Status::Ok);
}

TEST_F(Icm20948Test, DataReadyAtTheGyroRate) {
  ASSERT_EQ(imu.init(), Status::Ok);
  sim::SimDataReady drdy(clock, icm.data_ready_line());
  std::int64_t t0 = 0, t1 = 0;
  std::uint32_t missed = 0;
  ASSERT_EQ(drdy.wait(10000, t0, missed), Status::Ok);
  drivers::ImuReading r;
  EXPECT_EQ(imu.read(r), Status::Ok);
  EXPECT_EQ(imu.read(r), Status::NotReady);
  ASSERT_EQ(drdy.wait(10000, t1, missed), Status::Ok);
  EXPECT_NEAR(static_cast<double>(t1 - t0), 1e6 / (1100.0 / 3.0), 1.0);  // 1.1 kHz / (1 + 2)
}

TEST_F(Icm20948Test, SweepFullRangeWithinOneLsb) {
  ASSERT_EQ(imu.init(), Status::Ok);
  const double g_lsb = M_PI / 180.0 / 16.4, a_lsb = 9.80665 / 2048.0;
  for (int n = -50; n <= 50; ++n) {
    const double f = n / 50.0;
    const sim::Vec3d g{f * 32767 * g_lsb, -0.4 * f * 32767 * g_lsb, f * 32767 * g_lsb};
    const sim::Vec3d a{-f * 32767 * a_lsb, f * 32767 * a_lsb, 0.9 * f * 32767 * a_lsb};
    drivers::ImuReading r;
    ASSERT_EQ(sample(g, a, r), Status::Ok);
    EXPECT_NEAR(r.gyr_rad_s.x, g[0], g_lsb);
    EXPECT_NEAR(r.gyr_rad_s.y, g[1], g_lsb);
    EXPECT_NEAR(r.acc_m_s2.x, a[0], a_lsb);
    EXPECT_NEAR(r.acc_m_s2.z, a[2], a_lsb);
  }
  drivers::ImuReading r;
  ASSERT_EQ(sample({50.0, -50.0, 0}, {300.0, -300.0, 0}, r), Status::Ok);
  EXPECT_EQ(r.raw[0], 32767);
  EXPECT_EQ(r.raw[1], -32768);
  EXPECT_EQ(r.raw[3], 32767);
  EXPECT_EQ(r.raw[4], -32768);
}

TEST_F(Icm20948Test, MagnetometerSweepInPackageFrame) {
  ASSERT_EQ(imu.init(), Status::Ok);
  ASSERT_EQ(mag.init(), Status::Ok);
  ak.set_external_timing(true);
  for (int n = -40; n <= 40; ++n) {
    const double f = n / 40.0 * 4900.0;
    drivers::MagReading r;
    ASSERT_EQ(msample({f, 0.5 * f, -0.25 * f}, r), Status::Ok);
    ASSERT_TRUE(r.fresh);
    EXPECT_NEAR(r.field_uT.x, f, 0.15);
    EXPECT_NEAR(r.field_uT.y, 0.5 * f, 0.15);
    EXPECT_NEAR(r.field_uT.z, -0.25 * f, 0.15);
    EXPECT_EQ(r.raw[1] == 0 ? 0 : (r.raw[1] > 0 ? 1 : -1), f == 0 ? 0 : (f > 0 ? -1 : 1));  // die y reversed
  }
  drivers::MagReading r;
  ASSERT_EQ(msample({6000.0, 0, 0}, r), Status::Ok);
  EXPECT_TRUE(r.overflow);
  EXPECT_EQ(r.raw[0], k::kMaxCount);
  ASSERT_EQ(mag.read(r), Status::Ok);
  EXPECT_FALSE(r.fresh);
}

TEST_F(Icm20948Test, SelfTestsPassAndFail) {
  icm.set_motion({0.01, 0.02, -0.01}, {0, 0, 9.81});
  ASSERT_EQ(imu.init(), Status::Ok);
  EXPECT_EQ(imu.self_test(), Status::Ok);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(imu.last_ratios()[i], 1.0, 0.01) << i;
  EXPECT_EQ(imu.check_config(), Status::Ok);
  icm.set_self_test_scale(0.3);
  EXPECT_EQ(imu.self_test(), Status::SelfTestFailed);
  icm.set_self_test_scale(1.0);

  ASSERT_EQ(mag.init(), Status::Ok);
  EXPECT_EQ(mag.self_test(), Status::Ok);
  EXPECT_EQ(mag.last_self_test_raw()[2], -550);
  EXPECT_EQ(mag.check_config(), Status::Ok);
  ak.set_self_test_scale(0.0);
  EXPECT_EQ(mag.self_test(), Status::SelfTestFailed);
  ak.set_self_test_scale(3.0);  // HZ −1650 < −1000
  EXPECT_EQ(mag.self_test(), Status::SelfTestFailed);
}

TEST_F(Icm20948Test, FaultsAndRecovery) {
  ASSERT_EQ(imu.init(), Status::Ok);
  ASSERT_EQ(mag.init(), Status::Ok);
  ak.set_external_timing(true);
  drivers::ImuReading r;
  drivers::MagReading mr;
  icm.faults().add(fault(sim::FaultKind::Timeout, c::reg::GYRO_XOUT_H.addr, 1));
  EXPECT_EQ(sample({0, 0, 0}, {0, 0, 9.8}, r), Status::Timeout);
  ak.faults().add(fault(sim::FaultKind::BusError, k::r(k::Reg::HXL), 1));
  EXPECT_EQ(msample({10, 20, 30}, mr), Status::BusError);
  EXPECT_EQ(mag.read(mr), Status::Ok);
  EXPECT_TRUE(mr.fresh);
  EXPECT_EQ(imu.counters().bus_errors, 1u);
  EXPECT_EQ(mag.counters().bus_errors, 1u);
  // The ICM-20948 resets itself: asleep, bypass off, so the magnetometer vanishes too.
  icm.faults().add(fault(sim::FaultKind::Reset));
  EXPECT_EQ(sample({0, 0, 0}, {0, 0, 9.8}, r), Status::NotReady);
  EXPECT_EQ(mag.read(mr), Status::Nack);
  EXPECT_EQ(imu.check_config(), Status::ConfigMismatch);
  ASSERT_EQ(imu.init(), Status::Ok);
  EXPECT_EQ(mag.check_config(), Status::Ok);  // the AK09916 itself kept its mode
  EXPECT_EQ(sample({0.5, 0, 0}, {0, 0, 9.8}, r), Status::Ok);
  EXPECT_NEAR(r.gyr_rad_s.x, 0.5, 0.0011);
  ak.faults().add(fault(sim::FaultKind::Reset));
  EXPECT_EQ(msample({1, 1, 1}, mr), Status::Ok);
  EXPECT_FALSE(mr.fresh);
  EXPECT_EQ(mag.check_config(), Status::ConfigMismatch);
  ASSERT_EQ(mag.init(), Status::Ok);
}

}  // namespace
