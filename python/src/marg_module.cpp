// The Python module `marg`: the filter cores over numpy arrays, the loop in C++.
//   marg.Agof(settings | **kwargs).process(t, gyr, acc, mag[, mag_new]) → quat (N×4 float32),
//   status (N uint8), flags (N uint16), bias (N×3 float32); the same for AgofFixed, Gda, Kf,
//   Fqa (bias None: FQA has no gyro bias). The samples are made from the arrays exactly as the
//   C++ tools make them from a recording (marg_host::SampleConverter), so the numbers are the
//   tools' bit for bit. Settings: keyword arguments with the C++ field names; a bad value
//   raises ValueError with the reason.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "marg/agof.hpp"
#include "marg/agof_fixed.hpp"
#include "marg/fixed_boundary.hpp"
#include "marg/fqa.hpp"
#include "marg/gda.hpp"
#include "marg/kf.hpp"
#include "batch.hpp"
#include "marg_host/metrics.hpp"
#include "marg_host/recording.hpp"

namespace py = pybind11;

namespace {

using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- settings: one table per struct, C++ names, a rule per field ----------------------------

enum class Rule : std::uint8_t { Finite, NonNegative, Positive };

template <typename S>
struct Field {
  const char* name;
  float S::*f = nullptr;
  bool S::*b = nullptr;
  Rule rule = Rule::Finite;
};

template <typename S>
Field<S> real(const char* name, float S::*f, Rule rule) { return Field<S>{name, f, nullptr, rule}; }
template <typename S>
Field<S> flag(const char* name, bool S::*b) { return Field<S>{name, nullptr, b, Rule::Finite}; }

/// An enum field: its name and the text form of each value.
template <typename S>
struct Choice {
  const char* name;
  std::string (*get)(const S&);
  bool (*set)(S&, const std::string&);
  const char* values;
};

template <typename S>
struct Table {
  std::vector<Field<S>> fields;
  std::vector<Choice<S>> choices;
};

const char* rule_text(Rule r) {
  switch (r) {
    case Rule::Finite: return "a finite number";
    case Rule::NonNegative: return "a finite number >= 0";
    case Rule::Positive: return "a finite number > 0";
  }
  return "?";
}

bool obeys(double v, Rule r) {
  if (!std::isfinite(v)) return false;
  if (r == Rule::NonNegative) return v >= 0.0;
  if (r == Rule::Positive) return v > 0.0;
  return true;
}

template <typename S>
std::string valid_names(const Table<S>& t) {
  std::string out;
  for (const auto& c : t.choices) out += (out.empty() ? "" : ", ") + std::string(c.name);
  for (const auto& f : t.fields) out += (out.empty() ? "" : ", ") + std::string(f.name);
  return out;
}

/// Sets one field from a Python value; ValueError with the reason on anything wrong.
template <typename S>
void set_field(const Table<S>& t, const char* type, S& s, const std::string& key, const py::handle& v) {
  for (const auto& c : t.choices) {
    if (key != c.name) continue;
    if (!py::isinstance<py::str>(v) || !c.set(s, v.cast<std::string>()))
      throw py::value_error(std::string(type) + "." + key + ": expected one of " + c.values + ", got " +
                            std::string(py::repr(v)));
    return;
  }
  for (const auto& f : t.fields) {
    if (key != f.name) continue;
    if (f.b != nullptr) {
      if (!py::isinstance<py::bool_>(v) && !(py::isinstance<py::int_>(v) && (v.cast<long>() == 0 || v.cast<long>() == 1)))
        throw py::value_error(std::string(type) + "." + key + ": expected True or False, got " +
                              std::string(py::repr(v)));
      s.*(f.b) = v.cast<bool>();
      return;
    }
    if (py::isinstance<py::bool_>(v) || !(py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v)))
      throw py::value_error(std::string(type) + "." + key + ": expected " + rule_text(f.rule) + ", got " +
                            std::string(py::repr(v)));
    const double x = v.cast<double>();
    if (!obeys(x, f.rule))
      throw py::value_error(std::string(type) + "." + key + ": must be " + rule_text(f.rule) + ", got " +
                            std::string(py::repr(v)));
    const float xf = static_cast<float>(x);
    if (!std::isfinite(xf))
      throw py::value_error(std::string(type) + "." + key + ": " + std::string(py::repr(v)) +
                            " does not fit a float");
    s.*(f.f) = xf;
    return;
  }
  throw py::value_error(std::string(type) + ": unknown setting '" + key + "' (valid: " + valid_names(t) + ")");
}

template <typename S>
void apply_kwargs(const Table<S>& t, const char* type, S& s, const py::kwargs& kw) {
  for (const auto& item : kw) set_field(t, type, s, item.first.cast<std::string>(), item.second);
}

/// Binds settings struct S: XSettings(**kwargs) from the struct's defaults, every field as a
/// checked attribute, presets as static methods, repr listing every field.
template <typename S>
py::class_<S> bind_settings(py::module_& m, const char* type, const Table<S>& table) {
  py::class_<S> c(m, type);
  c.def(py::init([&table, type](const py::kwargs& kw) {
          S s{};
          apply_kwargs(table, type, s, kw);
          return s;
        }),
        "The C++ struct's defaults, then the keyword arguments (C++ field names).");
  for (const auto& ch : table.choices) {
    const std::string key = ch.name;
    c.def_property(
        ch.name, [get = ch.get](const S& s) { return get(s); },
        [&table, type, key](S& s, const py::object& v) { set_field(table, type, s, key, v); });
  }
  for (const auto& f : table.fields) {
    const std::string key = f.name;
    if (f.b != nullptr) {
      c.def_property(
          f.name, [b = f.b](const S& s) { return s.*b; },
          [&table, type, key](S& s, const py::object& v) { set_field(table, type, s, key, v); });
    } else {
      c.def_property(
          f.name, [p = f.f](const S& s) { return static_cast<double>(s.*p); },
          [&table, type, key](S& s, const py::object& v) { set_field(table, type, s, key, v); });
    }
  }
  c.def("replace", [&table, type](const S& s, const py::kwargs& kw) {
    S out = s;
    apply_kwargs(table, type, out, kw);
    return out;
  }, "A copy with the keyword arguments applied.");
  c.def("__repr__", [&table, type](const S& s) {
    const py::object self = py::cast(s);
    std::string out = std::string(type) + "(";
    bool first = true;
    for (const auto& ch : table.choices) {
      out += (first ? "" : ", ") + std::string(ch.name) + "=" + std::string(py::repr(self.attr(ch.name)));
      first = false;
    }
    for (const auto& f : table.fields) {
      out += (first ? "" : ", ") + std::string(f.name) + "=" + std::string(py::repr(self.attr(f.name)));
      first = false;
    }
    return out + ")";
  });
  c.def_property_readonly_static("keys", [&table](const py::object&) {
    std::vector<std::string> k;
    for (const auto& ch : table.choices) k.emplace_back(ch.name);
    for (const auto& f : table.fields) k.emplace_back(f.name);
    return k;
  });
  return c;
}

// A field added to a settings struct must be added to its table here (the sizes catch it).
static_assert(sizeof(marg::AgofSettings) == 164, "AgofSettings changed: update agof_table() in python/src/marg_module.cpp");
static_assert(sizeof(marg::GdaSettings) == 32, "GdaSettings changed: update gda_table() in python/src/marg_module.cpp");
static_assert(sizeof(marg::KfSettings) == 60, "KfSettings changed: update kf_table() in python/src/marg_module.cpp");
static_assert(sizeof(marg::FqaSettings) == 24, "FqaSettings changed: update fqa_table() in python/src/marg_module.cpp");

const Table<marg::AgofSettings>& agof_table() {
  using S = marg::AgofSettings;
  using R = Rule;
  static const Table<S> t{
      {
          real<S>("beta", &S::beta, R::NonNegative),
          real<S>("alpha", &S::alpha, R::NonNegative),
          real<S>("zeta", &S::zeta, R::NonNegative),
          flag<S>("tangent_step", &S::tangent_step),
          flag<S>("normalise_step", &S::normalise_step),
          real<S>("mag_weight", &S::mag_weight, R::NonNegative),
          real<S>("acc_lp_tau_s", &S::acc_lp_tau_s, R::NonNegative),
          real<S>("mag_lp_tau_s", &S::mag_lp_tau_s, R::NonNegative),
          real<S>("rest_gyro_rad_s", &S::rest_gyro_rad_s, R::NonNegative),
          real<S>("rest_max_rate_rad_s", &S::rest_max_rate_rad_s, R::NonNegative),
          real<S>("rest_acc_m_s2", &S::rest_acc_m_s2, R::NonNegative),
          real<S>("rest_time_s", &S::rest_time_s, R::NonNegative),
          real<S>("rest_bias_tau_s", &S::rest_bias_tau_s, R::NonNegative),
          real<S>("gravity_m_s2", &S::gravity_m_s2, R::NonNegative),
          real<S>("acc_gate_m_s2", &S::acc_gate_m_s2, R::Finite),
          real<S>("mag_gate_uT", &S::mag_gate_uT, R::Finite),
          real<S>("mag_dip_gate_rad", &S::mag_dip_gate_rad, R::Finite),
          real<S>("max_reject_s", &S::max_reject_s, R::NonNegative),
          flag<S>("use_stale_mag", &S::use_stale_mag),
          real<S>("startup_s", &S::startup_s, R::NonNegative),
          real<S>("startup_beta", &S::startup_beta, R::NonNegative),
          real<S>("max_dt_s", &S::max_dt_s, R::Positive),
          real<S>("gyro_range_rad_s", &S::gyro_range_rad_s, R::NonNegative),
          real<S>("acc_range_m_s2", &S::acc_range_m_s2, R::NonNegative),
          real<S>("mag_range_uT", &S::mag_range_uT, R::NonNegative),
          real<S>("max_bias_rad_s", &S::max_bias_rad_s, R::NonNegative),
          real<S>("max_gyro_rad_s", &S::max_gyro_rad_s, R::NonNegative),
          real<S>("max_acc_m_s2", &S::max_acc_m_s2, R::NonNegative),
          real<S>("max_mag_uT", &S::max_mag_uT, R::NonNegative),
          real<S>("recover_angle_rad", &S::recover_angle_rad, R::NonNegative),
          real<S>("recover_time_s", &S::recover_time_s, R::NonNegative),
          flag<S>("use_mag", &S::use_mag),
          real<S>("imu_after_s", &S::imu_after_s, R::NonNegative),
          flag<S>("field_window", &S::field_window),
          real<S>("field_consistent_s", &S::field_consistent_s, R::NonNegative),
          real<S>("field_dip_tol_rad", &S::field_dip_tol_rad, R::NonNegative),
          real<S>("heading_beta", &S::heading_beta, R::NonNegative),
          flag<S>("mag_heading_only", &S::mag_heading_only),
          flag<S>("mag_offset", &S::mag_offset),
          flag<S>("mag_rate_gain", &S::mag_rate_gain),
          real<S>("heading_zeta", &S::heading_zeta, R::NonNegative),
          real<S>("mag_catchup", &S::mag_catchup, R::NonNegative),
          real<S>("rested_heading_beta", &S::rested_heading_beta, R::NonNegative),
      },
      {
          Choice<S>{"fusion",
                    [](const S& s) { return std::string(s.fusion == marg::FusionForm::Simplified ? "simplified" : "adaptive"); },
                    [](S& s, const std::string& v) {
                      if (v == "simplified") s.fusion = marg::FusionForm::Simplified;
                      else if (v == "adaptive") s.fusion = marg::FusionForm::AdaptiveWeights;
                      else return false;
                      return true;
                    },
                    "'simplified', 'adaptive'"},
      }};
  return t;
}

const Table<marg::GdaSettings>& gda_table() {
  using S = marg::GdaSettings;
  static const Table<S> t{
      {
          real<S>("beta", &S::beta, Rule::NonNegative),
          real<S>("zeta", &S::zeta, Rule::NonNegative),
          flag<S>("use_stale_mag", &S::use_stale_mag),
          real<S>("max_dt_s", &S::max_dt_s, Rule::Positive),
          real<S>("max_bias_rad_s", &S::max_bias_rad_s, Rule::NonNegative),
          real<S>("max_gyro_rad_s", &S::max_gyro_rad_s, Rule::NonNegative),
          real<S>("max_acc_m_s2", &S::max_acc_m_s2, Rule::NonNegative),
          real<S>("max_mag_uT", &S::max_mag_uT, Rule::NonNegative),
      },
      {
          Choice<S>{"field",
                    [](const S& s) { return std::string(s.field == marg::GdaFieldReference::Paper ? "paper" : "xio"); },
                    [](S& s, const std::string& v) {
                      if (v == "paper") s.field = marg::GdaFieldReference::Paper;
                      else if (v == "xio") s.field = marg::GdaFieldReference::XioHalfLength;
                      else return false;
                      return true;
                    },
                    "'paper', 'xio'"},
          Choice<S>{"init",
                    [](const S& s) { return std::string(s.init == marg::GdaInit::Triad ? "triad" : "broad"); },
                    [](S& s, const std::string& v) {
                      if (v == "triad") s.init = marg::GdaInit::Triad;
                      else if (v == "broad") s.init = marg::GdaInit::BroadExample;
                      else return false;
                      return true;
                    },
                    "'triad', 'broad'"},
      }};
  return t;
}

const Table<marg::KfSettings>& kf_table() {
  using S = marg::KfSettings;
  using R = Rule;
  static const Table<S> t{
      {
          real<S>("gyro_noise_rad_s_sqrt_hz", &S::gyro_noise_rad_s_sqrt_hz, R::Positive),
          real<S>("gyro_bias_rw_rad_s2_sqrt_hz", &S::gyro_bias_rw_rad_s2_sqrt_hz, R::NonNegative),
          real<S>("gyro_scale_error", &S::gyro_scale_error, R::NonNegative),
          real<S>("acc_noise_m_s2", &S::acc_noise_m_s2, R::Positive),
          real<S>("acc_motion_gain", &S::acc_motion_gain, R::NonNegative),
          real<S>("mag_noise_uT", &S::mag_noise_uT, R::Positive),
          real<S>("init_attitude_sigma_rad", &S::init_attitude_sigma_rad, R::Positive),
          real<S>("init_bias_sigma_rad_s", &S::init_bias_sigma_rad_s, R::NonNegative),
          real<S>("gravity_m_s2", &S::gravity_m_s2, R::NonNegative),
          flag<S>("use_stale_mag", &S::use_stale_mag),
          real<S>("max_dt_s", &S::max_dt_s, R::Positive),
          real<S>("max_bias_rad_s", &S::max_bias_rad_s, R::NonNegative),
          real<S>("max_gyro_rad_s", &S::max_gyro_rad_s, R::NonNegative),
          real<S>("max_acc_m_s2", &S::max_acc_m_s2, R::NonNegative),
          real<S>("max_mag_uT", &S::max_mag_uT, R::NonNegative),
      },
      {}};
  return t;
}

const Table<marg::FqaSettings>& fqa_table() {
  using S = marg::FqaSettings;
  static const Table<S> t{
      {
          real<S>("singularity_margin_rad", &S::singularity_margin_rad, Rule::NonNegative),
          flag<S>("use_stale_mag", &S::use_stale_mag),
          real<S>("max_dt_s", &S::max_dt_s, Rule::Positive),
          real<S>("max_gyro_rad_s", &S::max_gyro_rad_s, Rule::NonNegative),
          real<S>("max_acc_m_s2", &S::max_acc_m_s2, Rule::NonNegative),
          real<S>("max_mag_uT", &S::max_mag_uT, Rule::NonNegative),
      },
      {}};
  return t;
}

// ---- batch processing -------------------------------------------------------------------------

/// Checked views of the input arrays.
struct Inputs {
  F64 t, gyr, acc, mag;
  py::array_t<std::int8_t, py::array::c_style | py::array::forcecast> mag_new;
  bool have_mag_new = false;
  py::ssize_t n = 0;
};

Inputs check_inputs(const py::object& t, const py::object& gyr, const py::object& acc, const py::object& mag,
                    const py::object& mag_new) {
  Inputs in;
  in.t = F64::ensure(t);
  in.gyr = F64::ensure(gyr);
  in.acc = F64::ensure(acc);
  in.mag = F64::ensure(mag);
  if (!in.t || !in.gyr || !in.acc || !in.mag) throw py::value_error("process: t, gyr, acc, mag must be numeric arrays");
  if (in.t.ndim() != 1) throw py::value_error("process: t must have shape (N,), got ndim " + std::to_string(in.t.ndim()));
  in.n = in.t.shape(0);
  const auto n3 = [&](const F64& a, const char* what) {
    if (a.ndim() != 2 || a.shape(0) != in.n || a.shape(1) != 3)
      throw py::value_error(std::string("process: ") + what + " must have shape (N, 3) with N = len(t) = " +
                            std::to_string(in.n));
  };
  n3(in.gyr, "gyr");
  n3(in.acc, "acc");
  n3(in.mag, "mag");
  if (!mag_new.is_none()) {
    in.mag_new = py::array_t<std::int8_t, py::array::c_style | py::array::forcecast>::ensure(mag_new);
    if (!in.mag_new || in.mag_new.ndim() != 1 || in.mag_new.shape(0) != in.n)
      throw py::value_error("process: mag_new must have shape (N,) (1 fresh, 0 repeated, -1 unknown)");
    in.have_mag_new = true;
  }
  const double* tp = in.t.data();
  for (py::ssize_t i = 0; i < in.n; ++i)
    if (!std::isfinite(tp[i]))
      throw py::value_error("process: t[" + std::to_string(i) + "] is not finite");
  return in;
}

/// A core with the sample converter's state, so process() called chunk by chunk gives what
/// one call over the whole series gives.
template <typename Core, typename Settings>
class Runner {
 public:
  explicit Runner(const Settings& s) : settings_(s), core_(s) {}
  const Settings& settings() const { return settings_; }
  void reset() {
    core_.reset();
    conv_ = marg_host::SampleConverter{};
  }

  py::object process(const py::object& t, const py::object& gyr, const py::object& acc, const py::object& mag,
                     const py::object& mag_new) {
    const Inputs in = check_inputs(t, gyr, acc, mag, mag_new);
    const py::ssize_t n = in.n;
    py::array_t<float> quat({n, py::ssize_t{4}});
    py::array_t<std::uint8_t> status(n);
    py::array_t<std::uint16_t> flags(n);
    py::object bias = py::none();
    marg_py::BatchOut out{quat.mutable_data(), status.mutable_data(), flags.mutable_data(), nullptr};
    if constexpr (Core::kHasBias) {
      py::array_t<float> b({n, py::ssize_t{3}});
      out.bias = b.mutable_data();
      bias = std::move(b);
    }
    const marg_py::BatchIn bin{in.t.data(), in.gyr.data(), in.acc.data(), in.mag.data(),
                               in.have_mag_new ? in.mag_new.data() : nullptr};
    {
      py::gil_scoped_release unlocked;
      marg_py::run_batch(core_, conv_, static_cast<std::size_t>(n), bin, out);
    }
    py::object ns = py::module_::import("types").attr("SimpleNamespace");
    return ns(py::arg("quat") = quat, py::arg("status") = status, py::arg("flags") = flags, py::arg("bias") = bias);
  }

 private:
  Settings settings_;
  Core core_;
  marg_host::SampleConverter conv_;
};

const char* kProcessDoc =
    "process(t, gyr, acc, mag, mag_new=None) -> namespace(quat, status, flags, bias)\n"
    "t: (N,) seconds; gyr (N,3) rad/s; acc (N,3) m/s^2; mag (N,3) uT, sensor frame.\n"
    "mag_new: (N,) 1 fresh / 0 repeated / -1 unknown (then: fresh when the value changed).\n"
    "quat: (N,4) float32 [w,x,y,z] sensor->earth NWU, NaN before the filter initialised;\n"
    "status: (N,) uint8 marg.UpdateStatus codes; flags: (N,) uint16 marg::flag bits;\n"
    "bias: (N,3) float32 gyro bias estimate in rad/s (None for FQA).\n"
    "The state carries over between calls (reset() starts again).";

template <typename Core, typename Settings, typename Check>
void bind_filter(py::module_& m, const char* name, const char* doc, const Table<Settings>& table,
                 const char* settings_type, Settings (*preset)(), Check check) {
  using R = Runner<Core, Settings>;
  py::class_<R>(m, name, doc)
      .def(py::init([=, &table](const py::object& settings, const py::kwargs& kw) {
             Settings s = settings.is_none() ? preset() : settings.cast<Settings>();
             apply_kwargs(table, settings_type, s, kw);
             check(s);
             return new R(s);
           }),
           py::arg("settings") = py::none(),
           "settings: a settings object (default: the C++ constructor's preset); keyword arguments "
           "(C++ field names) are applied on top.")
      .def("process", &R::process, py::arg("t"), py::arg("gyr"), py::arg("acc"), py::arg("mag"),
           py::arg("mag_new") = py::none(), kProcessDoc)
      .def("reset", &R::reset)
      .def_property_readonly("settings", &R::settings);
}

// ---- recordings and the metric ----------------------------------------------------------------

py::object read_recording(const std::string& path) {
  marg_host::Recording rec;
  marg_host::ReadError err;
  bool ok;
  {
    py::gil_scoped_release unlocked;
    ok = marg_host::load_recording(path, rec, err);
  }
  if (!ok) {
    if (err.line == 0) {
      PyErr_SetString(PyExc_OSError, err.str().c_str());
      throw py::error_already_set();
    }
    throw py::value_error(err.str());
  }
  const auto n = static_cast<py::ssize_t>(rec.rows.size());
  py::array_t<double> t(n), gyr({n, py::ssize_t{3}}), acc({n, py::ssize_t{3}}), mag({n, py::ssize_t{3}}),
      truth({n, py::ssize_t{4}});
  py::array_t<bool> movement(n), counted(n);
  py::array_t<std::int8_t> mag_new(n);
  double* tp = t.mutable_data();
  double* g = gyr.mutable_data();
  double* a = acc.mutable_data();
  double* mm = mag.mutable_data();
  double* q = truth.mutable_data();
  bool* mv = movement.mutable_data();
  bool* ct = counted.mutable_data();
  std::int8_t* mn = mag_new.mutable_data();
  for (py::ssize_t i = 0; i < n; ++i) {
    const auto& r = rec.rows[static_cast<std::size_t>(i)];
    tp[i] = r.t_s;
    for (int k = 0; k < 3; ++k) {
      g[3 * i + k] = r.gyr[k];
      a[3 * i + k] = r.acc[k];
      mm[3 * i + k] = r.mag[k];
    }
    const marg_host::Quatd qn = marg_host::truth_nwu(rec, static_cast<std::size_t>(i));
    for (int k = 0; k < 4; ++k) q[4 * i + k] = qn[k];
    mv[i] = r.movement;
    ct[i] = marg_host::counts(rec, static_cast<std::size_t>(i));
    mn[i] = static_cast<std::int8_t>(r.mag_new);
  }
  py::object ns = py::module_::import("types").attr("SimpleNamespace");
  return ns(py::arg("path") = rec.path, py::arg("name") = rec.name, py::arg("t") = t, py::arg("gyr") = gyr,
            py::arg("acc") = acc, py::arg("mag") = mag, py::arg("mag_new") = mag_new,
            py::arg("truth") = rec.has_truth ? py::object(truth) : py::object(py::none()),
            py::arg("movement") = movement, py::arg("counted") = counted);
}

/// Quaternion arrays as (N,4) float64, checked.
F64 quat_array(const py::object& o, const char* what, py::ssize_t n_expected) {
  F64 a = F64::ensure(o);
  if (!a || a.ndim() != 2 || a.shape(1) != 4 || (n_expected >= 0 && a.shape(0) != n_expected))
    throw py::value_error(std::string(what) + " must have shape (N, 4)" +
                          (n_expected >= 0 ? " with N = " + std::to_string(n_expected) : std::string()));
  return a;
}

py::dict broad_score(const py::object& est_o, const py::object& truth_o, const py::object& counted_o) {
  const F64 est = quat_array(est_o, "broad_score: est", -1);
  const py::ssize_t n = est.shape(0);
  const F64 truth = quat_array(truth_o, "broad_score: truth", n);
  py::array_t<bool, py::array::c_style | py::array::forcecast> counted;
  if (!counted_o.is_none()) {
    counted = py::array_t<bool, py::array::c_style | py::array::forcecast>::ensure(counted_o);
    if (!counted || counted.ndim() != 1 || counted.shape(0) != n)
      throw py::value_error("broad_score: counted must have shape (N,) with N = " + std::to_string(n));
  }
  marg_host::ErrorAccumulator acc;
  std::size_t n_counted = 0;
  const double* e = est.data();
  const double* r = truth.data();
  const bool* c = counted ? counted.data() : nullptr;
  for (py::ssize_t i = 0; i < n; ++i) {
    const marg_host::Quatd qr(r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]);
    const bool counts = c != nullptr ? c[i] : qr.allFinite();
    if (!counts) continue;
    ++n_counted;
    const marg_host::Quatd qe(e[4 * i], e[4 * i + 1], e[4 * i + 2], e[4 * i + 3]);
    if (!qe.allFinite()) continue;
    acc.add(marg_host::sample_error(qe, qr));
  }
  const marg_host::SampleError rms = acc.rms();
  py::dict out;
  out["total"] = rms.total;
  out["heading"] = rms.heading;
  out["inclination"] = rms.inclination;
  out["roll"] = rms.roll;
  out["pitch"] = rms.pitch;
  out["yaw"] = rms.yaw;
  out["n_scored"] = acc.count();
  out["n_counted"] = n_counted;
  return out;
}

py::dict sample_errors(const py::object& est_o, const py::object& truth_o) {
  const F64 est = quat_array(est_o, "sample_errors: est", -1);
  const py::ssize_t n = est.shape(0);
  const F64 truth = quat_array(truth_o, "sample_errors: truth", n);
  const char* names[6] = {"total", "heading", "inclination", "roll", "pitch", "yaw"};
  std::vector<py::array_t<double>> cols;
  for (int k = 0; k < 6; ++k) cols.emplace_back(n);
  std::vector<double*> p;
  for (auto& col : cols) p.push_back(col.mutable_data());
  const double* e = est.data();
  const double* r = truth.data();
  for (py::ssize_t i = 0; i < n; ++i) {
    const marg_host::Quatd qe(e[4 * i], e[4 * i + 1], e[4 * i + 2], e[4 * i + 3]);
    const marg_host::Quatd qr(r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]);
    if (!qe.allFinite() || !qr.allFinite()) {
      for (int k = 0; k < 6; ++k) p[k][i] = kNaN;
      continue;
    }
    const marg_host::SampleError s = marg_host::sample_error(qe, qr);
    const double v[6] = {s.total, s.heading, s.inclination, s.roll, s.pitch, s.yaw};
    for (int k = 0; k < 6; ++k) p[k][i] = v[k];
  }
  py::dict out;
  for (int k = 0; k < 6; ++k) out[names[k]] = cols[k];
  return out;
}

}  // namespace

PYBIND11_MODULE(marg, m) {
  m.doc() = "MARG orientation filters (AGOF float and fixed-point, GDA, KF, FQA), the recording "
            "reader and BROAD's error metric, over numpy arrays with the loop in C++.";

  py::enum_<marg::UpdateStatus>(m, "UpdateStatus")
      .value("Ok", marg::UpdateStatus::Ok)
      .value("Initialised", marg::UpdateStatus::Initialised)
      .value("WaitingForInit", marg::UpdateStatus::WaitingForInit)
      .value("BadTime", marg::UpdateStatus::BadTime)
      .value("BadGyro", marg::UpdateStatus::BadGyro);

  bind_settings(m, "AgofSettings", agof_table())
      .def_static("paper", &marg::AgofSettings::paper)
      .def_static("product_default", &marg::AgofSettings::product_default)
      .def_static("product_default_fixed", &marg::AgofSettings::product_default_fixed);
  bind_settings(m, "GdaSettings", gda_table())
      .def_static("paper", &marg::GdaSettings::paper)
      .def_static("xio", &marg::GdaSettings::xio);
  bind_settings(m, "KfSettings", kf_table())
      .def_static("typical_mems", &marg::KfSettings::typical_mems)
      .def_static("datasheet", &marg::KfSettings::datasheet);
  bind_settings(m, "FqaSettings", fqa_table()).def_static("paper", &marg::FqaSettings::paper);

  const auto any = [](const auto&) {};
  bind_filter<marg_py::AgofCore, marg::AgofSettings>(m, "Agof", "AGOF, float core (marg::Agof)", agof_table(),
                                            "AgofSettings", &marg::AgofSettings::product_default, any);
  bind_filter<marg_py::AgofFixedCore, marg::AgofSettings>(
      m, "AgofFixed", "AGOF, fixed-point core (marg::AgofFixed via marg::to_fixed); default: "
      "AgofSettings.product_default_fixed() (the default without the float-only online hard-iron estimate)",
      agof_table(), "AgofSettings",
      &marg::AgofSettings::product_default_fixed, [](const marg::AgofSettings& s) {
        const std::uint16_t u = marg::to_fixed(s).unsupported;
        if (u == 0) return;
        std::string why;
        const auto add = [&](std::uint16_t bit, const char* text) {
          if ((u & bit) != 0) why += (why.empty() ? "" : "; ") + std::string(text);
        };
        add(marg::unsupported::kAdaptiveWeights, "fusion='adaptive'");
        add(marg::unsupported::kUnnormalisedStep, "normalise_step=False");
        add(marg::unsupported::kMagWeight, "mag_weight != 1");
        add(marg::unsupported::kMagLowPass, "mag_lp_tau_s > 0");
        add(marg::unsupported::kDipGate, "mag_dip_gate_rad > 0");
        add(marg::unsupported::kOutOfRange, "a value outside the fixed-point formats (e.g. max_dt_s > 1)");
        throw py::value_error("AgofFixed: not supported by the fixed-point core: " + why);
      });
  bind_filter<marg_py::GdaCore, marg::GdaSettings>(m, "Gda", "GDA, Madgwick's MARG filter (marg::Gda)", gda_table(),
                                          "GdaSettings", &marg::GdaSettings::paper, any);
  bind_filter<marg_py::KfCore, marg::KfSettings>(m, "Kf", "KF, multiplicative EKF (marg::Kf)", kf_table(), "KfSettings",
                                        &marg::KfSettings::typical_mems, any);
  bind_filter<marg_py::FqaCore, marg::FqaSettings>(m, "Fqa", "FQA, factored quaternion algorithm (marg::Fqa)", fqa_table(),
                                          "FqaSettings", &marg::FqaSettings::paper, any);

  m.def("read_recording", &read_recording, py::arg("path"),
        "Reads a recording (docs/recording-format.md, plain or gzip'd) into a namespace of arrays: "
        "t (N,), gyr/acc/mag (N,3), mag_new (N,) int8 (-1: no column), truth (N,4) sensor->NWU "
        "(NaN where missing; None without truth), movement (N,) bool, counted (N,) bool (scored by "
        "the metric). A malformed file raises ValueError 'file:line: message'; an unreadable one OSError.");
  m.def("broad_score", &broad_score, py::arg("est"), py::arg("truth"), py::arg("counted") = py::none(),
        "BROAD's metric as marg-eval computes it: RMS over the counted samples (default: where the "
        "truth is finite) of the total/heading/inclination and roll/pitch/yaw errors in degrees; "
        "samples without an estimate (NaN) are left out (n_scored < n_counted).");
  m.def("sample_errors", &sample_errors, py::arg("est"), py::arg("truth"),
        "Per-sample errors in degrees (total, heading, inclination, roll, pitch, yaw), NaN where "
        "either quaternion is missing.");
}
