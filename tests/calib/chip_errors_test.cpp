// The simulated chips' configurable errors (node-sim --chip-error): parsing, and that the
// calibration model with the matching parameters undoes them exactly (mounting first).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include <Eigen/Dense>

#include "app/calibration.hpp"
#include "calib/mounting.hpp"
#include "sim/chip_errors.hpp"

TEST(ChipErrors, ParseAndRefuse) {
  sim::ChipErrors e;
  std::string err;
  EXPECT_TRUE(sim::parse_chip_error("hard_iron=25,-40,15", e, err)) << err;
  EXPECT_DOUBLE_EQ(e.mag_hard_iron_uT[1], -40.0);
  EXPECT_TRUE(sim::parse_chip_error("soft_iron=1.08,0.05,-0.03,0.92,0.04,1.02", e, err)) << err;
  EXPECT_DOUBLE_EQ(e.mag_soft_iron[1][0], 0.05);  // symmetric from 6 values
  EXPECT_DOUBLE_EQ(e.mag_soft_iron[2][1], 0.04);
  EXPECT_TRUE(sim::parse_chip_error("gyro_offset_dps=8,-5,3", e, err));
  EXPECT_NEAR(e.gyro_offset_rad_s[0], 8.0 * 3.14159265358979 / 180.0, 1e-12);
  EXPECT_TRUE(sim::parse_chip_error("mag_mount=-y,+x,+z", e, err));
  EXPECT_TRUE(sim::parse_chip_error("imu_mount=rpy:0,0,90", e, err));
  EXPECT_NEAR(e.imu_mount[1][0], 1.0, 1e-12);
  for (const char* bad : {"hard_iron=1,2", "soft_iron=1,2,3", "acc_scale=1,0,1", "mag_mount=x,x,z",
                          "imu_mount=rpy:1,2", "bogus=1,2,3", "hard_iron", "acc_offset=a,b,c"}) {
    sim::ChipErrors x;
    std::string m;
    EXPECT_FALSE(sim::parse_chip_error(bad, x, m)) << bad;
    EXPECT_FALSE(m.empty()) << bad;
  }
}

TEST(ChipErrors, TheMatchingCalibrationUndoesThem) {
  sim::ChipErrors e;
  std::string err;
  for (const char* t : {"hard_iron=25,-40,15", "soft_iron=1.08,0.05,-0.03,0.92,0.04,1.02", "gyro_offset_dps=8,-5,3",
                        "acc_offset=0.3,-0.3,0.3", "acc_scale=1.02,0.98,1.02", "mag_mount=-y,+x,+z",
                        "imu_mount=+z,+x,+y"})
    ASSERT_TRUE(sim::parse_chip_error(t, e, err)) << t << ": " << err;
  // The calibration of the model in chip errors' header comment.
  app::Calibration c;
  calib::Mounting mm, mi;
  ASSERT_TRUE(calib::Mounting::from_axis_map("-y,+x,+z", &mm));
  ASSERT_TRUE(calib::Mounting::from_axis_map("+z,+x,+y", &mi));
  for (int i = 0; i < 9; ++i) {
    c.mag_mount[i] = mm.r[i];
    c.imu_mount[i] = mi.r[i];
  }
  // h = R b, S = (R A Rᵀ)⁻¹ (det ≠ 1 here: the test keeps the field's scale); b_g, o in board axes: R·(chip value)
  Eigen::Matrix3d R, A, Ri;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      R(i, j) = e.mag_mount[i][j];
      A(i, j) = e.mag_soft_iron[i][j];
      Ri(i, j) = e.imu_mount[i][j];
    }
  const Eigen::Vector3d h = R * Eigen::Vector3d(25, -40, 15);
  const Eigen::Matrix3d S = (R * A * R.transpose()).inverse();
  const Eigen::Vector3d bg = Ri * Eigen::Vector3d(e.gyro_offset_rad_s[0], e.gyro_offset_rad_s[1], e.gyro_offset_rad_s[2]);
  const Eigen::Vector3d o = Ri * Eigen::Vector3d(0.3, -0.3, 0.3);
  const Eigen::Vector3d k = (Ri * Eigen::Vector3d(1.02, 0.98, 1.02)).cwiseInverse();  // axis maps permute the scales
  for (int i = 0; i < 3; ++i) {
    c.mag_hard_iron_uT[i] = static_cast<float>(h[i]);
    c.gyro_bias_rad_s[i] = static_cast<float>(bg[i]);
    c.acc_offset_m_s2[i] = static_cast<float>(o[i]);
    c.acc_scale[i] = static_cast<float>(k[i]);
    for (int j = 0; j < 3; ++j) c.mag_soft_iron[3 * i + j] = static_cast<float>(S(i, j));
  }
  const sim::Vec3d m{20.0, -3.0, -44.0}, w{0.3, -0.2, 0.1}, a{1.0, 2.0, 9.5};
  const sim::Vec3d mc = e.mag(m), wc = e.gyro(w), ac = e.acc(a);
  auto f = [](const sim::Vec3d& v) { return drivers::Vec3f{static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])}; };
  const drivers::Vec3f mb = c.mag(f(mc)), wb = c.gyro(f(wc)), ab = c.acc(f(ac));
  EXPECT_NEAR(mb.x, m[0], 1e-3);
  EXPECT_NEAR(mb.y, m[1], 1e-3);
  EXPECT_NEAR(mb.z, m[2], 1e-3);
  EXPECT_NEAR(wb.x, w[0], 1e-6);
  EXPECT_NEAR(wb.z, w[2], 1e-6);
  EXPECT_NEAR(ab.x, a[0], 1e-5);
  EXPECT_NEAR(ab.y, a[1], 1e-5);
  EXPECT_NEAR(ab.z, a[2], 1e-5);
}
