// The node end to end on the Black Pill board HAL (SysTick clock, I2C1, EXTI0 data-ready,
// USART1, flash storage), all over the STM32F411 register models, with the LSM6DSOX and
// LIS3MDL chip models behind I2C1; its frames compared with the same node on the simulation
// HAL (node-sim's: virtual clock, VirtualBus, SimDataReady) for the same motion. Not a real
// board: see hal/cortexm/README.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstdint>
#include <vector>

#include "app/node.hpp"
#include "board.hpp"
#include "drivers/lis3mdl.hpp"
#include "drivers/lsm6dsox.hpp"
#include "proto/command.hpp"
#include "proto/decoder.hpp"
#include "sim/bus.hpp"
#include "sim/clock.hpp"
#include "sim/f411_machine.hpp"
#include "sim/host_io.hpp"
#include "sim/irq.hpp"
#include "sim/lis3mdl_model.hpp"
#include "sim/lsm6dsox_model.hpp"

namespace {

constexpr std::int64_t kMoveUs = 1000000;  ///< compared from here: both nodes are up
constexpr std::int64_t kEndUs = 1600000;

/// A motion that is a function of time alone (so both runs see the same values at the same
/// instants), updated every 500 µs: a body turning at varying rates, with the accelerometer
/// and the field it sees rotated to match (gravity, a field with dip; NWU). Readings that
/// never repeat: a constant one would look like stuck data and make the node re-initialise.
class Motion final : public sim::Timed {
 public:
  Motion(sim::VirtualClock& c, sim::Lsm6dsoxModel& imu, sim::Lis3mdlModel& mag) : clock_(c), imu_(imu), mag_(mag) {
    run_event(0);
    clock_.add(*this);
  }
  ~Motion() override { clock_.remove(*this); }
  [[nodiscard]] std::int64_t next_event_us() const override { return next_; }
  void run_event(std::int64_t t_us) override {
    constexpr double kDt = 500e-6, w = 2.0 * M_PI;
    const double t = static_cast<double>(t_us) * 1e-6;
    const sim::Vec3d om = {0.6 * std::sin(w * 0.7 * t), -0.9 * std::sin(w * 0.5 * t + 1.0), 1.2 * std::cos(w * 0.3 * t)};
    // Earth vectors in the body frame: v_b = R(q)^T v_e.
    const auto to_body = [&](const sim::Vec3d& v) {
      const double qw = q_[0], qx = q_[1], qy = q_[2], qz = q_[3];
      const double r[3][3] = {{1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)},
                              {2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)},
                              {2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)}};
      return sim::Vec3d{r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2], r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
                        r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2]};
    };
    imu_.set_motion(om, to_body({0.0, 0.0, 9.80665}));
    mag_.set_field(to_body({20.0, 0.0, -42.0}));
    // q ← q ⊗ exp(ω dt / 2): the rate held over the step.
    const double n = std::sqrt(om[0] * om[0] + om[1] * om[1] + om[2] * om[2]);
    const double h = 0.5 * n * kDt, c = std::cos(h), sn = n > 0 ? std::sin(h) / n : 0.0;
    const double d[4] = {c, om[0] * sn, om[1] * sn, om[2] * sn};
    const double p[4] = {q_[0], q_[1], q_[2], q_[3]};
    q_[0] = p[0] * d[0] - p[1] * d[1] - p[2] * d[2] - p[3] * d[3];
    q_[1] = p[0] * d[1] + p[1] * d[0] + p[2] * d[3] - p[3] * d[2];
    q_[2] = p[0] * d[2] - p[1] * d[3] + p[2] * d[0] + p[3] * d[1];
    q_[3] = p[0] * d[3] + p[1] * d[2] - p[2] * d[1] + p[3] * d[0];
    next_ = t_us + 500;
  }

 private:
  sim::VirtualClock& clock_;
  sim::Lsm6dsoxModel& imu_;
  sim::Lis3mdlModel& mag_;
  double q_[4] = {1, 0, 0, 0};
  std::int64_t next_ = 0;
};

struct Frames final : hal::ByteSink {
  proto::Decoder dec;
  std::vector<proto::Frame> frames;
  std::vector<proto::Reply> replies;
  hal::Status write(hal::ConstBytes data) override {
    for (const std::uint8_t b : data) {
      proto::Reply r;
      if (dec.push(b)) frames.push_back(dec.frame());
      else if (dec.take_reply(r)) replies.push_back(r);
    }
    return hal::Status::Ok;
  }
};

/// The chip pair on a bus, moving.
struct Chips {
  sim::VirtualClock clock;
  sim::VirtualBus bus;
  sim::Lsm6dsoxModel imu{clock};
  sim::Lis3mdlModel mag{clock};
  Motion motion{clock, imu, mag};
  Chips() {
    bus.attach(drivers::lsm6dsox::kAddrSa0Low, imu);
    bus.attach(drivers::lis3mdl::kAddrSa1Low, mag);
  }
};

/// The node on node-sim's HAL, started `delay_us` after power-up.
std::vector<proto::Frame> run_sim(std::int64_t delay_us) {
  Chips c;
  sim::VirtualClock& clock = c.clock;
  drivers::Lsm6dsox imu_drv(c.bus, clock, drivers::lsm6dsox::kAddrSa0Low);
  drivers::Lis3mdl mag_drv(c.bus, clock, drivers::lis3mdl::kAddrSa1Low);
  sim::SimDataReady drdy(clock, c.imu.data_ready_line());
  sim::MemStorage storage;
  Frames out;
  app::Node node(imu_drv, mag_drv, drdy, clock, out, &storage, app::NodeConfig{});
  clock.advance_to(delay_us);
  EXPECT_EQ(node.start(), hal::Status::Ok);
  while (clock.now_us() < kEndUs) {
    if (node.step() != hal::Status::Ok) ADD_FAILURE() << "sim step failed";
  }
  return out.frames;
}

TEST(NodeOnBoardHal, RunsEndToEndAndMatchesTheSimulationHal) {
  Chips c;
  sim::VirtualClock& clock = c.clock;
  std::vector<proto::Frame> board_frames;
  std::int64_t offset_us = 0;
  {
    sim::f411::Machine m(clock, c.bus);
    m.connect_pb0(&c.imu.data_ready_line());
    // What main_blackpill.cpp does, minus the endless loop.
    ASSERT_EQ(f411::board_init(), hal::Status::Ok);
    f411::SysTickClock systick;
    systick.start();
    // The board's µs count (frames' stamps) starts at start(); its millisecond counter is the
    // board code's static, so other tests in this process move it: the offset to the model.
    offset_us = systick.now_us() - clock.now_us();
    f411::Usart1Sink uart(systick, 460800);
    uart.init();
    f411::I2c1 i2c(systick);
    i2c.init();
    f411::ExtiDataReady drdy(systick);
    drdy.init();
    f411::FlashStorage storage(systick);
    drivers::Lsm6dsox imu_drv(i2c, systick, drivers::lsm6dsox::kAddrSa0Low);
    drivers::Lis3mdl mag_drv(i2c, systick, drivers::lis3mdl::kAddrSa1Low);
    app::Node node(imu_drv, mag_drv, drdy, systick, uart, &storage, app::NodeConfig{});
    ASSERT_EQ(f411::Iwdg::start(), hal::Status::Ok);
    ASSERT_EQ(node.start(), hal::Status::Ok);
    EXPECT_TRUE(node.mag_up());
    node.set_downlink(&f411::usart1_rx());  // as main_blackpill.cpp: commands on USART1 RX
    Frames out;
    std::size_t fed = 0;
    bool sent = false;
    for (int i = 0; i < 100000 && clock.now_us() < kEndUs; ++i) {
      if (!sent && clock.now_us() > kMoveUs + 200000) {
        // A command frame arriving on PA10 at 460800 baud, taken by the RXNE interrupt.
        std::uint8_t wire[proto::kMaxCommandWire];
        const std::size_t n = proto::encode_command(7, "info", 4, hal::Bytes(wire, sizeof wire));
        ASSERT_GT(n, 0u);
        m.usart_receive(std::vector<std::uint8_t>(wire, wire + n));
        sent = true;
      }
      const hal::Status s = node.step();
      ASSERT_EQ(s, hal::Status::Ok) << "step " << i;
      f411::Iwdg::kick();
      (void)out.write(hal::ConstBytes(m.usart_tx().data() + fed, m.usart_tx().size() - fed));
      fed = m.usart_tx().size();
    }
    ASSERT_GT(out.frames.size(), 300u);
    ASSERT_EQ(out.replies.size(), 1u);  // the command came through the ring, the reply out on TX
    EXPECT_EQ(out.replies[0].req_id, 7u);
    EXPECT_EQ(out.replies[0].reason, proto::Reason::Ok);
    EXPECT_EQ(node.command_counters().acks, 1u);
    EXPECT_EQ(out.dec.counters().crc_errors, 0u);
    EXPECT_EQ(out.dec.counters().malformed, 0u);
    EXPECT_EQ(out.dec.counters().lost, 0u);
    EXPECT_EQ(m.iwdg_resets(), 0u);
    EXPECT_EQ(i2c.recoveries(), 0u);
    EXPECT_EQ(node.counters().drdy_timeouts, 0u);
    EXPECT_EQ(node.counters().imu_read_errors, 0u);
    EXPECT_EQ(node.counters().mag_read_errors, 0u);
    EXPECT_EQ(node.counters().sink_errors, 0u);
    EXPECT_TRUE(m.violations().empty()) << sim::f411::join(m.violations());
    board_frames = out.frames;
  }
  // The simulation run again, started so much later that its first frame is the board's
  // first sample: the filters start from the same sample and see the same IMU samples (the
  // IMU model converts in the phase of the ODR write; the board's bus makes that later).
  std::vector<proto::Frame> sim_frames = run_sim(0);
  ASSERT_FALSE(sim_frames.empty());
  const std::int64_t phase_us = static_cast<std::int64_t>(board_frames.front().t_us) - offset_us -
                                static_cast<std::int64_t>(sim_frames.front().t_us);
  ASSERT_GE(phase_us, 0);
  sim_frames = run_sim(phase_us);

  // From kMoveUs on, both nodes have the same samples: match frames by time stamp (the board
  // stamps the edge in its EXTI handler, within a microsecond of the model's edge).
  std::size_t j = 0;
  int compared = 0;
  double max_deg = 0;
  for (const proto::Frame& b : board_frames) {
    const std::int64_t t = static_cast<std::int64_t>(b.t_us) - offset_us;  // on the model's clock
    if (t < kMoveUs) continue;
    while (j < sim_frames.size() && sim_frames[j].t_us + 2 < t) ++j;
    ASSERT_LT(j, sim_frames.size());
    const proto::Frame& s = sim_frames[j];
    ASSERT_LE(std::llabs(t - static_cast<std::int64_t>(s.t_us)), 2) << t;
    // The angle of b⁻¹ ⊗ s, each normalised (Q14 quaternions are not exactly unit).
    double qb[4], qs[4], nb = 0, ns = 0;
    for (int k = 0; k < 4; ++k) {
      qb[k] = b.q[k];
      qs[k] = s.q[k];
      nb += qb[k] * qb[k];
      ns += qs[k] * qs[k];
    }
    for (int k = 0; k < 4; ++k) {
      qb[k] /= std::sqrt(nb);
      qs[k] /= std::sqrt(ns);
    }
    const double rw = qb[0] * qs[0] + qb[1] * qs[1] + qb[2] * qs[2] + qb[3] * qs[3];
    const double rx = qb[0] * qs[1] - qb[1] * qs[0] - qb[2] * qs[3] + qb[3] * qs[2];
    const double ry = qb[0] * qs[2] + qb[1] * qs[3] - qb[2] * qs[0] - qb[3] * qs[1];
    const double rz = qb[0] * qs[3] - qb[1] * qs[2] + qb[2] * qs[1] - qb[3] * qs[0];
    const double d = 2.0 * std::atan2(std::sqrt(rx * rx + ry * ry + rz * rz), std::fabs(rw)) * 180.0 / M_PI;
    max_deg = std::max(max_deg, d);
    ++compared;
  }
  EXPECT_GT(compared, 200);
  RecordProperty("max_angle_difference_mdeg", static_cast<int>(max_deg * 1000.0));
  std::printf("board HAL vs sim HAL (started %lld us later): %d frames, max angle difference %.4f deg\n",
              static_cast<long long>(phase_us), compared, max_deg);
  // Not bit-identical: the same IMU samples, but the LIS3MDL converts in the phase of its own
  // ODR write and the board reads it later after the edge, over the 400 kHz bus, so some
  // magnetometer readings are another conversion, with its own noise. (The difference does
  // not shrink with a third of the rotation rate: it is that noise, not the turn.)
  EXPECT_LT(max_deg, 0.75);
}

}  // namespace
