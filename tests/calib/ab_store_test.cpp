// The A/B record: power loss simulated at every byte of a write (RAM/file semantics: the rest
// keeps its old bytes; flash semantics: the slot is erased first, the rest reads 0xFF, or an
// erase cut short leaves the old bytes after a prefix of 0xFF). The loaded record is always
// the old one or the new one, never garbage and never none.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "app/calibration.hpp"
#include "calib/ab_store.hpp"

using hal::Status;

namespace {

enum class Loss { KeepOld, Erased, EraseCut };

class CutStorage final : public hal::Storage {
 public:
  explicit CutStorage(std::size_t n) : d_(n, 0xFF) {}
  [[nodiscard]] std::size_t capacity() const override { return d_.size(); }
  Status read(std::size_t off, hal::Bytes out) override {
    if (off + out.size() > d_.size()) return Status::InvalidArg;
    std::memcpy(out.data(), d_.data() + off, out.size());
    return Status::Ok;
  }
  Status write(std::size_t off, hal::ConstBytes in) override {
    if (off + in.size() > d_.size()) return Status::InvalidArg;
    ++writes;
    const std::size_t half = d_.size() / 2;
    if (cut < 0) {
      if (mode != Loss::KeepOld) std::memset(d_.data() + off, 0xFF, half);  // sector erase
      std::memcpy(d_.data() + off, in.data(), in.size());
      return Status::Ok;
    }
    const auto k = static_cast<std::size_t>(cut);
    switch (mode) {
      case Loss::KeepOld: std::memcpy(d_.data() + off, in.data(), k < in.size() ? k : in.size()); break;
      case Loss::Erased:
        std::memset(d_.data() + off, 0xFF, half);
        std::memcpy(d_.data() + off, in.data(), k < in.size() ? k : in.size());
        break;
      case Loss::EraseCut: std::memset(d_.data() + off, 0xFF, k < half ? k : half); break;
    }
    return Status::IoError;  // the power went
  }
  std::vector<std::uint8_t> d_;
  long cut = -1;
  Loss mode = Loss::KeepOld;
  int writes = 0;
};

std::vector<std::uint8_t> payload(std::uint8_t tag, std::size_t n) {
  std::vector<std::uint8_t> p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<std::uint8_t>(tag + 7 * i);
  return p;
}

std::vector<std::uint8_t> load(CutStorage& st, Status* s) {
  std::uint8_t buf[calib::ab::kMaxPayload];
  std::size_t len = 0;
  std::uint16_t ver = 0;
  *s = calib::ab::load(st, &ver, hal::Bytes(buf, sizeof buf), &len);
  return std::vector<std::uint8_t>(buf, buf + (*s == Status::Ok ? len : 0));
}

}  // namespace

TEST(AbStore, StoresAlternateAndTheNewestLoads) {
  CutStorage st(512);
  Status s;
  load(st, &s);
  EXPECT_EQ(s, Status::NotFound);
  for (std::uint8_t t = 1; t <= 5; ++t) {
    const auto p = payload(t, 40 + t);
    ASSERT_EQ(calib::ab::store(st, 3, hal::ConstBytes(p.data(), p.size())), Status::Ok);
    EXPECT_EQ(load(st, &s), p);
    EXPECT_EQ(s, Status::Ok);
  }
  // odd stores went to A, even to B: both slots hold a valid record
  EXPECT_EQ(calib::ab::parse_slot(hal::ConstBytes(st.d_.data(), 256)).seq, 5u);
  EXPECT_EQ(calib::ab::parse_slot(hal::ConstBytes(st.d_.data() + 256, 256)).seq, 4u);
  ASSERT_EQ(calib::ab::erase(st), Status::Ok);
  load(st, &s);
  EXPECT_EQ(s, Status::NotFound);
  EXPECT_EQ(calib::ab::store(st, calib::ab::kTombstone, hal::ConstBytes()), Status::InvalidArg);
}

TEST(AbStore, SequenceNumbersWrap) {
  std::uint8_t a[64], b[64];
  const std::uint8_t p1[3] = {1, 2, 3}, p2[3] = {4, 5, 6};
  ASSERT_GT(calib::ab::build_slot(0xFFFFFFFFu, 1, hal::ConstBytes(p1, 3), hal::Bytes(a, 64)), 0u);
  ASSERT_GT(calib::ab::build_slot(0u, 1, hal::ConstBytes(p2, 3), hal::Bytes(b, 64)), 0u);
  const calib::ab::Pick p = calib::ab::pick(hal::ConstBytes(a, 64), hal::ConstBytes(b, 64));
  EXPECT_EQ(p.slot, 1);
  EXPECT_EQ(p.next_slot, 0);
  EXPECT_EQ(p.next_seq, 1u);
}

TEST(AbStore, PowerLossAtEveryByteLeavesOldOrNew) {
  for (Loss mode : {Loss::KeepOld, Loss::Erased, Loss::EraseCut}) {
    for (int before = 1; before <= 2; ++before) {  // the slot written holds a record or is blank
      CutStorage base(512);
      base.mode = mode;
      std::vector<std::uint8_t> old;
      for (int k = 0; k < before; ++k) {
        old = payload(static_cast<std::uint8_t>(10 + k), 60);
        ASSERT_EQ(calib::ab::store(base, 2, hal::ConstBytes(old.data(), old.size())), Status::Ok);
      }
      const auto neu = payload(99, 60);
      const long image = static_cast<long>(calib::ab::kHeader + neu.size() + calib::ab::kTrailer);
      const long last = mode == Loss::EraseCut ? 256 : image;
      int saw_new = 0;
      for (long cut = 0; cut <= last; ++cut) {
        CutStorage st = base;
        st.cut = cut;
        const Status w = calib::ab::store(st, 2, hal::ConstBytes(neu.data(), neu.size()));
        st.cut = -1;
        Status s;
        const auto got = load(st, &s);
        ASSERT_EQ(s, Status::Ok) << "mode " << static_cast<int>(mode) << " cut " << cut;
        const bool is_new = got == neu, is_old = got == old;
        ASSERT_TRUE(is_new || is_old) << "cut at byte " << cut;
        // the new record is there only once every byte of it is
        if (mode != Loss::EraseCut) {
          EXPECT_EQ(is_new, cut >= image) << cut;
        }
        saw_new += is_new ? 1 : 0;
        (void)w;
        // and the next store after the loss works and wins
        const auto next = payload(55, 30);
        ASSERT_EQ(calib::ab::store(st, 2, hal::ConstBytes(next.data(), next.size())), Status::Ok);
        EXPECT_EQ(load(st, &s), next);
      }
      if (mode != Loss::EraseCut) {
        EXPECT_EQ(saw_new, 1);
      }
    }
  }
}

TEST(AbStore, PowerLossDuringEraseLeavesOldOrErased) {
  CutStorage base(512);
  const auto old = payload(3, 50);
  ASSERT_EQ(calib::ab::store(base, 2, hal::ConstBytes(old.data(), old.size())), Status::Ok);
  for (long cut = 0; cut <= 16; ++cut) {
    CutStorage st = base;
    st.cut = cut;
    (void)calib::ab::erase(st);
    st.cut = -1;
    Status s;
    const auto got = load(st, &s);
    if (cut >= 16) {
      EXPECT_EQ(s, Status::NotFound);
    } else {
      EXPECT_EQ(s, Status::Ok) << cut;
      EXPECT_EQ(got, old) << cut;
    }
  }
}

TEST(AbStore, GarbageSlotsNeverLoad) {
  std::mt19937 rng(17);
  std::uint8_t a[300], b[300];
  int ok = 0;
  for (int k = 0; k < 2000; ++k) {
    for (auto& x : a) x = static_cast<std::uint8_t>(rng());
    for (auto& x : b) x = static_cast<std::uint8_t>(rng());
    if (k % 2 == 0) hal::record::put_u32(a, calib::ab::kMagic);  // a magic with random rest
    const calib::ab::Pick p = calib::ab::pick(hal::ConstBytes(a, sizeof a), hal::ConstBytes(b, sizeof b));
    ok += p.status == Status::Ok ? 1 : 0;
  }
  EXPECT_EQ(ok, 0);
}

TEST(CalibrationRecord, V2RoundTripLegacyV1AndMountingApplied) {
  CutStorage st(512);
  // A v1 record in the old single-record framing at offset 0 (what boards hold today).
  app::Calibration v1;
  v1.gyro_bias_rad_s[0] = 0.02f;
  std::uint8_t buf[app::Calibration::kBytes];
  v1.serialise(buf);
  ASSERT_EQ(hal::store_record(st, 1, hal::ConstBytes(buf, app::Calibration::kBytesV1)), Status::Ok);
  app::Calibration got;
  ASSERT_EQ(app::load_calibration(st, got), Status::Ok);
  EXPECT_FLOAT_EQ(got.gyro_bias_rad_s[0], 0.02f);
  EXPECT_EQ(got.parts, app::Calibration::kGyro | app::Calibration::kAcc | app::Calibration::kMag);

  app::Calibration c;
  const float rz[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};  // board x = −chip y
  std::memcpy(c.mag_mount, rz, sizeof rz);
  c.mag_hard_iron_uT[0] = 5.0f;
  c.parts = app::Calibration::kMag | app::Calibration::kMount;
  c.created_s = 1234;
  c.mag_coverage = 0.9f;
  ASSERT_EQ(app::store_calibration(st, c), Status::Ok);
  std::uint32_t seq = 0;
  ASSERT_EQ(app::load_calibration(st, got, &seq), Status::Ok);
  EXPECT_EQ(seq, 1u);
  EXPECT_EQ(got.created_s, 1234u);
  EXPECT_FLOAT_EQ(got.mag_coverage, 0.9f);
  const drivers::Vec3f m = got.mag({0.0f, -10.0f, 2.0f});  // mounted: (10, 0, 2), minus h
  EXPECT_FLOAT_EQ(m.x, 5.0f);
  EXPECT_FLOAT_EQ(m.z, 2.0f);
  // The legacy record is still in slot A: erasing hides both.
  ASSERT_EQ(app::erase_calibration(st), Status::Ok);
  EXPECT_EQ(app::load_calibration(st, got), Status::NotFound);

  // A mounting that is not a rotation is refused even with a valid CRC.
  c.mag_mount[0] = 2.0f;
  ASSERT_EQ(app::store_calibration(st, c), Status::Ok);
  EXPECT_EQ(app::load_calibration(st, got), Status::Corrupt);
}
