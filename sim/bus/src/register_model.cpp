// Register model protocol and fault application: see register_model.hpp.
#include "sim/register_model.hpp"

namespace sim {

void RegisterModel::apply_time_faults() {
  const std::int64_t now = clock_.now_us();
  for (Fault& f : faults_.all()) {
    if (f.kind == FaultKind::Reset && !f.fired && now >= f.from_us) {
      f.fired = true;
      ++f.hits;
      ++resets_;
      power_on_reset();
    }
  }
}

bool RegisterModel::fault_active(FaultKind k) {
  const std::int64_t now = clock_.now_us();
  for (const Fault& f : faults_.all())
    if (f.kind == k && f.active(now)) return true;
  return false;
}

bool RegisterModel::wrong_id(std::uint8_t& value) {
  const std::int64_t now = clock_.now_us();
  for (Fault& f : faults_.all()) {
    if (f.kind == FaultKind::WrongId && f.active(now)) {
      value = f.value;
      return true;
    }
  }
  return false;
}

hal::Status RegisterModel::begin(hal::ConstBytes tx, std::size_t rx_len, ReadCursor& c) {
  apply_time_faults();
  if (tx.empty()) return rx_len == 0 ? hal::Status::Ok : hal::Status::InvalidArg;  // no pointer reads
  const std::uint8_t sub = tx[0];
  const std::uint16_t first = decode_address(sub);

  // Bus faults: matched against every register this transfer would touch.
  const std::int64_t now = clock_.now_us();
  for (Fault& f : faults_.all()) {
    if (f.kind != FaultKind::Nack && f.kind != FaultKind::Timeout && f.kind != FaultKind::BusError) continue;
    if (!f.active(now)) continue;
    bool touches = f.reg < 0;
    std::uint16_t r = first;
    const std::size_t n = (tx.size() - 1) + rx_len;
    for (std::size_t i = 0; i < (n == 0 ? 1 : n) && !touches; ++i) {
      touches = (r & 0xFFu) == static_cast<std::uint16_t>(f.reg);
      r = next_address(r, sub);
    }
    if (!touches) continue;
    ++f.hits;
    return f.kind == FaultKind::Nack ? hal::Status::Nack
           : f.kind == FaultKind::Timeout ? hal::Status::Timeout : hal::Status::BusError;
  }

  std::uint16_t r = first;
  for (std::size_t i = 1; i < tx.size(); ++i) {
    ++writes_;
    write_register(r, tx[i]);
    r = next_address(r, sub);
  }
  c = ReadCursor{};
  c.r = r;
  c.first = r;
  c.sub = sub;
  if (rx_len > 0) c.id_fault = wrong_id(c.bad_id);
  c.open = true;
  return hal::Status::Ok;
}

std::uint8_t RegisterModel::next(ReadCursor& c) {
  const std::uint8_t v = (c.id_fault && is_identity(c.r)) ? c.bad_id : read_register(c.r);
  c.r = next_address(c.r, c.sub);
  ++c.n;
  return v;
}

hal::Status RegisterModel::on_transfer(hal::ConstBytes tx, hal::Bytes rx) {
  ReadCursor c;
  const hal::Status s = begin(tx, rx.size(), c);
  if (s != hal::Status::Ok || rx.empty()) return s;
  for (std::size_t i = 0; i < rx.size(); ++i) rx[i] = next(c);
  after_read(c.first, rx.size(), c.sub);
  return hal::Status::Ok;
}

hal::Status RegisterModel::read_begin(hal::ConstBytes tx) {
  if (tx.empty()) return hal::Status::InvalidArg;  // no pointer reads
  const hal::Status s = begin(tx, 1, cursor_);
  if (s != hal::Status::Ok) cursor_.open = false;
  return s;
}

std::uint8_t RegisterModel::read_next() { return cursor_.open ? next(cursor_) : 0xFF; }

void RegisterModel::read_end() {
  if (cursor_.open && cursor_.n > 0) after_read(cursor_.first, cursor_.n, cursor_.sub);
  cursor_.open = false;
}

}  // namespace sim
