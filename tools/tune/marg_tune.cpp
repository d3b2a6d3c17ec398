// marg-tune: the tuning procedure behind AgofSettings::product_default(), and its honest
// (cross-validated) score. Writes markdown (docs/agof-tuning.md is built from it).
//
//   marg-tune cv [--filter START] [--set k=v ...] --grid key=v1,v2,... [...]
//                [--sweeps N] [--jobs N] [--default NAME] DIR...
//       The procedure: coordinate descent from START's settings (default agof-paper, so the
//       product default's own values are not the starting point) over the grids, minimising
//       the training objective (below). Run once on every trial (the product default: its
//       score there is in-sample), once per group with that group left out (the group's score
//       is then cross-validated), and once per dataset alone, scored on the other dataset
//       (cross-dataset). Every trial and group mean, side by side, with VQF's values.
//       --default NAME: the registered filter whose settings must equal the procedure's
//       output (default agof, i.e. AgofSettings::product_default()); the report says whether
//       they do.
//       --ablate NAME:key=value,...: a method change to report per group; the settings switch
//       it off in each fold's chosen settings, scored where that fold is scored.
//   marg-tune sensitivity [--filter NAME] [--set k=v ...] --grid key=v1,v2,... [...] DIR...
//       every grid key varied alone around the filter's settings; mean total RMSE per dataset.
//
// DIR: a dataset folder (BROAD, TYREX: groups.hpp), or recordings. Objective of a training
// set: the mean over its datasets of (the dataset's mean total RMSE over the training trials ÷
// VQF's mean over the same trials, from DIR/reference_vqf.csv; 1 where absent), so each
// dataset weighs the same whatever its typical error. Deterministic: each (settings, trial)
// run is independent and cached, so threads change the time, not the numbers.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "marg_eval/evaluate.hpp"
#include "marg_eval/filters.hpp"
#include "marg_eval/groups.hpp"

namespace {

using marg_eval::Dataset;

struct Grid {
  std::string key;
  std::vector<std::string> values;
};

struct Setting {
  std::string key, value;
};
using Settings = std::vector<Setting>;

struct TrialInfo {
  std::string name, group;
  Dataset dataset = Dataset::Other;
  double vqf = std::nan("");  ///< VQF's published total RMSE, NaN when unknown
};

std::vector<marg_eval::Trial> g_trials;
std::vector<TrialInfo> g_info;
std::string g_filter = "agof-paper";
Settings g_base;
unsigned g_jobs = 2;
std::size_t g_runs = 0;  ///< filter runs done (each: one settings vector on one trial)

int usage() {
  std::fprintf(stderr,
               "usage: marg-tune cv|sensitivity [--filter NAME] [--set key=value ...]\n"
               "                 --grid key=v1,v2,... [--grid ...] [--sweeps N] [--jobs N]\n"
               "                 [--default NAME] [--ablate NAME:key=value[,key=value]]...\n"
               "                 [--cache FILE:TAG]   (reuse and add the scores of runs on the same core)\n"
               "                 DIR_OR_FILES...\n");
  return 2;
}

std::string describe(const Settings& sets) {
  std::string s;
  for (const auto& x : sets) s += (s.empty() ? "" : " ") + x.key + "=" + x.value;
  return s.empty() ? "(preset)" : s;
}

Settings with(Settings sets, const std::string& key, const std::string& value) {
  for (auto& s : sets)
    if (s.key == key) {
      s.value = value;
      return sets;
    }
  sets.push_back({key, value});
  return sets;
}

std::unique_ptr<marg_eval::FilterConfig> make_config(const std::string& filter, const Settings& sets) {
  std::string err;
  auto cfg = marg_eval::make_filter_config(filter, err);
  if (!cfg) {
    std::fprintf(stderr, "marg-tune: %s\n", err.c_str());
    std::exit(2);
  }
  for (const auto& s : sets)
    if (!cfg->set(s.key, s.value, err)) {
      std::fprintf(stderr, "marg-tune: %s\n", err.c_str());
      std::exit(2);
    }
  return cfg;
}

// ---- evaluation with a cache --------------------------------------------------------------

/// Per-trial total RMSE of a settings vector (NaN: not run yet), keyed by the filter's full
/// settings string (so two ways of writing the same settings share one entry).
std::map<std::string, std::vector<double>> g_cache;
/// Scores read from a --cache file: (settings string, trial name) → total RMSE. A run taken
/// from it counts as a run, so the report is the same with or without the file.
std::map<std::pair<std::string, std::string>, double> g_disk;
std::string g_cache_path, g_cache_tag;

/// The file holds one line per (settings, trial): tag, settings string, trial name and score
/// (%.17g: read back exactly), tab-separated. Lines with another tag (another core) are ignored.
void load_cache() {
  std::ifstream in(g_cache_path);
  std::string line;
  while (std::getline(in, line)) {
    const auto a = line.find('\t'), b = line.find('\t', a + 1), c = line.find('\t', b + 1);
    if (a == std::string::npos || b == std::string::npos || c == std::string::npos) continue;
    if (line.substr(0, a) != g_cache_tag) continue;
    g_disk[{line.substr(a + 1, b - a - 1), line.substr(b + 1, c - b - 1)}] = std::strtod(line.c_str() + c + 1, nullptr);
  }
}

void save_cache() {
  for (const auto& [key, v] : g_cache)
    for (std::size_t t = 0; t < v.size(); ++t)
      if (!std::isnan(v[t])) g_disk[{key, g_info[t].name}] = v[t];
  std::ofstream out(g_cache_path + ".tmp");
  for (const auto& [k, v] : g_disk) {
    char num[40];
    std::snprintf(num, sizeof num, "%.17g", v);
    out << g_cache_tag << '\t' << k.first << '\t' << k.second << '\t' << num << '\n';
  }
  out.close();
  if (out) std::rename((g_cache_path + ".tmp").c_str(), g_cache_path.c_str());
}

std::string cache_key(const Settings& sets) { return make_config(g_filter, sets)->settings_string(); }

/// A settings vector and the trials it must be scored on.
struct Job {
  Settings sets;
  const std::vector<std::size_t>* trials;  ///< nullptr: every trial
};

/// Runs what the cache lacks for every job, on g_jobs threads; each task is one
/// (settings, trial) run.
void evaluate(const std::vector<Job>& jobs) {
  std::map<std::string, std::unique_ptr<marg_eval::FilterConfig>> cfgs;
  std::set<std::pair<std::string, std::size_t>> want;
  std::vector<std::pair<const marg_eval::FilterConfig*, std::size_t>> tasks;
  std::vector<std::vector<double>*> slot;
  for (const auto& j : jobs) {
    auto cfg = make_config(g_filter, j.sets);
    const std::string key = cfg->settings_string();
    auto& cached = g_cache[key];
    if (cached.empty()) cached.assign(g_trials.size(), std::nan(""));
    if (!cfgs.count(key)) cfgs[key] = std::move(cfg);
    const auto add = [&](std::size_t t) {
      if (std::isnan(cached[t]) && !g_disk.empty()) {
        const auto it = g_disk.find({key, g_info[t].name});
        if (it != g_disk.end()) {
          cached[t] = it->second;
          ++g_runs;
        }
      }
      if (std::isnan(cached[t]) && want.insert({key, t}).second) {
        tasks.emplace_back(cfgs[key].get(), t);
        slot.push_back(&cached);
      }
    };
    if (j.trials == nullptr) {
      for (std::size_t t = 0; t < g_trials.size(); ++t) add(t);
    } else {
      for (auto t : *j.trials) add(t);
    }
  }
  if (tasks.empty()) return;
  std::vector<double> out(tasks.size());
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    for (std::size_t k; (k = next.fetch_add(1)) < tasks.size();) {
      const auto& [cfg, t] = tasks[k];
      out[k] = marg_eval::score_estimates(g_trials[t], marg_eval::run_filter(g_trials[t], *cfg)).rms.total;
    }
  };
  std::vector<std::thread> pool;
  for (unsigned j = 1; j < g_jobs; ++j) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  for (std::size_t k = 0; k < tasks.size(); ++k) (*slot[k])[tasks[k].second] = out[k];
  g_runs += tasks.size();
}

/// The per-trial scores of `sets`, run on every trial (`on`: at least those trials).
const std::vector<double>& scores(const Settings& sets, const std::vector<std::size_t>* on = nullptr) {
  evaluate({{sets, on}});
  return g_cache.at(cache_key(sets));
}

double mean_over(const std::vector<double>& v, const std::vector<std::size_t>& idx) {
  if (idx.empty()) return std::nan("");
  double s = 0;
  for (auto i : idx) s += v[i];
  return s / static_cast<double>(idx.size());
}

/// The training objective (see the file comment).
double objective(const std::vector<double>& sc, const std::vector<std::size_t>& train) {
  std::map<Dataset, std::vector<std::size_t>> by_ds;
  for (auto i : train) by_ds[g_info[i].dataset].push_back(i);
  double j = 0;
  for (const auto& [ds, idx] : by_ds) {
    double vqf = 0;
    for (auto i : idx) vqf += g_info[i].vqf;
    vqf /= static_cast<double>(idx.size());
    j += mean_over(sc, idx) / (std::isfinite(vqf) && vqf > 0 ? vqf : 1.0);
  }
  return j / static_cast<double>(by_ds.size());
}

// ---- coordinate descent, all folds in lock step ------------------------------------------

struct Fold {
  std::string name;                 ///< what was left out / what it was tuned on
  std::vector<std::size_t> train;   ///< trial indices
  Settings sets;                    ///< current point
  bool done = false;
};

/// Runs every fold's descent; at each (sweep, key) step the candidates of all folds are
/// evaluated together (most folds share them), then each fold takes its best value: the
/// lowest objective in grid order, if it beats the current point by more than 1e-6.
void descend(std::vector<Fold>& folds, const std::vector<Grid>& grids, int max_sweeps) {
  for (auto& f : folds) f.sets = g_base;
  for (int sweep = 0; sweep < max_sweeps; ++sweep) {
    std::vector<bool> changed(folds.size(), false);
    for (const auto& g : grids) {
      std::vector<Job> batch;
      for (const auto& f : folds) {
        if (f.done) continue;
        batch.push_back({f.sets, &f.train});
        for (const auto& v : g.values) batch.push_back({with(f.sets, g.key, v), &f.train});
      }
      evaluate(batch);
      std::fprintf(stderr, "marg-tune: sweep %d, %s: %zu filter runs so far\n", sweep + 1, g.key.c_str(), g_runs);
      for (std::size_t k = 0; k < folds.size(); ++k) {
        Fold& f = folds[k];
        if (f.done) continue;
        double best = objective(scores(f.sets, &f.train), f.train);
        Settings best_sets = f.sets;
        for (const auto& v : g.values) {
          auto cand = with(f.sets, g.key, v);
          const double j = objective(scores(cand, &f.train), f.train);
          if (j < best - 1e-6) {
            best = j;
            best_sets = cand;
          }
        }
        if (cache_key(best_sets) != cache_key(f.sets)) changed[k] = true;
        f.sets = best_sets;
      }
    }
    for (std::size_t k = 0; k < folds.size(); ++k)
      if (!changed[k]) folds[k].done = true;
    std::fprintf(stderr, "marg-tune: sweep %d done, %zu filter runs so far\n", sweep + 1, g_runs);
  }
}

// ---- loading ------------------------------------------------------------------------------

/// VQF's published total per trial from DIR/reference_vqf.csv (column 2:
/// vqf9d_default_total_deg), if the file is there.
void read_vqf(const std::string& dir, std::map<std::string, double>& out) {
  std::ifstream in(dir + "/reference_vqf.csv");
  std::string line;
  if (!std::getline(in, line) || line.rfind("trial,vqf9d_default_total_deg,", 0) != 0) return;
  while (std::getline(in, line)) {
    const auto c = line.find(',');
    if (c == std::string::npos) continue;
    out[line.substr(0, c)] = std::atof(line.c_str() + c + 1);
  }
}

bool load(const std::vector<std::string>& inputs) {
  std::vector<std::string> files, notes;
  std::string err;
  if (!marg_eval::expand_inputs(inputs, files, notes, err)) {
    std::fprintf(stderr, "marg-tune: %s\n", err.c_str());
    return false;
  }
  std::map<std::string, double> vqf;
  for (const auto& in : inputs) read_vqf(in, vqf);
  g_trials.resize(files.size());
  std::atomic<std::size_t> next{0};
  std::vector<std::string> errors(files.size());
  const auto work = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < files.size();)
      if (marg_eval::load_trial(files[i], g_trials[i], errors[i])) g_trials[i].rec.rows.clear();  // not needed
  };
  std::vector<std::thread> pool;
  for (unsigned j = 1; j < g_jobs; ++j) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  for (const auto& e : errors)
    if (!e.empty()) {
      std::fprintf(stderr, "marg-tune: %s\n", e.c_str());
      return false;
    }
  for (const auto& t : g_trials) {
    TrialInfo info;
    info.name = t.rec.name;
    info.group = marg_eval::group_of(info.name);
    info.dataset = marg_eval::dataset_of(info.name);
    const auto it = vqf.find(info.name);
    if (it != vqf.end()) info.vqf = it->second;
    g_info.push_back(info);
  }
  return true;
}

// ---- output -------------------------------------------------------------------------------

std::string f3(double v) {
  if (!std::isfinite(v)) return "–";
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

std::string f2(double v) {
  if (!std::isfinite(v)) return "–";
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

std::vector<Dataset> datasets_present() {
  std::vector<Dataset> out;
  for (const auto& i : g_info)
    if (std::find(out.begin(), out.end(), i.dataset) == out.end()) out.push_back(i.dataset);
  return out;
}

std::vector<std::size_t> indices_of(Dataset d) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < g_info.size(); ++i)
    if (g_info[i].dataset == d) out.push_back(i);
  return out;
}

std::vector<std::size_t> all_indices() {
  std::vector<std::size_t> out(g_info.size());
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = i;
  return out;
}

/// "key=a (procedure: b), ..." for the keys whose values differ between two settings strings.
std::string differing_keys(const std::string& ours, const std::string& procedure) {
  const auto split = [](const std::string& s) {
    std::map<std::string, std::string> m;
    std::size_t p = 0;
    while (p < s.size()) {
      auto e = s.find(' ', p);
      if (e == std::string::npos) e = s.size();
      const std::string kv = s.substr(p, e - p);
      const auto eq = kv.find('=');
      if (eq != std::string::npos) m[kv.substr(0, eq)] = kv.substr(eq + 1);
      p = e + 1;
    }
    return m;
  };
  const auto a = split(ours), b = split(procedure);
  std::string out;
  for (const auto& [k, v] : a) {
    const auto it = b.find(k);
    if (it != b.end() && it->second != v) out += (out.empty() ? "" : ", ") + k + "=" + v + " where the procedure gives " + it->second;
  }
  return out;
}

/// A method change to report: a name and the settings that switch it off.
struct Ablation {
  std::string name;
  Settings off;
};

int run_cv(const std::vector<Grid>& grids, int sweeps, const std::string& default_filter,
           const std::vector<Ablation>& ablations) {
  const auto ds = datasets_present();
  // Folds: everything; each group of each dataset left out; each dataset alone.
  std::vector<Fold> folds;
  folds.push_back({"all trials", all_indices(), {}, false});
  std::vector<std::pair<Dataset, std::string>> group_folds;  // (dataset, group) per fold 1..
  for (const auto d : ds) {
    std::vector<std::string> names;
    for (auto i : indices_of(d)) names.push_back(g_info[i].name);
    for (const auto& g : marg_eval::group_trials(names)) {
      Fold f{std::string(marg_eval::dataset_name(d)) + " without " + g.name, {}, {}, false};
      for (std::size_t i = 0; i < g_info.size(); ++i)
        if (!(g_info[i].dataset == d && g_info[i].group == g.name)) f.train.push_back(i);
      if (f.train.empty()) continue;  // one group only: nothing to tune on without it
      folds.push_back(f);
      group_folds.emplace_back(d, g.name);
    }
  }
  const std::size_t first_cross = folds.size();
  if (ds.size() > 1)
    for (const auto d : ds) folds.push_back({std::string(marg_eval::dataset_name(d)) + " only", indices_of(d), {}, false});
  descend(folds, grids, sweeps);

  {
    std::vector<Job> finals;
    for (const auto& f : folds) finals.push_back({f.sets, nullptr});
    evaluate(finals);
  }
  const auto& in_sample = scores(folds[0].sets);
  std::vector<double> cv(g_info.size(), std::nan("")), cross(g_info.size(), std::nan(""));
  for (std::size_t k = 0; k < group_folds.size(); ++k) {
    const auto& sc = scores(folds[k + 1].sets);
    for (std::size_t i = 0; i < g_info.size(); ++i)
      if (g_info[i].dataset == group_folds[k].first && g_info[i].group == group_folds[k].second) cv[i] = sc[i];
  }
  for (std::size_t k = first_cross; k < folds.size(); ++k) {
    const auto& sc = scores(folds[k].sets);
    const Dataset tuned = ds[k - first_cross];
    for (std::size_t i = 0; i < g_info.size(); ++i)
      if (g_info[i].dataset != tuned) cross[i] = sc[i];
  }
  const auto def = make_config(default_filter, {});
  const std::string def_key = def->settings_string();
  const bool default_matches = def_key == cache_key(folds[0].sets);
  std::vector<double> dflt;
  if (!default_matches) {
    // score the registered default itself (a different filter name: run it directly)
    dflt.assign(g_info.size(), 0.0);
    std::atomic<std::size_t> next{0};
    const auto work = [&] {
      for (std::size_t i; (i = next.fetch_add(1)) < g_trials.size();)
        dflt[i] = marg_eval::score_estimates(g_trials[i], marg_eval::run_filter(g_trials[i], *def)).rms.total;
    };
    std::vector<std::thread> pool;
    for (unsigned j = 1; j < g_jobs; ++j) pool.emplace_back(work);
    work();
    for (auto& th : pool) th.join();
  }

  // -- report --
  std::printf("Procedure: coordinate descent from `%s`%s over %zu grids (below), at most %d sweeps "
              "(stops when a sweep changes nothing); each key takes its grid value with the lowest "
              "training objective (a tie within 1e-6 keeps the current value, then the earlier grid value). %zu descents (%zu folds), %zu filter runs in all.\n\n",
              g_filter.c_str(), g_base.empty() ? "" : (" with " + describe(g_base)).c_str(), grids.size(), sweeps,
              folds.size(), folds.size(), g_runs);
  std::printf("| grid key | values |\n|---|---|\n");
  for (const auto& g : grids) {
    std::string v;
    for (const auto& x : g.values) v += (v.empty() ? "" : ", ") + x;
    std::printf("| `%s` | %s |\n", g.key.c_str(), v.c_str());
  }
  std::printf("\n**Output on all trials (the product default):** `%s`\n\n", describe(folds[0].sets).c_str());
  if (default_matches)
    std::printf("`%s` (AgofSettings::product_default()) **equals** this output (all %zu settings keys).\n\n",
                default_filter.c_str(), def->keys().size());
  else
    std::printf("`%s` **differs** from this output (`%s` there); the tables show its scores in the "
                "column \"`%s` now\".\n\n",
                default_filter.c_str(), differing_keys(def_key, cache_key(folds[0].sets)).c_str(),
                default_filter.c_str());

  // dataset and group means
  std::printf("### Mean total RMSE (°): in-sample, cross-validated, cross-dataset\n\n"
              "In-sample: the product default (tuned on every trial) on the trial. Cross-validated: "
              "tuned with the trial's whole group left out. Cross-dataset: tuned on the other "
              "dataset only.\n\n");
  std::printf("| dataset / group (trials) | in-sample | cross-validated | cross-dataset |%s VQF |\n",
              default_matches ? "" : (" `" + default_filter + "` now |").c_str());
  std::printf("|---|---:|---:|---:|%s---:|\n", default_matches ? "" : "---:|");
  const auto row = [&](const std::string& head, const std::vector<std::size_t>& idx, bool bold) {
    double vq = 0;
    for (auto i : idx) vq += g_info[i].vqf;
    vq /= static_cast<double>(idx.size());
    const char* b = bold ? "**" : "";
    std::printf("| %s%s%s | %s%s%s | %s%s%s | %s |", b, head.c_str(), b, b, f3(mean_over(in_sample, idx)).c_str(), b, b,
                f3(mean_over(cv, idx)).c_str(), b, f3(mean_over(cross, idx)).c_str());
    if (!default_matches) std::printf(" %s |", f3(mean_over(dflt, idx)).c_str());
    std::printf(" %s |\n", f3(vq).c_str());
  };
  for (const auto d : ds) {
    const auto idx = indices_of(d);
    row(std::string(marg_eval::dataset_name(d)) + ", all " + std::to_string(idx.size()), idx, true);
    std::vector<std::string> names;
    for (auto i : idx) names.push_back(g_info[i].name);
    for (const auto& g : marg_eval::group_trials(names)) {
      std::vector<std::size_t> gi;
      std::string head = g.name + " (";
      for (std::size_t i : idx)
        if (g_info[i].group == g.name) {
          gi.push_back(i);
          if (d == Dataset::Broad) head += (head.back() == '(' ? "" : " ") + g_info[i].name.substr(0, 2);
        }
      if (d != Dataset::Broad) head += std::to_string(gi.size());
      row(head + ")", gi, false);
    }
  }

  std::printf("\n### Every trial: total RMSE (°)\n\n");
  std::printf("| trial | group | in-sample | cross-validated | cross-dataset |%s VQF |\n",
              default_matches ? "" : (" `" + default_filter + "` now |").c_str());
  std::printf("|---|---|---:|---:|---:|%s---:|\n", default_matches ? "" : "---:|");
  for (std::size_t i = 0; i < g_info.size(); ++i) {
    std::printf("| %s | %s | %s | %s | %s |", g_info[i].name.c_str(), g_info[i].group.c_str(), f3(in_sample[i]).c_str(),
                f3(cv[i]).c_str(), f3(cross[i]).c_str());
    if (!default_matches) std::printf(" %s |", f3(dflt[i]).c_str());
    std::printf(" %s |\n", f2(g_info[i].vqf).c_str());
  }

  if (!ablations.empty()) {
    // Each fold's chosen settings with the change switched off, scored where the fold is
    // scored: the group left out (cross-validated), and every trial for the in-sample fold.
    std::vector<std::vector<double>> off_cv(ablations.size(), std::vector<double>(g_info.size(), std::nan("")));
    std::vector<std::vector<double>> off_in(ablations.size());
    std::vector<Job> batch;
    for (const auto& a : ablations)
      for (std::size_t k = 0; k < first_cross; ++k) {
        Settings sets = folds[k].sets;
        for (const auto& x : a.off) sets = with(sets, x.key, x.value);
        batch.push_back({sets, nullptr});
      }
    evaluate(batch);
    for (std::size_t a = 0; a < ablations.size(); ++a) {
      const auto off = [&](std::size_t k) {
        Settings sets = folds[k].sets;
        for (const auto& x : ablations[a].off) sets = with(sets, x.key, x.value);
        return scores(sets);
      };
      off_in[a] = off(0);
      for (std::size_t k = 0; k < group_folds.size(); ++k) {
        const auto sc = off(k + 1);
        for (std::size_t i = 0; i < g_info.size(); ++i)
          if (g_info[i].dataset == group_folds[k].first && g_info[i].group == group_folds[k].second) off_cv[a][i] = sc[i];
      }
    }
    std::printf("\n### What each method change buys, per group (cross-validated)\n\n"
                "Each fold's chosen settings with the change switched off, scored on the group that "
                "fold left out, minus the same with the change on: positive = the change helps by "
                "that much (°). The settings are not re-tuned without the change.\n\n");
    std::printf("| dataset / group | cross-validated |");
    for (const auto& a : ablations) std::printf(" %s |", a.name.c_str());
    std::printf("\n|---|---:|");
    for (std::size_t a = 0; a < ablations.size(); ++a) std::printf("---:|");
    std::printf("\n");
    const auto arow = [&](const std::string& head, const std::vector<std::size_t>& idx, bool bold) {
      const char* b = bold ? "**" : "";
      std::printf("| %s%s%s | %s |", b, head.c_str(), b, f3(mean_over(cv, idx)).c_str());
      for (std::size_t a = 0; a < ablations.size(); ++a) {
        const double d = mean_over(off_cv[a], idx) - mean_over(cv, idx);
        std::printf(" %s%s |", d >= 0 ? "+" : "", f3(d).c_str());
      }
      std::printf("\n");
    };
    for (const auto d : ds) {
      const auto idx = indices_of(d);
      arow(std::string(marg_eval::dataset_name(d)) + ", all " + std::to_string(idx.size()), idx, true);
      std::vector<std::string> names;
      for (auto i : idx) names.push_back(g_info[i].name);
      for (const auto& g : marg_eval::group_trials(names)) {
        std::vector<std::size_t> gi;
        for (std::size_t i : idx)
          if (g_info[i].group == g.name) gi.push_back(i);
        arow(g.name, gi, false);
      }
    }
    std::printf("\nIn-sample (the product default with the change off, mean over each dataset):");
    for (std::size_t a = 0; a < ablations.size(); ++a) {
      std::printf(" %s:", ablations[a].name.c_str());
      for (const auto d : ds)
        std::printf(" %s %s (%s%s)", marg_eval::dataset_name(d), f3(mean_over(off_in[a], indices_of(d))).c_str(),
                    mean_over(off_in[a], indices_of(d)) >= mean_over(in_sample, indices_of(d)) ? "+" : "",
                    f3(mean_over(off_in[a], indices_of(d)) - mean_over(in_sample, indices_of(d))).c_str());
      std::printf(a + 1 < ablations.size() ? ";" : ".\n");
    }
  }

  std::printf("\n### What each fold chose\n\n| tuned on | settings (changed from `%s`) | training objective |\n"
              "|---|---|---:|\n", g_filter.c_str());
  for (const auto& f : folds)
    std::printf("| %s | `%s` | %.4f |\n", f.name.c_str(), describe(f.sets).c_str(), objective(scores(f.sets), f.train));
  return 0;
}

int run_sensitivity(const std::vector<Grid>& grids) {
  const auto ds = datasets_present();
  std::printf("| key | value |");
  for (const auto d : ds) std::printf(" %s mean (%zu) |", marg_eval::dataset_name(d), indices_of(d).size());
  std::printf("\n|---|---|");
  for (std::size_t k = 0; k < ds.size(); ++k) std::printf("---:|");
  std::printf("\n");
  std::vector<Job> batch{{g_base, nullptr}};
  for (const auto& g : grids)
    for (const auto& v : g.values) batch.push_back({with(g_base, g.key, v), nullptr});
  evaluate(batch);
  const auto line = [&](const std::string& k, const std::string& v, const Settings& sets) {
    std::printf("| %s | %s |", k.c_str(), v.c_str());
    for (const auto d : ds) std::printf(" %s |", f3(mean_over(scores(sets), indices_of(d))).c_str());
    std::printf("\n");
  };
  line("(base)", describe(g_base), g_base);
  for (const auto& g : grids)
    for (const auto& v : g.values) line(g.key, v, with(g_base, g.key, v));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string mode = argv[1];
  if (mode != "sensitivity" && mode != "cv") return usage();
  g_filter = mode == "cv" ? "agof-paper" : "agof";
  std::string default_filter = "agof";
  int sweeps = 3;
  std::vector<Grid> grids;
  std::vector<Ablation> ablations;
  std::vector<std::string> inputs;
  const unsigned hw = std::thread::hardware_concurrency();
  g_jobs = hw ? hw : 2;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if ((a == "--set" || a == "--grid") && has_value) {
      const std::string kv = argv[++i];
      const auto eq = kv.find('=');
      if (eq == std::string::npos) return usage();
      if (a == "--set") {
        g_base = with(g_base, kv.substr(0, eq), kv.substr(eq + 1));
      } else {
        Grid g{kv.substr(0, eq), {}};
        std::size_t p = eq + 1;
        for (;;) {
          const auto c = kv.find(',', p);
          g.values.push_back(kv.substr(p, c == std::string::npos ? std::string::npos : c - p));
          if (c == std::string::npos) break;
          p = c + 1;
        }
        grids.push_back(g);
      }
    } else if (a == "--ablate" && has_value) {
      // NAME:key=value[,key=value...]
      const std::string spec = argv[++i];
      const auto colon = spec.find(':');
      if (colon == std::string::npos) return usage();
      Ablation ab{spec.substr(0, colon), {}};
      std::size_t p = colon + 1;
      while (p <= spec.size()) {
        auto c = spec.find(',', p);
        if (c == std::string::npos) c = spec.size();
        const std::string kv = spec.substr(p, c - p);
        const auto eq = kv.find('=');
        if (eq == std::string::npos) return usage();
        ab.off.push_back({kv.substr(0, eq), kv.substr(eq + 1)});
        p = c + 1;
      }
      ablations.push_back(ab);
    } else if (a == "--filter" && has_value) {
      g_filter = argv[++i];
    } else if (a == "--default" && has_value) {
      default_filter = argv[++i];
    } else if (a == "--sweeps" && has_value) {
      sweeps = std::atoi(argv[++i]);
      if (sweeps < 1) return usage();
    } else if (a == "--cache" && has_value) {
      // --cache FILE:TAG — reuse scores of an earlier run on the same core (TAG names it,
      // e.g. a hash of the core's sources) and add this run's to the file.
      const std::string v = argv[++i];
      const auto colon = v.rfind(':');
      if (colon == std::string::npos || colon == 0 || colon + 1 == v.size()) return usage();
      g_cache_path = v.substr(0, colon);
      g_cache_tag = v.substr(colon + 1);
    } else if (a == "--jobs" && has_value) {
      const int j = std::atoi(argv[++i]);
      if (j < 1) return usage();
      g_jobs = static_cast<unsigned>(j);
    } else if (!a.empty() && a[0] == '-') {
      return usage();
    } else {
      inputs.push_back(a);
    }
  }
  if (grids.empty() || inputs.empty()) return usage();
  (void)make_config(g_filter, g_base);  // fails early on a bad key
  for (const auto& g : grids)
    for (const auto& v : g.values) (void)make_config(g_filter, with(g_base, g.key, v));
  if (!load(inputs)) return 1;
  for (const auto& ab : ablations) (void)make_config(g_filter, ab.off);
  if (!g_cache_path.empty()) load_cache();
  const int rc = mode == "cv" ? run_cv(grids, sweeps, default_filter, ablations) : run_sensitivity(grids);
  if (!g_cache_path.empty()) save_cache();
  return rc;
}
