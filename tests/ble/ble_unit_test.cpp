// marg-recv --ble's pure parts: UUID forms, device matching, the choice of service and
// characteristics (by UUID and properties), and the --send-hex parser. The link itself is
// tested against the stand-in BlueZ (ble_*.sh).
#include <gtest/gtest.h>

#include "marg_recv/ble.hpp"

namespace {

using marg_recv::GattCharInfo;
using marg_recv::GattPick;
using marg_recv::GattServiceInfo;

const std::string kDev = "/org/bluez/hci0/dev_C0_FF_EE_00_00_01";
const std::string kNus = "6E400001-B5A3-F393-E0A9-E50E24DCCA9E";
const std::string kNus2 = "6E400002-B5A3-F393-E0A9-E50E24DCCA9E";
const std::string kNus3 = "6E400003-B5A3-F393-E0A9-E50E24DCCA9E";

GattServiceInfo svc(const std::string& name, const std::string& uuid, const std::string& dev = kDev) {
  return {dev + "/" + name, marg_recv::normalize_uuid(uuid), dev};
}
GattCharInfo chr(const GattServiceInfo& s, const std::string& name, const std::string& uuid,
                 std::vector<std::string> flags, std::uint16_t mtu = 0) {
  return {s.path + "/" + name, marg_recv::normalize_uuid(uuid), s.path, std::move(flags), mtu};
}

TEST(BleUuid, ShortFormsExpandToTheBluetoothBase) {
  EXPECT_EQ(marg_recv::normalize_uuid("FFE0"), "0000ffe0-0000-1000-8000-00805f9b34fb");
  EXPECT_EQ(marg_recv::normalize_uuid("0000FFE1"), "0000ffe1-0000-1000-8000-00805f9b34fb");
  EXPECT_EQ(marg_recv::normalize_uuid(kNus), "6e400001-b5a3-f393-e0a9-e50e24dcca9e");
}

TEST(BleDevice, MatchesAddressInAnyCaseOrExactName) {
  marg_recv::BleDevice d;
  d.address = "C0:FF:EE:00:00:01";
  d.name = "MARG-1";
  d.alias = "left shank";
  EXPECT_TRUE(marg_recv::ble_device_matches("c0:ff:ee:00:00:01", d));
  EXPECT_TRUE(marg_recv::ble_device_matches("MARG-1", d));
  EXPECT_TRUE(marg_recv::ble_device_matches("left shank", d));
  EXPECT_FALSE(marg_recv::ble_device_matches("marg-1", d));  // names are exact
  EXPECT_FALSE(marg_recv::ble_device_matches("MARG-", d));
  EXPECT_FALSE(marg_recv::ble_device_matches("", d));
}

TEST(BleGatt, NordicUartByProfileRoles) {
  const auto s = svc("service000c", kNus);
  const std::vector<GattCharInfo> c = {chr(s, "char000d", kNus2, {"write-without-response", "write"}),
                                       chr(s, "char0010", kNus3, {"notify"})};
  GattPick p;
  std::string why;
  ASSERT_TRUE(marg_recv::pick_gatt(kDev, {s}, c, p, why)) << why;
  EXPECT_EQ(p.profile, "NUS");
  EXPECT_EQ(p.notify_char, c[1].path);
  EXPECT_EQ(p.write_char, c[0].path);
  EXPECT_FALSE(p.write_with_response);
  EXPECT_EQ(p.write_chunk, 20u);
}

TEST(BleGatt, SwappedRolesGoByProperties) {
  const auto s = svc("service000c", kNus);
  const std::vector<GattCharInfo> c = {chr(s, "char000d", kNus2, {"notify"}),
                                       chr(s, "char0010", kNus3, {"write-without-response"})};
  GattPick p;
  std::string why;
  ASSERT_TRUE(marg_recv::pick_gatt(kDev, {s}, c, p, why)) << why;
  EXPECT_EQ(p.notify_char, c[0].path);
  EXPECT_EQ(p.write_char, c[1].path);
}

TEST(BleGatt, Hm10OneCharacteristicBothWaysAndMtu) {
  const auto s = svc("service0010", "FFE0");
  const std::vector<GattCharInfo> c = {chr(s, "char0011", "FFE1", {"read", "write-without-response", "notify"}, 185)};
  GattPick p;
  std::string why;
  ASSERT_TRUE(marg_recv::pick_gatt(kDev, {s}, c, p, why)) << why;
  EXPECT_EQ(p.profile, "HM-10");
  EXPECT_EQ(p.notify_char, c[0].path);
  EXPECT_EQ(p.write_char, c[0].path);
  EXPECT_EQ(p.write_chunk, 182u);  // ATT MTU − 3
}

TEST(BleGatt, WriteWithResponseOnlyWhenNothingElse) {
  const auto s = svc("service000c", kNus);
  const std::vector<GattCharInfo> c = {chr(s, "char000d", kNus2, {"write"}), chr(s, "char0010", kNus3, {"notify"})};
  GattPick p;
  std::string why;
  ASSERT_TRUE(marg_recv::pick_gatt(kDev, {s}, c, p, why)) << why;
  EXPECT_TRUE(p.write_with_response);
}

TEST(BleGatt, NusPreferredOverHm10AndOtherDevicesIgnored) {
  const std::string other = "/org/bluez/hci0/dev_11_22_33_44_55_66";
  const auto foreign = svc("service000c", kNus, other);
  const auto hm = svc("service0020", "FFE0");
  const auto nus = svc("service0030", kNus);
  const std::vector<GattCharInfo> c = {chr(foreign, "char000d", kNus3, {"notify"}),
                                       chr(hm, "char0021", "FFE1", {"notify", "write-without-response"}),
                                       chr(nus, "char0031", kNus3, {"notify"})};
  GattPick p;
  std::string why;
  ASSERT_TRUE(marg_recv::pick_gatt(kDev, {foreign, hm, nus}, c, p, why)) << why;
  EXPECT_EQ(p.service, nus.path);
  EXPECT_TRUE(p.write_char.empty());  // this bridge only notifies
}

TEST(BleGatt, NoNotifyOrNoServiceSaysWhy) {
  const auto s = svc("service000c", kNus);
  GattPick p;
  std::string why;
  EXPECT_FALSE(marg_recv::pick_gatt(kDev, {s}, {chr(s, "char000d", kNus2, {"write"})}, p, why));
  EXPECT_NE(why.find("has no notify characteristic"), std::string::npos) << why;
  // An unknown characteristic with notify inside the service does not count.
  EXPECT_FALSE(marg_recv::pick_gatt(kDev, {s}, {chr(s, "char000e", "2A19", {"notify"})}, p, why));
  EXPECT_FALSE(marg_recv::pick_gatt(kDev, {svc("service000c", "180F")}, {}, p, why));
  EXPECT_NE(why.find("no Nordic UART Service"), std::string::npos) << why;
}

TEST(BleHex, ParsesSeparatedAndPlainRejectsTheRest) {
  std::vector<std::uint8_t> b;
  ASSERT_TRUE(marg_recv::parse_hex("01 02 0a FF", b));
  EXPECT_EQ(b, (std::vector<std::uint8_t>{1, 2, 10, 255}));
  ASSERT_TRUE(marg_recv::parse_hex("a55A", b));
  EXPECT_EQ(b, (std::vector<std::uint8_t>{0xA5, 0x5A}));
  ASSERT_TRUE(marg_recv::parse_hex("01:02", b));
  EXPECT_EQ(b.size(), 2u);
  EXPECT_FALSE(marg_recv::parse_hex("012", b));     // odd digit count
  EXPECT_FALSE(marg_recv::parse_hex("0 12", b));    // a byte split by a separator
  EXPECT_FALSE(marg_recv::parse_hex("0x01", b));    // no prefixes
  EXPECT_FALSE(marg_recv::parse_hex("zz", b));
}

}  // namespace
