// Body config parsing (config.hpp). nlohmann-json's SAX interface builds the document while a
// counting input iterator tells which line each value starts on, so a semantic error (an
// unknown segment in a joint, a repeated node id) names its line, not only a syntax error.
#include "marg_body/config.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

namespace marg_body {
namespace {

using nlohmann::json;

/// A char iterator that publishes how many bytes the parser has taken.
class CountingIterator {
 public:
  using iterator_category = std::input_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;
  CountingIterator(const char* p, std::size_t* taken) : p_(p), taken_(taken) {}
  reference operator*() const { return *p_; }
  CountingIterator& operator++() {
    ++p_;
    ++*taken_;
    return *this;
  }
  CountingIterator operator++(int) {
    CountingIterator t = *this;
    ++*this;
    return t;
  }
  bool operator==(const CountingIterator& o) const { return p_ == o.p_; }
  bool operator!=(const CountingIterator& o) const { return p_ != o.p_; }

 private:
  const char* p_;
  std::size_t* taken_;
};

/// Builds the DOM and records the line of every value by its JSON pointer.
class LineSax : public nlohmann::json_sax<json> {
 public:
  LineSax(const std::string& text, const std::size_t* taken) : text_(text), taken_(taken) {}
  json root;
  std::map<std::string, std::size_t> lines;
  std::string syntax_error;
  std::size_t syntax_line = 0;
  bool duplicate_key = false;

  bool null() override { return put(json(nullptr)); }
  bool boolean(bool v) override { return put(json(v)); }
  bool number_integer(number_integer_t v) override { return put(json(v)); }
  bool number_unsigned(number_unsigned_t v) override { return put(json(v)); }
  bool number_float(number_float_t v, const string_t&) override { return put(json(v)); }
  bool string(string_t& v) override { return put(json(v)); }
  bool binary(binary_t& v) override { return put(json(v)); }
  bool start_object(std::size_t) override { return open(json::object()); }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(json::array()); }
  bool end_array() override { return close(); }
  bool key(string_t& k) override {
    // A repeated key would silently replace the first value: refused where it repeats.
    if (!stack_.empty() && stack_.back().value->is_object() && stack_.back().value->contains(k)) {
      duplicate_key = true;
      syntax_error = "key \"" + k + "\" appears twice in one object";
      syntax_line = current_line();
      return false;
    }
    key_ = k;
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception& ex) override {
    syntax_error = ex.what();
    // "[json.exception.parse_error.101] parse error at line L, column C: ..." → the reason.
    const std::size_t colon = syntax_error.find(": ");
    if (colon != std::string::npos) syntax_error = syntax_error.substr(colon + 2);
    syntax_line = current_line();
    return false;
  }

 private:
  std::size_t current_line() const {
    // The line of the last character the parser consumed that is not white space (the lexer
    // reads one character past a number).
    std::size_t n = std::min(*taken_, text_.size());
    while (n > 0 && std::isspace(static_cast<unsigned char>(text_[n - 1]))) --n;
    return 1 + static_cast<std::size_t>(std::count(text_.begin(), text_.begin() + static_cast<std::ptrdiff_t>(n), '\n'));
  }
  /// Where the next value goes, and its JSON pointer.
  json* slot(std::string& path) {
    if (stack_.empty()) {
      path.clear();
      return &root;
    }
    Frame& top = stack_.back();
    json& c = *top.value;
    if (c.is_array()) {
      path = top.path + "/" + std::to_string(c.size());
      c.push_back(json());
      return &c.back();
    }
    path = top.path + "/" + key_;
    return &c[key_];
  }
  bool put(json v) {
    std::string path;
    *slot(path) = std::move(v);
    lines[path] = current_line();
    return true;
  }
  bool open(json v) {
    std::string path;
    json* s = slot(path);
    *s = std::move(v);
    lines[path] = current_line();
    stack_.push_back(Frame{s, path});
    return true;
  }
  bool close() {
    stack_.pop_back();
    return true;
  }
  struct Frame {
    json* value;  // stays valid: a container's address does not move while it is filled
    std::string path;
  };
  const std::string& text_;
  const std::size_t* taken_;
  std::vector<Frame> stack_;
  std::string key_;
};

struct Ctx {
  std::string file;
  const std::map<std::string, std::size_t>* lines;
  std::string* error;
  bool fail(const std::string& pointer, const std::string& msg) const {
    // The nearest recorded ancestor names the line when the value itself is absent.
    std::string p = pointer;
    std::size_t line = 0;
    while (true) {
      auto it = lines->find(p);
      if (it != lines->end()) {
        line = it->second;
        break;
      }
      const std::size_t slash = p.rfind('/');
      if (slash == std::string::npos) break;
      p = p.substr(0, slash);
    }
    *error = file + ":" + std::to_string(line) + ": " + msg;
    return false;
  }
};

bool get_string(const Ctx& c, const json& obj, const std::string& at, const char* key, std::string& out,
                bool required = true) {
  if (!obj.contains(key)) {
    if (!required) return true;
    return c.fail(at, std::string("missing \"") + key + "\"");
  }
  if (!obj[key].is_string()) return c.fail(at + "/" + key, std::string("\"") + key + "\" must be a string");
  out = obj[key].get<std::string>();
  if (out.empty()) return c.fail(at + "/" + key, std::string("\"") + key + "\" is empty");
  return true;
}

bool parse_axis(const std::string& s, Vec3d& out) {
  if (s.size() != 2 || (s[0] != '+' && s[0] != '-') || s[1] < 'x' || s[1] > 'z') return false;
  out = Vec3d::Zero();
  out[s[1] - 'x'] = s[0] == '+' ? 1.0 : -1.0;
  return true;
}

std::vector<std::size_t> free_angles(JointType t, JointKind k) {
  if (t == JointType::Shoulder) return {0, 1, 2, 3, 4, 5};
  if (k == JointKind::Hinge) return {0};
  if (k == JointKind::Ball) return {0, 1, 2};
  switch (t) {
    case JointType::Elbow: return {0, 2};
    case JointType::Knee: return {0, 2};
    default: return {0, 1};
  }
}

}  // namespace

double BodyConfig::calibration_end_s() const {
  double end = calibration_start_s + still_s;
  for (const JointConfig& j : joints)
    if (j.functional()) end = std::max(end, j.flexion_end_s);
  return end;
}

const char* to_string(JointKind k) {
  switch (k) {
    case JointKind::Hinge: return "hinge";
    case JointKind::TwoDof: return "2dof";
    case JointKind::Ball: return "ball";
  }
  return "?";
}

int BodyConfig::segment_of_node(int id) const {
  for (std::size_t i = 0; i < segments.size(); ++i)
    if (segments[i].node == id) return static_cast<int>(i);
  return -1;
}

std::vector<std::string> BodyConfig::joint_columns() const {
  std::vector<std::string> out;
  for (const JointConfig& j : joints) {
    const std::vector<std::string> names = angle_names(j.type);
    for (std::size_t a : j.angles) out.push_back(j.name + "_" + names[a]);
  }
  return out;
}

bool parse_body_config(const std::string& text, const std::string& file, BodyConfig& out,
                       std::string& error) {
  out = BodyConfig{};
  std::size_t taken = 0;
  LineSax sax(text, &taken);
  const bool parsed = json::sax_parse(CountingIterator(text.data(), &taken),
                                      CountingIterator(text.data() + text.size(), &taken), &sax);
  if (!parsed) {
    error = file + ":" + std::to_string(sax.syntax_line) + ": " + (sax.duplicate_key ? "" : "not valid JSON: ") +
            sax.syntax_error;
    return false;
  }
  const json& root = sax.root;
  const Ctx c{file, &sax.lines, &error};
  // Every object's keys are known ones: a misspelt optional key ("sde", "stil_s") must not
  // fall back to its default unseen.
  const auto known_keys = [&](const json& o, const std::string& at, std::initializer_list<const char*> known) {
    for (auto it = o.begin(); it != o.end(); ++it) {
      bool ok = false;
      std::string list;
      for (const char* k : known) {
        ok = ok || it.key() == k;
        list += (list.empty() ? "" : ", ") + std::string(k);
      }
      if (!ok) return c.fail(at + "/" + it.key(), "unknown key \"" + it.key() + "\" (known: " + list + ")");
    }
    return true;
  };
  if (!root.is_object()) return c.fail("", "the top level must be an object");
  for (auto it = root.begin(); it != root.end(); ++it) {
    static const std::set<std::string> known{"name", "segments", "joints", "heading", "calibration"};
    if (!known.count(it.key())) return c.fail("/" + it.key(), "unknown key \"" + it.key() + "\" (known: name, segments, joints, heading, calibration)");
  }
  if (root.contains("name") && !get_string(c, root, "", "name", out.name)) return false;
  if (!root.contains("segments") || !root["segments"].is_array() || root["segments"].empty())
    return c.fail("/segments", "\"segments\" must be a non-empty array");

  std::map<std::string, std::size_t> by_name;
  std::map<int, std::string> by_node;
  const json& segs = root["segments"];
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const std::string at = "/segments/" + std::to_string(i);
    const json& s = segs[i];
    if (!s.is_object()) return c.fail(at, "a segment must be an object");
    if (!known_keys(s, at, {"name", "node", "side", "opensim_body"})) return false;
    SegmentConfig sc;
    if (!get_string(c, s, at, "name", sc.name)) return false;
    if (by_name.count(sc.name)) return c.fail(at + "/name", "segment \"" + sc.name + "\" defined twice");
    if (!s.contains("node")) return c.fail(at, "segment \"" + sc.name + "\": missing \"node\"");
    if (!s["node"].is_number_integer() || s["node"].get<long long>() < 0 || s["node"].get<long long>() > 255)
      return c.fail(at + "/node", "segment \"" + sc.name + "\": \"node\" must be an integer 0..255");
    sc.node = s["node"].get<int>();
    if (by_node.count(sc.node))
      return c.fail(at + "/node", "node " + std::to_string(sc.node) + " is on both \"" + by_node[sc.node] + "\" and \"" + sc.name + "\"");
    std::string side = "none";
    if (!get_string(c, s, at, "side", side, false)) return false;
    if (side == "right") sc.side = SegmentSide::Right;
    else if (side == "left") sc.side = SegmentSide::Left;
    else if (side != "none") return c.fail(at + "/side", "\"side\" must be right, left or none");
    sc.opensim_body = sc.name;
    if (!get_string(c, s, at, "opensim_body", sc.opensim_body, false)) return false;
    by_name[sc.name] = out.segments.size();
    by_node[sc.node] = sc.name;
    out.segments.push_back(sc);
  }

  if (!root.contains("joints") || !root["joints"].is_array())
    return c.fail("/joints", "\"joints\" must be an array");
  const json& joints = root["joints"];
  std::set<std::string> joint_names;
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const std::string at = "/joints/" + std::to_string(i);
    const json& j = joints[i];
    if (!j.is_object()) return c.fail(at, "a joint must be an object");
    if (!known_keys(j, at, {"name", "type", "kind", "parent", "child", "flexion_window"})) return false;
    JointConfig jc;
    std::string type, kind, parent, child;
    if (!get_string(c, j, at, "name", jc.name) || !get_string(c, j, at, "type", type) ||
        !get_string(c, j, at, "kind", kind) || !get_string(c, j, at, "parent", parent) ||
        !get_string(c, j, at, "child", child))
      return false;
    if (!joint_names.insert(jc.name).second) return c.fail(at + "/name", "joint \"" + jc.name + "\" defined twice");
    if (!parse_joint_type(type, jc.type))
      return c.fail(at + "/type", "unknown joint type \"" + type + "\" (shoulder, elbow, wrist, hip, knee, ankle)");
    if (kind == "hinge") jc.kind = JointKind::Hinge;
    else if (kind == "2dof") jc.kind = JointKind::TwoDof;
    else if (kind == "ball") jc.kind = JointKind::Ball;
    else return c.fail(at + "/kind", "\"kind\" must be hinge, 2dof or ball");
    if ((jc.type == JointType::Shoulder || jc.type == JointType::Hip) && jc.kind != JointKind::Ball)
      return c.fail(at + "/kind", std::string("a ") + to_string(jc.type) + " is a ball joint");
    if (!by_name.count(parent)) return c.fail(at + "/parent", "joint \"" + jc.name + "\": no segment \"" + parent + "\"");
    if (!by_name.count(child)) return c.fail(at + "/child", "joint \"" + jc.name + "\": no segment \"" + child + "\"");
    jc.parent = by_name[parent];
    jc.child = by_name[child];
    if (jc.parent == jc.child) return c.fail(at + "/child", "joint \"" + jc.name + "\": parent and child are the same segment");
    jc.side = out.segments[jc.child].side == SegmentSide::Left ? Side::Left : Side::Right;
    jc.angles = free_angles(jc.type, jc.kind);
    if (j.contains("flexion_window")) {
      const json& w = j["flexion_window"];
      const std::string wat = at + "/flexion_window";
      if (!w.is_object()) return c.fail(wat, "\"flexion_window\" must be an object");
      if (!known_keys(w, wat, {"start_s", "end_s"})) return false;
      for (const char* key : {"start_s", "end_s"})
        if (!w.contains(key) || !w[key].is_number() || w[key].get<double>() < 0.0)
          return c.fail(w.contains(key) ? wat + "/" + key : wat, std::string("\"") + key + "\" must be a number >= 0");
      jc.flexion_start_s = w["start_s"].get<double>();
      jc.flexion_end_s = w["end_s"].get<double>();
      if (!(jc.flexion_end_s > jc.flexion_start_s)) return c.fail(wat + "/end_s", "\"end_s\" must be after \"start_s\"");
      if ((jc.type != JointType::Elbow && jc.type != JointType::Knee) || jc.kind == JointKind::Ball)
        return c.fail(wat, "joint \"" + jc.name + "\": a flexion window needs an elbow or knee of kind hinge or 2dof");
      for (const JointConfig& o : out.joints)
        if (o.functional())
          for (std::size_t s : {o.parent, o.child})
            if (s == jc.parent || s == jc.child)
              return c.fail(wat, "joint \"" + jc.name + "\": segment \"" + out.segments[s].name +
                                     "\" already takes its axis from the flexion window of \"" + o.name + "\"");
    }
    out.joints.push_back(jc);
  }

  if (root.contains("heading")) {
    const json& h = root["heading"];
    if (!h.is_object()) return c.fail("/heading", "\"heading\" must be an object");
    if (!known_keys(h, "/heading", {"segment", "axis"})) return false;
    std::string seg, axis;
    if (!get_string(c, h, "/heading", "segment", seg) || !get_string(c, h, "/heading", "axis", axis)) return false;
    if (!by_name.count(seg)) return c.fail("/heading/segment", "heading: no segment \"" + seg + "\"");
    if (!parse_axis(axis, out.heading_axis)) return c.fail("/heading/axis", "heading axis must be one of +x -x +y -y +z -z");
    out.heading_segment = by_name[seg];
  }
  if (root.contains("calibration")) {
    const json& k = root["calibration"];
    if (!k.is_object()) return c.fail("/calibration", "\"calibration\" must be an object");
    if (!known_keys(k, "/calibration", {"start_s", "still_s"})) return false;
    for (const char* key : {"start_s", "still_s"}) {
      if (!k.contains(key)) continue;
      if (!k[key].is_number() || k[key].get<double>() < 0.0)
        return c.fail(std::string("/calibration/") + key, std::string("\"") + key + "\" must be a number >= 0");
    }
    if (k.contains("start_s")) out.calibration_start_s = k["start_s"].get<double>();
    if (k.contains("still_s")) out.still_s = k["still_s"].get<double>();
    if (!(out.still_s > 0.0)) return c.fail("/calibration/still_s", "\"still_s\" must be > 0");
  }
  return true;
}

bool load_body_config(const std::string& path, BodyConfig& out, std::string& error) {
  std::ifstream f(path);
  if (!f) {
    error = path + ": cannot open";
    return false;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_body_config(ss.str(), path, out, error);
}

}  // namespace marg_body
