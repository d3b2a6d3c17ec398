// gnuplot output for --plot, see plot.hpp.
#include "marg_eval/plot.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

extern char** environ;

namespace marg_eval {
namespace {

bool executable(const std::string& p) { return ::access(p.c_str(), X_OK) == 0; }

// An angle in ±180°: a jump across the wrap becomes a gap (NaN), not a vertical line.
void write_angle(std::FILE* f, float v, float prev) {
  if (!std::isfinite(v) || (std::isfinite(prev) && std::fabs(v - prev) > 180.0f))
    std::fputs(" NaN", f);
  else
    std::fprintf(f, " %.2f", static_cast<double>(v));
}

void write_value(std::FILE* f, float v) {
  if (!std::isfinite(v)) std::fputs(" NaN", f);
  else std::fprintf(f, " %.2f", static_cast<double>(v));
}

bool write_data(const std::string& path, const TrialTrace& tr) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fputs("# t truth_roll truth_pitch truth_yaw", f);
  for (const auto& s : tr.estimates)
    std::fprintf(f, " %s_roll %s_pitch %s_yaw %s_total", s.label.c_str(), s.label.c_str(),
                 s.label.c_str(), s.label.c_str());
  std::fputc('\n', f);
  const float nan = NAN;
  for (std::size_t k = 0; k < tr.t.size(); ++k) {
    std::fprintf(f, "%.3f", tr.t[k]);
    const auto series = [&](const TraceSeries& s, bool with_total) {
      write_angle(f, s.roll[k], k > 0 ? s.roll[k - 1] : nan);
      write_value(f, s.pitch[k]);
      write_angle(f, s.yaw[k], k > 0 ? s.yaw[k - 1] : nan);
      if (with_total) write_value(f, s.total[k]);
    };
    series(tr.truth, false);
    for (const auto& s : tr.estimates) series(s, true);
    std::fputc('\n', f);
  }
  return std::fclose(f) == 0;
}

std::string script(const std::string& data, const std::string& png, const TrialTrace& tr) {
  std::ostringstream gp;
  // noenhanced: an '_' in a trial or filter name prints as itself, not as a subscript.
  gp << "set terminal pngcairo size 1400,1300 font 'Sans,10' noenhanced\n"
     << "set output " << gp_quote(png) << "\n"
     << "set grid\n"
     << "set key outside right top vertical\n"
     << "set lmargin 10\nset rmargin 16\n"
     << "set multiplot layout 4,1 title " << gp_quote(tr.trial + ": orientation (NWU, ZYX Euler) and total error") << "\n";
  const char* names[] = {"roll", "pitch", "yaw"};
  for (int a = 0; a < 3; ++a) {
    if (a == 1) gp << "unset key\n";  // one legend, at the top: the colours are the same below
    gp << "set ylabel '" << names[a] << " [deg]'\n";
    if (a == 1) gp << "set yrange [-90:90]\n";
    else gp << "set yrange [-180:180]\nset ytics 90\n";
    gp << "unset xlabel\n";
    // The truth is drawn last, on top: an estimate shows where it leaves the truth.
    gp << "plot ";
    for (std::size_t s = 0; s < tr.estimates.size(); ++s)
      gp << (s ? "''" : gp_quote(data)) << " using 1:" << 5 + 4 * s + static_cast<std::size_t>(a)
         << " with lines lw 1.2 lt " << s + 1 << " title " << gp_quote(tr.estimates[s].label) << ", ";
    gp << (tr.estimates.empty() ? gp_quote(data) : "''") << " using 1:" << 2 + a
       << " with lines lw 1.5 lc rgb 'black' title 'truth'";
    gp << "\nset ytics autofreq\n";
  }
  // Log scale: a filter that is off by tens of degrees would flatten the others at the floor.
  gp << "set logscale y\nset yrange [0.1:180]\nset ytics (0.1, 0.3, 1, 3, 10, 30, 90, 180)\n"
     << "set ylabel 'total error [deg], RMS per point'\nset xlabel 't [s]'\n";
  gp << "plot ";
  for (std::size_t s = 0; s < tr.estimates.size(); ++s)
    gp << (s ? ", " : "") << (s ? "''" : gp_quote(data)) << " using 1:" << 8 + 4 * s
       << " with lines lw 1.2 lt " << s + 1 << " title " << gp_quote(tr.estimates[s].label);
  gp << "\nunset multiplot\nunset output\n";
  return gp.str();
}

// Runs `binary script`, stdout and stderr into `log`; returns the exit status (-1 on failure
// to start).
int run(const std::string& binary, const std::string& script_path, const std::string& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  std::string a0 = binary, a1 = script_path;
  char* argv[] = {a0.data(), a1.data(), nullptr};
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, binary.c_str(), &fa, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

std::string gp_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "''";
    else out += c;
  }
  return out + "'";
}

bool find_gnuplot(std::string& binary, std::string& error) {
  if (const char* env = std::getenv("MARG_GNUPLOT"); env != nullptr && *env != '\0') {
    if (executable(env)) {
      binary = env;
      return true;
    }
    error = std::string("MARG_GNUPLOT=") + env + " is not an executable";
    return false;
  }
  const char* path = std::getenv("PATH");
  std::string p = path != nullptr ? path : "/usr/bin:/bin";
  std::size_t start = 0;
  for (;;) {
    const auto colon = p.find(':', start);
    const std::string dir = p.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
    const std::string cand = (dir.empty() ? "." : dir) + "/gnuplot";
    if (executable(cand)) {
      binary = cand;
      return true;
    }
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  error = "--plot needs gnuplot, which is not installed: apt-get install gnuplot-nox "
          "(tools/deps.sh lists it), or set MARG_GNUPLOT to a gnuplot binary";
  return false;
}

bool run_gnuplot(const std::string& base, const std::string& script_text, const std::string& output,
                 std::string& error) {
  std::string binary;
  if (!find_gnuplot(binary, error)) return false;
  const std::string gp = base + ".gp", log = base + ".gnuplot.log";
  {
    std::ofstream out(gp);
    out << script_text;
    if (!out) {
      error = gp + ": cannot write the gnuplot script";
      return false;
    }
  }
  const int rc = run(binary, gp, log);
  if (rc != 0) {
    error = output + ": gnuplot (" + binary + " " + gp + ") failed with status " + std::to_string(rc) +
            "; its output is in " + log + ":\n" + slurp(log);
    return false;
  }
  std::remove(gp.c_str());
  std::remove(log.c_str());
  return true;
}

bool plot_trace(const std::string& dir, const TrialTrace& trace, std::string& error) {
  std::string binary;
  if (!find_gnuplot(binary, error)) return false;
  const std::string base = dir + "/" + trace.trial;
  const std::string data = base + ".dat", png = base + ".png";
  if (!write_data(data, trace)) {
    error = data + ": cannot write the plot data";
    return false;
  }
  if (!run_gnuplot(base, script(data, png, trace), png, error)) return false;
  std::remove(data.c_str());
  return true;
}

}  // namespace marg_eval
