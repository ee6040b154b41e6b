#include "clients/teacher/compare.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>

namespace aibo::teacher {
namespace {

// Per round, each seed's success fraction (seeds with evaluations only).
std::map<int, std::map<uint64_t, double>> SeedFractions(
    const std::vector<RoundRow>& rows) {
  std::map<int, std::map<uint64_t, double>> out;
  for (const RoundRow& r : rows) {
    if (r.evaluations > 0)
      out[r.round][r.seed] = static_cast<double>(r.successes) / r.evaluations;
  }
  return out;
}

std::vector<double> Values(const std::map<uint64_t, double>& by_seed) {
  std::vector<double> v;
  for (const auto& [seed, f] : by_seed) v.push_back(f);
  return v;
}

bool SameSeeds(const std::map<uint64_t, double>& a, const std::map<uint64_t, double>& b) {
  return a.size() == b.size() &&
         std::equal(a.begin(), a.end(), b.begin(),
                    [](const auto& x, const auto& y) { return x.first == y.first; });
}

std::string Signed(double fraction) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%+.1f%%", 100 * fraction);
  return buf;
}

std::string Percent(double fraction) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f%%", 100 * fraction);
  return buf;
}

std::string IntervalText(const SeedDifference& d) {
  if (!d.has_interval) return "n/a (one seed)";
  return "[" + Signed(d.ci.low) + ", " + Signed(d.ci.high) + "]";
}

std::string ShapeText(const RunShape& s) {
  const std::string k = s.k_min == s.k_max
                            ? std::to_string(s.k_min)
                            : std::to_string(s.k_min) + ".." + std::to_string(s.k_max);
  return std::to_string(s.seeds) + (s.seeds == 1 ? " seed" : " seeds") + ", K = " + k +
         ", " + std::to_string(s.rounds) + (s.rounds == 1 ? " round" : " rounds");
}

std::string RoundList(const std::vector<int>& rounds) {
  std::string out;
  for (int r : rounds) out += (out.empty() ? "" : ", ") + std::to_string(r);
  return out;
}

// Pads `text` on the left to `width` characters.
std::string Right(const std::string& text, size_t width) {
  return text.size() >= width ? text : std::string(width - text.size(), ' ') + text;
}

}  // namespace

std::string ResultsPath(const std::string& arg, const std::string& out_dir) {
  const std::string ext = ".csv";
  const bool is_path = arg.size() >= ext.size() &&
                       arg.compare(arg.size() - ext.size(), ext.size(), ext) == 0;
  return is_path ? arg : out_dir + "/" + arg + ext;
}

RunShape ShapeOf(const std::vector<RoundRow>& rows) {
  RunShape s;
  std::set<uint64_t> seeds;
  std::set<int> rounds;
  s.k_min = rows.empty() ? 0 : rows.front().evaluations;
  for (const RoundRow& r : rows) {
    seeds.insert(r.seed);
    rounds.insert(r.round);
    s.k_min = std::min(s.k_min, r.evaluations);
    s.k_max = std::max(s.k_max, r.evaluations);
  }
  s.seeds = static_cast<int>(seeds.size());
  s.rounds = static_cast<int>(rounds.size());
  return s;
}

Comparison Compare(const std::vector<RoundRow>& a, const std::vector<RoundRow>& b) {
  Comparison c;
  c.a = ShapeOf(a);
  c.b = ShapeOf(b);
  std::map<int, RoundSummary> sa, sb;
  for (const RoundSummary& s : Summarize(a)) sa[s.round] = s;
  for (const RoundSummary& s : Summarize(b)) sb[s.round] = s;
  const auto fa = SeedFractions(a), fb = SeedFractions(b);
  const std::map<uint64_t, double> none;
  auto at = [&none](const auto& m, int round) -> const std::map<uint64_t, double>& {
    auto it = m.find(round);
    return it == m.end() ? none : it->second;
  };
  for (const auto& [round, summary] : sa) {
    if (!sb.count(round)) {
      c.only_a.push_back(round);
      continue;
    }
    RoundComparison r;
    r.round = round;
    r.a = summary;
    r.b = sb[round];
    const auto& seeds_a = at(fa, round);
    const auto& seeds_b = at(fb, round);
    r.welch = WelchDifference(Values(seeds_a), Values(seeds_b));
    if (SameSeeds(seeds_a, seeds_b))
      r.paired = PairedDifference(Values(seeds_a), Values(seeds_b));
    c.rounds.push_back(r);
  }
  for (const auto& [round, summary] : sb) {
    if (!sa.count(round)) c.only_b.push_back(round);
  }
  // Every round's paired or Welch interval again, wide enough to hold for
  // all of them at once.
  if (!c.rounds.empty())
    c.all_rounds_level = 1 - 0.05 / static_cast<double>(c.rounds.size());
  for (RoundComparison& r : c.rounds) {
    const auto& seeds_a = at(fa, r.round);
    const auto& seeds_b = at(fb, r.round);
    r.all_rounds =
        r.paired ? PairedDifference(Values(seeds_a), Values(seeds_b), c.all_rounds_level)
                 : WelchDifference(Values(seeds_a), Values(seeds_b), c.all_rounds_level);
  }
  return c;
}

std::string ComparisonTable(const Comparison& c, const std::string& name_a,
                            const std::string& name_b) {
  const bool paired =
      !c.rounds.empty() && std::all_of(c.rounds.begin(), c.rounds.end(),
                                       [](const RoundComparison& r) { return r.paired; });
  std::string o = "A: " + name_a + " (" + ShapeText(c.a) + ")\n" + "B: " + name_b + " (" +
                  ShapeText(c.b) + ")\n";
  o += "Pooled success rates per round; B - A is the difference of the mean per-seed\n"
       "success fractions, with 95% intervals over seeds (a seed's K evaluations share\n"
       "one learner): Welch's";
  o += paired ? ", and the paired one over the per-seed\ndifferences (both ran the "
                "same seeds)"
              : " (the runs' seeds differ: no paired interval)";
  o += ".\n";
  const std::string all_level = Percent(c.all_rounds_level);
  if (c.rounds.size() > 1) {
    o += "The last column holds for all " + std::to_string(c.rounds.size()) +
         " rounds at once (each at " + all_level +
         "): at 95% each,\none round outside by chance alone is common, also "
         "between two runs of one\nconfiguration.\n";
  }
  o += "\n";
  const size_t w = 17;
  o += "round" + Right("A", 9) + Right("B", 9) + Right("B - A", 9) +
       Right("95% Welch", w + 2);
  if (paired) o += Right("95% paired", w + 2);
  if (c.rounds.size() > 1) o += Right("all rounds", w + 2);
  o += "\n";
  for (const RoundComparison& r : c.rounds) {
    o += Right(std::to_string(r.round), 5) + Right(Percent(r.a.rate), 9) +
         Right(Percent(r.b.rate), 9) + Right(Signed(r.welch.difference), 9) +
         Right(IntervalText(r.welch), w + 2);
    if (paired) o += Right(IntervalText(*r.paired), w + 2);
    if (c.rounds.size() > 1) o += Right(IntervalText(r.all_rounds), w + 2);
    o += "\n";
  }
  if (!c.only_a.empty())
    o += "\nRounds only A has, left out: " + RoundList(c.only_a) + ".\n";
  if (!c.only_b.empty())
    o += "\nRounds only B has, left out: " + RoundList(c.only_b) + ".\n";
  return o;
}

}  // namespace aibo::teacher
