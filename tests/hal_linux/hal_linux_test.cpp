// Linux HAL: the exact i2c_msg / SMBus requests, the libgpiod event handling and the serial
// sink's writes, checked through a fake of hal::lnx::Sys.
#include <gtest/gtest.h>

#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <fcntl.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <deque>
#include <string>
#include <vector>

#include "hal/linux/backends.hpp"
#include "hal/linux/sys.hpp"

namespace {
using hal::Status;

struct Msg {
  std::uint16_t addr, flags;
  std::vector<std::uint8_t> data;  // written bytes (write) or length placeholder (read)
};
struct SmbusReq {
  std::uint8_t rw, command;
  std::uint32_t size;
  std::vector<std::uint8_t> block;
  std::uint8_t byte;
};

class FakeSys final : public hal::lnx::Sys {
 public:
  // I2C
  unsigned long funcs = I2C_FUNC_I2C;
  std::vector<std::vector<Msg>> rdwr;  // one entry per I2C_RDWR ioctl
  std::vector<SmbusReq> smbus;
  std::vector<unsigned long> slave_sets;
  std::vector<std::uint8_t> read_data;  // returned by the next reads
  int fail_errno = 0;                   // next I2C ioctl fails with this
  // GPIO
  std::deque<gpiod_line_event> events;
  std::vector<long> wait_timeouts_ns;
  bool chip_ok = true;
  int released = 0, closed_chips = 0;
  // Serial
  std::string written;
  bool tty = true;
  mode_t mode = S_IFCHR;  // what fstat reports for the opened path
  termios attrs{};
  int eagain_writes = 0, poll_result = 1;
  int err = 0;

  int open(const char* path, int) override {
    if (std::string(path) == "/dev/missing") {
      err = ENOENT;
      return -1;
    }
    return 7;
  }
  int close(int) override { return 0; }
  int ioctl(int, unsigned long req, void* arg) override {
    if (req == I2C_FUNCS) {
      *static_cast<unsigned long*>(arg) = funcs;
      return 0;
    }
    if (req == I2C_SLAVE) {
      slave_sets.push_back(reinterpret_cast<unsigned long>(arg));
      return 0;
    }
    if (fail_errno != 0) {
      err = fail_errno;
      fail_errno = 0;
      return -1;
    }
    if (req == I2C_RDWR) {
      auto* d = static_cast<i2c_rdwr_ioctl_data*>(arg);
      std::vector<Msg> call;
      std::size_t k = 0;
      for (std::uint32_t i = 0; i < d->nmsgs; ++i) {
        const i2c_msg& m = d->msgs[i];
        Msg out{m.addr, m.flags, {}};
        if (m.flags & I2C_M_RD) {
          for (std::uint16_t j = 0; j < m.len; ++j) m.buf[j] = k < read_data.size() ? read_data[k++] : 0;
          out.data.resize(m.len);
        } else {
          out.data.assign(m.buf, m.buf + m.len);
        }
        call.push_back(out);
      }
      rdwr.push_back(call);
      return 0;
    }
    if (req == I2C_SMBUS) {
      auto* d = static_cast<i2c_smbus_ioctl_data*>(arg);
      SmbusReq r{d->read_write, d->command, d->size, {}, d->data->byte};
      if (d->size == I2C_SMBUS_I2C_BLOCK_DATA) r.block.assign(d->data->block, d->data->block + d->data->block[0] + 1);
      smbus.push_back(r);
      if (d->read_write == I2C_SMBUS_READ) {
        if (d->size == I2C_SMBUS_BYTE_DATA) d->data->byte = read_data.empty() ? 0 : read_data[0];
        if (d->size == I2C_SMBUS_I2C_BLOCK_DATA)
          for (std::size_t i = 0; i < d->data->block[0]; ++i) d->data->block[i + 1] = i < read_data.size() ? read_data[i] : 0;
      }
      return 0;
    }
    err = ENOTTY;
    return -1;
  }
  ssize_t read(int, void*, size_t) override { return 0; }
  ssize_t write(int, const void* buf, size_t n) override {
    if (eagain_writes > 0) {
      --eagain_writes;
      err = EAGAIN;
      return -1;
    }
    const size_t take = n > 5 ? 5 : n;  // short writes, as a busy tty does
    written.append(static_cast<const char*>(buf), take);
    return static_cast<ssize_t>(take);
  }
  int poll(struct pollfd*, nfds_t, int) override { return poll_result; }
  int tcgetattr(int, struct termios* t) override {
    if (!tty) {
      err = ENOTTY;
      return -1;
    }
    *t = attrs;
    return 0;
  }
  int tcsetattr(int, int, const struct termios* t) override {
    attrs = *t;
    return 0;
  }
  int fstat(int, struct stat* st) override {
    *st = {};
    st->st_mode = mode;
    return 0;
  }
  int last_errno() const override { return err; }

  gpiod_chip* chip_open_by_name(const char*) override {
    return chip_ok ? reinterpret_cast<gpiod_chip*>(&chip_token) : nullptr;
  }
  void chip_close(gpiod_chip*) override { ++closed_chips; }
  gpiod_line* chip_get_line(gpiod_chip*, unsigned int offset) override {
    line_offset = offset;
    return reinterpret_cast<gpiod_line*>(&line_token);
  }
  int line_request_rising_edge_events(gpiod_line*, const char* consumer) override {
    requested_consumer = consumer;
    return 0;
  }
  int line_event_wait(gpiod_line*, const struct timespec* t) override {
    wait_timeouts_ns.push_back(t->tv_sec * 1000000000L + t->tv_nsec);
    return events.empty() ? 0 : 1;
  }
  int line_event_read(gpiod_line*, gpiod_line_event* e) override {
    *e = events.front();
    events.pop_front();
    return 0;
  }
  void line_release(gpiod_line*) override { ++released; }

  int chip_token = 0, line_token = 0;
  unsigned line_offset = 0;
  std::string requested_consumer;
};

class FixedClock final : public hal::Clock {
 public:
  std::int64_t t = 5000000;
  std::int64_t now_us() override { return t; }
  void sleep_us(std::uint32_t us) override { t += us; }
};

TEST(LinuxI2c, RdwrWriteThenRepeatedStartRead) {
  FakeSys sys;
  hal::lnx::LinuxI2c bus(sys);
  ASSERT_EQ(bus.open("/dev/i2c-1"), Status::Ok);
  EXPECT_EQ(bus.mode(), hal::lnx::LinuxI2c::Mode::Rdwr);
  sys.read_data = {0x11, 0x22, 0x33};
  std::uint8_t rx[3] = {};
  ASSERT_EQ(bus.read_regs(0x6A, 0x28, hal::Bytes(rx, 3)), Status::Ok);
  ASSERT_EQ(sys.rdwr.size(), 1u);
  const auto& m = sys.rdwr[0];
  ASSERT_EQ(m.size(), 2u);  // one ioctl, two messages: one STOP only
  EXPECT_EQ(m[0].addr, 0x6A);
  EXPECT_EQ(m[0].flags, 0);
  EXPECT_EQ(m[0].data, std::vector<std::uint8_t>({0x28}));
  EXPECT_EQ(m[1].addr, 0x6A);
  EXPECT_EQ(m[1].flags, I2C_M_RD);
  EXPECT_EQ(m[1].data.size(), 3u);
  EXPECT_EQ(rx[2], 0x33);
  ASSERT_EQ(bus.write_reg(0x1C, 0x20, 0x5E), Status::Ok);
  ASSERT_EQ(sys.rdwr[1].size(), 1u);  // write only
  EXPECT_EQ(sys.rdwr[1][0].data, std::vector<std::uint8_t>({0x20, 0x5E}));
  EXPECT_TRUE(sys.slave_sets.empty());
}

TEST(LinuxI2c, ErrnoBecomesStatus) {
  FakeSys sys;
  hal::lnx::LinuxI2c bus(sys);
  ASSERT_EQ(bus.open("/dev/i2c-1"), Status::Ok);
  std::uint8_t v = 0;
  const struct { int e; Status s; } cases[] = {{ENXIO, Status::Nack}, {EREMOTEIO, Status::Nack},
                                               {ETIMEDOUT, Status::Timeout}, {EAGAIN, Status::BusError},
                                               {EIO, Status::IoError}, {EOPNOTSUPP, Status::Unsupported}};
  for (const auto& c : cases) {
    sys.fail_errno = c.e;
    EXPECT_EQ(bus.read_reg(0x6A, 0x0F, v), c.s) << c.e;
  }
  EXPECT_EQ(bus.read_reg(0x80, 0x0F, v), Status::InvalidArg);
  hal::lnx::LinuxI2c missing(sys);
  EXPECT_EQ(missing.open("/dev/missing"), Status::NotFound);
  EXPECT_EQ(missing.read_reg(0x6A, 0x0F, v), Status::IoError);  // never opened
}

TEST(LinuxI2c, SmbusFallbackWhenAdapterLacksPlainI2c) {
  FakeSys sys;
  sys.funcs = I2C_FUNC_SMBUS_READ_BYTE_DATA | I2C_FUNC_SMBUS_WRITE_BYTE_DATA |
              I2C_FUNC_SMBUS_READ_I2C_BLOCK | I2C_FUNC_SMBUS_WRITE_I2C_BLOCK;
  hal::lnx::LinuxI2c bus(sys);
  ASSERT_EQ(bus.open("/dev/i2c-1"), Status::Ok);
  EXPECT_EQ(bus.mode(), hal::lnx::LinuxI2c::Mode::Smbus);
  sys.read_data = {0x6C};
  std::uint8_t id = 0;
  ASSERT_EQ(bus.read_reg(0x6A, 0x0F, id), Status::Ok);
  EXPECT_EQ(id, 0x6C);
  ASSERT_EQ(sys.smbus.size(), 1u);
  EXPECT_EQ(sys.smbus[0].rw, I2C_SMBUS_READ);
  EXPECT_EQ(sys.smbus[0].command, 0x0F);
  EXPECT_EQ(sys.smbus[0].size, static_cast<std::uint32_t>(I2C_SMBUS_BYTE_DATA));
  ASSERT_EQ(sys.slave_sets.size(), 1u);
  EXPECT_EQ(sys.slave_sets[0], 0x6Au);
  // Burst read: an I2C block read of exactly the requested length.
  sys.read_data = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
  std::uint8_t burst[16] = {};
  ASSERT_EQ(bus.read_regs(0x6A, 0x1E, hal::Bytes(burst, 16)), Status::Ok);
  EXPECT_EQ(sys.smbus[1].size, static_cast<std::uint32_t>(I2C_SMBUS_I2C_BLOCK_DATA));
  EXPECT_EQ(sys.smbus[1].block[0], 16);
  EXPECT_EQ(burst[15], 16);
  EXPECT_EQ(sys.slave_sets.size(), 1u);  // same device: no new I2C_SLAVE
  // Register write: byte data; another device: I2C_SLAVE again.
  ASSERT_EQ(bus.write_reg(0x1C, 0x22, 0x00), Status::Ok);
  EXPECT_EQ(sys.smbus[2].rw, I2C_SMBUS_WRITE);
  EXPECT_EQ(sys.smbus[2].size, static_cast<std::uint32_t>(I2C_SMBUS_BYTE_DATA));
  EXPECT_EQ(sys.smbus[2].command, 0x22);
  EXPECT_EQ(sys.smbus[2].byte, 0x00);
  ASSERT_EQ(sys.slave_sets.size(), 2u);
  EXPECT_EQ(sys.slave_sets[1], 0x1Cu);
  // Multi-byte write: I2C block write.
  const std::uint8_t tx[4] = {0x10, 0xAA, 0xBB, 0xCC};
  ASSERT_EQ(bus.transfer(0x1C, hal::ConstBytes(tx, 4), hal::Bytes()), Status::Ok);
  EXPECT_EQ(sys.smbus[3].block, std::vector<std::uint8_t>({3, 0xAA, 0xBB, 0xCC}));
  // What SMBus cannot express is refused, not mangled.
  std::uint8_t big[33];
  EXPECT_EQ(bus.read_regs(0x6A, 0x00, hal::Bytes(big, 33)), Status::Unsupported);
  const std::uint8_t two[2] = {0x01, 0x02};
  std::uint8_t one = 0;
  EXPECT_EQ(bus.transfer(0x6A, hal::ConstBytes(two, 2), hal::Bytes(&one, 1)), Status::Unsupported);
  sys.fail_errno = ENXIO;
  EXPECT_EQ(bus.read_reg(0x1C, 0x0F, one), Status::Nack);
}

TEST(LinuxI2c, AdapterWithoutUsableFunctionsIsUnsupported) {
  FakeSys sys;
  sys.funcs = I2C_FUNC_SMBUS_QUICK;
  hal::lnx::LinuxI2c bus(sys);
  EXPECT_EQ(bus.open("/dev/i2c-1"), Status::Unsupported);
}

gpiod_line_event ev(std::int64_t t_us, int type = GPIOD_LINE_EVENT_RISING_EDGE) {
  gpiod_line_event e{};
  e.ts.tv_sec = static_cast<time_t>(t_us / 1000000);
  e.ts.tv_nsec = static_cast<long>(t_us % 1000000) * 1000;
  e.event_type = type;
  return e;
}

TEST(GpiodDataReady, EventsTimeoutsAndDraining) {
  FakeSys sys;
  FixedClock clock;
  {
    hal::lnx::GpiodDataReady drdy(sys, clock);
    ASSERT_EQ(drdy.open("gpiochip0", 17), Status::Ok);
    EXPECT_EQ(sys.line_offset, 17u);
    EXPECT_EQ(sys.requested_consumer, "marg-node");
    std::int64_t t = 0;
    std::uint32_t missed = 0;
    EXPECT_EQ(drdy.wait(20000, t, missed), Status::Timeout);
    EXPECT_EQ(sys.wait_timeouts_ns.back(), 20000000L);  // µs → timespec
    sys.events.push_back(ev(4996500));
    ASSERT_EQ(drdy.wait(1500000, t, missed), Status::Ok);
    EXPECT_EQ(sys.wait_timeouts_ns[1], 1500000000L);
    EXPECT_EQ(t, 4996500);  // kernel (monotonic) stamp kept
    EXPECT_EQ(missed, 0u);
    // Three queued edges: the latest is returned, two counted as missed.
    sys.events = {ev(4990000), ev(4993500), ev(4997000)};
    ASSERT_EQ(drdy.wait(20000, t, missed), Status::Ok);
    EXPECT_EQ(t, 4997000);
    EXPECT_EQ(missed, 2u);
    // A realtime stamp (pre-5.7 kernel) is replaced by the read time.
    sys.events = {ev(1700000000000000)};
    ASSERT_EQ(drdy.wait(20000, t, missed), Status::Ok);
    EXPECT_EQ(t, clock.t);
    // Only a falling edge: no data-ready edge.
    sys.events = {ev(4999000, GPIOD_LINE_EVENT_FALLING_EDGE)};
    EXPECT_EQ(drdy.wait(20000, t, missed), Status::Timeout);
  }
  EXPECT_EQ(sys.released, 1);
  EXPECT_EQ(sys.closed_chips, 1);
  FakeSys none;
  none.chip_ok = false;
  hal::lnx::GpiodDataReady absent(none, clock);
  EXPECT_EQ(absent.open("gpiochip9", 1), Status::NotFound);
}

TEST(SerialSink, RawTtyShortWritesAndTimeouts) {
  FakeSys sys;
  hal::lnx::SerialSink sink(sys);
  ASSERT_EQ(sink.open("/dev/ttyS0", 115200), Status::Ok);
  EXPECT_TRUE(sink.is_tty());
  EXPECT_EQ(cfgetospeed(&sys.attrs), static_cast<speed_t>(B115200));
  EXPECT_FALSE(sys.attrs.c_lflag & ICANON);  // raw
  EXPECT_FALSE(sys.attrs.c_cflag & PARENB);
  const std::string line = "0,3500,1.000000,0.000000,0.000000,0.000000,0x00000000\n";
  sys.eagain_writes = 2;  // buffer full twice: poll, then continue
  ASSERT_EQ(sink.write(hal::ConstBytes(reinterpret_cast<const std::uint8_t*>(line.data()), line.size())), Status::Ok);
  EXPECT_EQ(sys.written, line);
  sys.eagain_writes = 1;
  sys.poll_result = 0;  // never drains: timeout instead of blocking forever
  EXPECT_EQ(sink.write(hal::ConstBytes(reinterpret_cast<const std::uint8_t*>(line.data()), line.size())), Status::Timeout);
  FakeSys file;
  file.tty = false;
  file.mode = S_IFREG;
  hal::lnx::SerialSink f(file);
  EXPECT_EQ(f.open("/tmp/out.txt", 115200), Status::InvalidArg);  // a file where a device was expected
  ASSERT_EQ(f.open("/tmp/out.txt", 115200, 50, hal::lnx::SerialSink::Target::File), Status::Ok);
  EXPECT_FALSE(f.is_tty());
  hal::lnx::SerialSink bad(sys);
  EXPECT_EQ(bad.open("/dev/ttyS0", 12345), Status::InvalidArg);
}

// The same sink on the real system calls: a pty (a real one, from the kernel), /dev/null, a
// regular file and a path that does not exist.
TEST(SerialSinkReal, DevicesOpenFilesOnlyWhenAskedForAndNothingIsCreated) {
  hal::lnx::RealSys sys;
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(::grantpt(master), 0);
  ASSERT_EQ(::unlockpt(master), 0);
  const std::string slave = ::ptsname(master);
  {
    hal::lnx::SerialSink pty(sys);
    ASSERT_EQ(pty.open(slave.c_str(), 460800), Status::Ok) << slave;
    EXPECT_TRUE(pty.is_tty());
    const std::uint8_t msg[3] = {0x00, 0x41, 0x42};
    ASSERT_EQ(pty.write(hal::ConstBytes(msg, 3)), Status::Ok);
    std::uint8_t got[8] = {};
    EXPECT_EQ(::read(master, got, sizeof got), 3);  // raw: bytes unchanged
    EXPECT_EQ(got[1], 0x41);
  }
  ::close(master);
  hal::lnx::SerialSink null_dev(sys);
  EXPECT_EQ(null_dev.open("/dev/null"), Status::Ok);

  const std::string dir = ::testing::TempDir();
  const std::string missing = dir + "/marg_no_such_tty";
  std::remove(missing.c_str());
  hal::lnx::SerialSink typo(sys);
  EXPECT_EQ(typo.open(missing.c_str()), Status::NotFound);
  struct stat st {};
  EXPECT_NE(::stat(missing.c_str(), &st), 0) << "a device path must never be created";

  const std::string file = dir + "/marg_sink_file.bin";
  std::remove(file.c_str());
  {
    std::FILE* f = std::fopen(file.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fclose(f);
  }
  hal::lnx::SerialSink as_device(sys);
  EXPECT_EQ(as_device.open(file.c_str()), Status::InvalidArg);
  EXPECT_TRUE(as_device.not_a_device());
  hal::lnx::SerialSink as_dir(sys);
  EXPECT_EQ(as_dir.open(dir.c_str()), Status::NotFound);  // O_WRONLY on a directory fails
  std::remove(file.c_str());
  {
    hal::lnx::SerialSink out(sys);
    ASSERT_EQ(out.open(file.c_str(), 115200, 50, hal::lnx::SerialSink::Target::File), Status::Ok);
    EXPECT_FALSE(out.is_tty());
    const std::uint8_t msg[2] = {0x12, 0x34};
    ASSERT_EQ(out.write(hal::ConstBytes(msg, 2)), Status::Ok);
  }
  ASSERT_EQ(::stat(file.c_str(), &st), 0);
  EXPECT_EQ(st.st_size, 2);
  std::remove(file.c_str());
}

TEST(FileStorage, BlankThenPersistent) {
  const std::string path = ::testing::TempDir() + "/marg_storage_test.bin";
  std::remove(path.c_str());
  hal::lnx::FileStorage st(path.c_str(), 64);
  std::uint8_t p[4] = {};
  EXPECT_EQ(hal::load_record(st, 1, hal::Bytes(p, 4)), Status::NotFound);
  const std::uint8_t in[4] = {9, 8, 7, 6};
  ASSERT_EQ(hal::store_record(st, 1, hal::ConstBytes(in, 4)), Status::Ok);
  hal::lnx::FileStorage again(path.c_str(), 64);
  ASSERT_EQ(hal::load_record(again, 1, hal::Bytes(p, 4)), Status::Ok);
  EXPECT_EQ(p[0], 9);
  std::remove(path.c_str());
}

}  // namespace
