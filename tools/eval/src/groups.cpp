// Trial groups, see groups.hpp.
#include "marg_eval/groups.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>

namespace marg_eval {
namespace {

struct Rule {
  const char* key;  // substring of the trial name
  const char* group;
};

// BROAD's classes in the dataset's order (Laidig et al. 2021, Table 2).
constexpr Rule kBroad[] = {
    {"slow_rotation", "slow rotation"},       {"fast_rotation", "fast rotation"},
    {"slow_translation", "slow translation"}, {"fast_translation", "fast translation"},
    {"combined", "combined"},                 {"tapping", "tapping and vibration"},
    {"vibration", "tapping and vibration"},   {"stationary_magnet", "stationary magnet"},
    {"attached_magnet", "attached magnet"},
};

// TYREX's motions (Michel et al. 2018), file-name spelling → group.
constexpr Rule kTyrex[] = {
    {"Texting", "texting"},           {"AR", "AR"},
    {"Phoning", "phoning"},           {"FrontPocket", "front pocket"},
    {"BackPocket", "back pocket"},    {"Swinging", "swinging"},
    {"RunningPocket", "running, pocket"}, {"RunningHand", "running, hand"},
};

bool broad_name(const std::string& t) {
  return t.size() > 3 && std::isdigit(static_cast<unsigned char>(t[0])) &&
         std::isdigit(static_cast<unsigned char>(t[1])) && t[2] == '_' &&
         (t.compare(3, 11, "undisturbed") == 0 || t.compare(3, 9, "disturbed") == 0);
}

std::vector<std::string> tokens(const std::string& t) {
  std::vector<std::string> out;
  std::size_t p = 0;
  for (;;) {
    const auto u = t.find('_', p);
    out.push_back(t.substr(p, u == std::string::npos ? std::string::npos : u - p));
    if (u == std::string::npos) return out;
    p = u + 1;
  }
}

// <User>_<Device>_<Dist|NoDist>_<Motion>
bool tyrex_name(const std::string& t) {
  const auto k = tokens(t);
  return k.size() == 4 && (k[2] == "Dist" || k[2] == "NoDist");
}

// Case-insensitive match of TYREX's motion token (one folder spells "Backpocket").
bool same_word(const std::string& a, const char* b) {
  const std::string bs(b);
  return a.size() == bs.size() && std::equal(a.begin(), a.end(), bs.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

}  // namespace

Dataset dataset_of(const std::string& trial) {
  if (broad_name(trial)) return Dataset::Broad;
  if (tyrex_name(trial)) return Dataset::Tyrex;
  return Dataset::Other;
}

const char* dataset_name(Dataset d) {
  switch (d) {
    case Dataset::Broad: return "BROAD";
    case Dataset::Tyrex: return "TYREX";
    case Dataset::Other: break;
  }
  return "other";
}

std::string group_of(const std::string& trial) {
  switch (dataset_of(trial)) {
    case Dataset::Broad:
      for (const auto& r : kBroad)
        if (trial.find(r.key) != std::string::npos) return r.group;
      break;
    case Dataset::Tyrex: {
      const std::string motion = tokens(trial)[3];
      for (const auto& r : kTyrex)
        if (same_word(motion, r.key)) return r.group;
      return motion;
    }
    case Dataset::Other: break;
  }
  return trial;
}

bool is_disturbed(const std::string& trial) {
  switch (dataset_of(trial)) {
    case Dataset::Broad: return trial.compare(3, 9, "disturbed") == 0;
    case Dataset::Tyrex: return tokens(trial)[2] == "Dist";
    case Dataset::Other: break;
  }
  return std::atoi(trial.c_str()) >= 24;  // BROAD's numbering without its names
}

std::vector<TrialGroup> group_trials(const std::vector<std::string>& trials) {
  std::vector<std::string> order;
  for (const auto& r : kBroad) order.push_back(r.group);
  for (const auto& r : kTyrex) order.push_back(r.group);
  std::vector<TrialGroup> out;
  const auto add = [&](const std::string& g, const std::string& t) {
    for (auto& x : out)
      if (x.name == g) {
        x.trials.push_back(t);
        return;
      }
    out.push_back({g, {t}});
  };
  for (const auto& t : trials) add(group_of(t), t);
  const auto rank = [&](const TrialGroup& g) {
    const auto it = std::find(order.begin(), order.end(), g.name);
    return it == order.end() ? order.size() : static_cast<std::size_t>(it - order.begin());
  };
  std::stable_sort(out.begin(), out.end(),
                   [&](const TrialGroup& a, const TrialGroup& b) { return rank(a) < rank(b); });
  return out;
}

}  // namespace marg_eval
