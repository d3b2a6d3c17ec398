// marg-ctl's side of the command channel (docs/protocol.md section 11): a link to a node
// (serial/pty read-write, TCP connect or listen), requests with their ids, replies matched
// back out of the stream (frames or lines, whatever the node's output form), and the reply
// text split into its command words and key=value fields.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "proto/command.hpp"
#include "proto/decoder.hpp"

namespace marg_ctl {

/// "cal mag status coverage_pct=40 points=120" → words "cal mag status", fields.
struct ReplyText {
  std::string words;
  std::vector<std::pair<std::string, std::string>> fields;
  [[nodiscard]] std::string get(const std::string& key, const std::string& dflt = "") const;
  [[nodiscard]] bool has(const std::string& key) const;
};
[[nodiscard]] ReplyText split_reply(const std::string& text);

/// One reply as JSON: {"ok":..,"req_id":..,"reason":..,"command":..,"fields":{..},"text":..}.
[[nodiscard]] std::string reply_json(const proto::Reply& r);

class Client {
 public:
  Client();
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  bool open_serial(const std::string& path, unsigned baud, std::string& err);
  bool connect_tcp(const std::string& host_port, std::string& err);
  /// Listens on host:port and accepts one connection (a node-sim --tcp connects), waiting
  /// up to timeout_s.
  bool listen_tcp(const std::string& host_port, double timeout_s, std::string& err);
  /// Commands go out as text lines instead of frames (a node on a serial monitor's terms).
  void set_text(bool text) { text_ = text; }

  /// Sends cmd and waits up to timeout_s for the reply carrying its request id. false on a
  /// timeout or link error (err says which); a nack is a reply (true, out.reason set).
  bool request(const std::string& cmd, proto::Reply& out, double timeout_s, std::string& err);

  /// Sample frames and lines seen while waiting (the stream goes on around the replies).
  [[nodiscard]] std::uint64_t samples_seen() const { return samples_; }
  [[nodiscard]] const proto::DecoderCounters& decoder() const { return dec_.counters(); }

 private:
  bool send_all(const std::uint8_t* p, std::size_t n, std::string& err);
  /// Reads what is there (waiting up to wait_ms); replies found are queued.
  bool pump(int wait_ms, std::string& err);

  int fd_ = -1;
  bool text_ = false;
  std::uint16_t next_id_ = 1;
  proto::Decoder dec_;
  std::string line_;
  std::vector<proto::Reply> replies_;
  std::uint64_t samples_ = 0;
};

}  // namespace marg_ctl
