// Joint-angle pictures with gnuplot (plots.hpp).
#include "marg_body/plots.hpp"

#include <sstream>

#include "marg_eval/plot.hpp"

namespace marg_body {

bool plot_joints(const BodyConfig& cfg, const std::string& joints_csv, const std::string& dir,
                 std::vector<std::string>& written, std::string& error) {
  using marg_eval::gp_quote;
  written.clear();
  std::size_t col = 2;  // joints.csv: t, then BodyConfig::joint_columns() in order
  for (const JointConfig& j : cfg.joints) {
    const std::vector<std::string> names = angle_names(j.type);
    const std::string png = dir + "/" + j.name + ".png";
    std::ostringstream gp;
    // noenhanced: '_' in a name prints as itself; "nan" cells are missing values (gaps).
    gp << "set terminal pngcairo size 1200,450 font 'Sans,10' noenhanced\n"
       << "set output " << gp_quote(png) << "\n"
       << "set datafile separator ','\nset datafile missing 'nan'\n"
       << "set grid\nset key outside right top vertical\n"
       << "set title " << gp_quote(j.name + " (" + to_string(j.type) + ", " + to_string(j.kind) + ")") << "\n"
       << "set xlabel 't [s]'\nset ylabel 'angle [deg]'\n"
       << "plot ";
    for (std::size_t i = 0; i < j.angles.size(); ++i)
      gp << (i ? ", ''" : gp_quote(joints_csv)) << " skip 1 using 1:" << col + i << " with lines lw 1.2 title "
         << gp_quote(names[j.angles[i]]);
    gp << "\nunset output\n";
    if (!marg_eval::run_gnuplot(dir + "/" + j.name, gp.str(), png, error)) return false;
    written.push_back(png);
    col += j.angles.size();
  }
  return true;
}

}  // namespace marg_body
