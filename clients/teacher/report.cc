#include "clients/teacher/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "common/child_process.h"

namespace aibo::teacher {
namespace {

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string Percent(double v) { return Fixed(100.0 * v, 0) + "%"; }

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&')
      out += "&amp;";
    else if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else
      out += c;
  }
  return out;
}

}  // namespace

Interval Wilson(int successes, int trials, double z) {
  if (trials <= 0) return {0.0, 1.0};
  return WilsonRate(static_cast<double>(successes) / trials, trials, z);
}

Interval WilsonRate(double rate, double trials, double z) {
  if (!(trials > 0)) return {0.0, 1.0};
  const double n = trials;
  const double p = rate;
  const double z2 = z * z;
  const double denom = 1.0 + z2 / n;
  const double centre = (p + z2 / (2 * n)) / denom;
  const double half = z * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

double DesignEffect(const std::vector<SeedTrials>& seeds) {
  double successes = 0, trials = 0;
  for (const SeedTrials& s : seeds) {
    successes += s.successes;
    trials += s.trials;
  }
  const size_t n = seeds.size();
  if (n < 2 || trials <= 0) return 1.0;
  const double p = successes / trials;
  const double binomial = p * (1 - p) / trials;
  if (binomial <= 0) return 1.0;
  double squares = 0;
  for (const SeedTrials& s : seeds) {
    const double d = s.successes - p * s.trials;
    squares += d * d;
  }
  const double across_seeds =
      static_cast<double>(n) / static_cast<double>(n - 1) * squares / (trials * trials);
  return std::max(1.0, across_seeds / binomial);
}

Interval SeedWilson(const std::vector<SeedTrials>& seeds, double z) {
  int successes = 0, trials = 0;
  for (const SeedTrials& s : seeds) {
    successes += s.successes;
    trials += s.trials;
  }
  if (trials <= 0) return {0.0, 1.0};
  return WilsonRate(static_cast<double>(successes) / trials, trials / DesignEffect(seeds),
                    z);
}

namespace {
constexpr const char* kCsvColumns =
    "seed,round,successes,evaluations,episodes,teaching_commands,feedback_given,"
    "wrong_feedback,remote_control_entries,positive_entries,negative_entries";
}  // namespace

std::string CsvHeader() {
  return std::string(kCsvColumns) + ",demonstrations,demonstrations_succeeded";
}

std::string ToCsv(const std::vector<RoundRow>& rows) {
  std::ostringstream o;
  o << CsvHeader() << "\n";
  for (const RoundRow& r : rows) {
    o << r.seed << "," << r.round << "," << r.successes << "," << r.evaluations << ","
      << r.episodes << "," << r.teaching_commands << "," << r.feedback_given << ","
      << r.wrong_feedback << "," << r.remote_control_entries << "," << r.positive_entries
      << "," << r.negative_entries << "," << r.demonstrations << ","
      << r.demonstrations_succeeded << "\n";
  }
  return o.str();
}

StatusOr<std::vector<RoundRow>> ParseCsv(const std::string& text,
                                         const std::string& origin) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line) || (line != CsvHeader() && line != kCsvColumns)) {
    return InvalidArgumentError(origin + ":1: expected the header '" + CsvHeader() + "'");
  }
  const size_t columns = line == CsvHeader() ? 13 : 11;
  std::vector<RoundRow> rows;
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::vector<unsigned long long> v;
    std::istringstream fields(line);
    std::string f;
    while (std::getline(fields, f, ',')) {
      char* end = nullptr;
      const unsigned long long x = std::strtoull(f.c_str(), &end, 10);
      if (f.empty() || *end != '\0') {
        return InvalidArgumentError(origin + ":" + std::to_string(n) + ": '" + f +
                                    "' is not a non-negative integer");
      }
      v.push_back(x);
    }
    if (v.size() != columns) {
      return InvalidArgumentError(origin + ":" + std::to_string(n) + ": expected " +
                                  std::to_string(columns) + " fields, got " +
                                  std::to_string(v.size()));
    }
    RoundRow r;
    r.seed = v[0];
    r.round = static_cast<int>(v[1]);
    r.successes = static_cast<int>(v[2]);
    r.evaluations = static_cast<int>(v[3]);
    r.episodes = static_cast<int>(v[4]);
    r.teaching_commands = static_cast<int>(v[5]);
    r.feedback_given = static_cast<int>(v[6]);
    r.wrong_feedback = static_cast<int>(v[7]);
    r.remote_control_entries = v[8];
    r.positive_entries = v[9];
    r.negative_entries = v[10];
    if (columns == 13) {
      r.demonstrations = static_cast<int>(v[11]);
      r.demonstrations_succeeded = static_cast<int>(v[12]);
    }
    if (r.successes > r.evaluations) {
      return InvalidArgumentError(origin + ":" + std::to_string(n) +
                                  ": more successes than evaluations");
    }
    if (r.demonstrations_succeeded > r.demonstrations) {
      return InvalidArgumentError(origin + ":" + std::to_string(n) +
                                  ": more demonstrations succeeded than given");
    }
    rows.push_back(r);
  }
  return rows;
}

StatusOr<std::vector<RoundRow>> LoadResults(const std::string& path) {
  AIBO_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  AIBO_ASSIGN_OR_RETURN(std::vector<RoundRow> rows, ParseCsv(text, path));
  if (rows.empty()) return InvalidArgumentError(path + ": no result rows");
  return rows;
}

std::vector<RoundSummary> Summarize(const std::vector<RoundRow>& rows) {
  std::map<int, RoundSummary> by_round;
  std::map<int, std::vector<SeedTrials>> seeds;
  for (const RoundRow& r : rows) {
    RoundSummary& s = by_round[r.round];
    s.round = r.round;
    ++s.seeds;
    s.successes += r.successes;
    s.trials += r.evaluations;
    seeds[r.round].push_back({r.successes, r.evaluations});
  }
  std::vector<RoundSummary> out;
  for (auto& [round, s] : by_round) {
    s.rate = s.trials > 0 ? static_cast<double>(s.successes) / s.trials : 0.0;
    s.mean_successes = s.seeds > 0 ? static_cast<double>(s.successes) / s.seeds : 0.0;
    s.ci = Wilson(s.successes, s.trials);
    s.seed_ci = SeedWilson(seeds[round]);
    s.design_effect = DesignEffect(seeds[round]);
    out.push_back(s);
  }
  return out;
}

std::string MarkdownReport(const ReportInput& in) {
  std::ostringstream o;
  const int seeds = in.ours.empty() ? 0 : in.ours.front().seeds;
  o << "### " << in.title << "\n\n";
  o << "Successes per round out of " << in.k << " evaluation episodes, mean over "
    << seeds
    << " seeds, with the pooled success rate and its 95% Wilson interval, which "
       "counts every evaluation as independent, and the 95% interval over seeds, which "
       "does not: a seed's evaluations share one learner, so they succeed or fail "
       "together more often than independent ones would (the Wilson interval at the "
       "effective sample size, evaluations over the seeds' design effect; the plot "
       "draws this one).\n\n";
  o << "| round | " << in.ours_label << " (of " << in.k << ") | " << in.ours_label
    << " success [95% CI] | " << in.ours_label << " [95% CI over seeds] |";
  if (in.baseline) {
    o << " baseline (of " << in.k
      << ") | baseline success [95% CI] | baseline [95% CI over seeds] |";
  }
  o << " thesis (of " << in.thesis_out_of << ") |";
  if (!in.explorer.empty()) o << " AIBO Explorer (of " << in.thesis_out_of << ") |";
  o << "\n|---|---|---|---|";
  if (in.baseline) o << "---|---|---|";
  o << "---|";
  if (!in.explorer.empty()) o << "---|";
  o << "\n";
  size_t rounds = in.ours.size();
  if (in.baseline) rounds = std::max(rounds, in.baseline->size());
  rounds = std::max(rounds, in.thesis.size());
  // The mean successes, the rate with its pooled interval, the interval over
  // seeds: three cells.
  auto cells = [](const std::vector<RoundSummary>& v, size_t i) -> std::string {
    if (i >= v.size()) return "- | - | -";
    const RoundSummary& s = v[i];
    return Fixed(s.mean_successes, 2) + " | " + Percent(s.rate) + " [" +
           Percent(s.ci.low) + ", " + Percent(s.ci.high) + "] | [" +
           Percent(s.seed_ci.low) + ", " + Percent(s.seed_ci.high) + "]";
  };
  for (size_t i = 0; i < rounds; ++i) {
    o << "| " << i + 1 << " | " << cells(in.ours, i) << " |";
    if (in.baseline) o << " " << cells(*in.baseline, i) << " |";
    o << " " << (i < in.thesis.size() ? Fixed(in.thesis[i], 0) : std::string("-"))
      << " |";
    if (!in.explorer.empty()) {
      o << " " << (i < in.explorer.size() ? Fixed(in.explorer[i], 0) : std::string("-"))
        << " |";
    }
    o << "\n";
  }
  // The design effect behind each interval over seeds.
  auto effects = [](const std::vector<RoundSummary>& v) {
    std::string out;
    for (const RoundSummary& s : v)
      out += (out.empty() ? "" : ", ") + Fixed(s.design_effect, 2);
    return out;
  };
  o << "\nThe seeds' design effect per round: " << in.ours_label << " "
    << effects(in.ours);
  if (in.baseline) o << "; baseline " << effects(*in.baseline);
  o << ".\n";
  if (!in.note.empty()) o << "\n" << in.note << "\n";
  o << "\n![" << Escape(in.title) << "](" << in.name << ".png)\n";
  return o.str();
}

std::string SvgPlot(const ReportInput& in) {
  const double w = 760, h = 440, left = 70, right = 230, top = 50, bottom = 60;
  const double pw = w - left - right, ph = h - top - bottom;
  size_t rounds = std::max<size_t>(1, in.ours.size());
  if (in.baseline) rounds = std::max(rounds, in.baseline->size());
  rounds = std::max(rounds, in.thesis.size());
  rounds = std::max(rounds, in.explorer.size());
  auto x = [&](double round) {
    return rounds <= 1 ? left + pw / 2 : left + (round - 1) * pw / (rounds - 1);
  };
  auto y = [&](double rate) { return top + (1.0 - rate) * ph; };
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h
    << "\" viewBox=\"0 0 " << w << " " << h
    << "\" font-family=\"DejaVu Sans, sans-serif\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << w / 2 << "\" y=\"28\" text-anchor=\"middle\" font-size=\"16\">"
    << Escape(in.title) << "</text>\n";
  for (int pct = 0; pct <= 100; pct += 20) {
    const double yy = y(pct / 100.0);
    o << "<line x1=\"" << left << "\" y1=\"" << yy << "\" x2=\"" << left + pw
      << "\" y2=\"" << yy << "\" stroke=\"#ddd\"/>\n"
      << "<text x=\"" << left - 8 << "\" y=\"" << yy + 4
      << "\" text-anchor=\"end\" font-size=\"12\">" << pct << "%</text>\n";
  }
  for (size_t r = 1; r <= rounds; ++r) {
    o << "<text x=\"" << x(r) << "\" y=\"" << top + ph + 20
      << "\" text-anchor=\"middle\" font-size=\"12\">" << r << "</text>\n";
  }
  o << "<line x1=\"" << left << "\" y1=\"" << top + ph << "\" x2=\"" << left + pw
    << "\" y2=\"" << top + ph << "\" stroke=\"black\"/>\n"
    << "<line x1=\"" << left << "\" y1=\"" << top << "\" x2=\"" << left << "\" y2=\""
    << top + ph << "\" stroke=\"black\"/>\n"
    << "<text x=\"" << left + pw / 2 << "\" y=\"" << h - 15
    << "\" text-anchor=\"middle\" font-size=\"13\">round</text>\n"
    << "<text x=\"18\" y=\"" << top + ph / 2
    << "\" text-anchor=\"middle\" font-size=\"13\" "
    << "transform=\"rotate(-90 18 " << top + ph / 2 << ")\">success rate</text>\n";
  int legend = 0;
  auto add_legend = [&](const std::string& label, const std::string& colour,
                        const std::string& dash) {
    const double ly = top + 10 + legend++ * 22;
    o << "<line x1=\"" << left + pw + 15 << "\" y1=\"" << ly << "\" x2=\""
      << left + pw + 45 << "\" y2=\"" << ly << "\" stroke=\"" << colour
      << "\" stroke-width=\"2.5\""
      << (dash.empty() ? "" : " stroke-dasharray=\"" + dash + "\"") << "/>\n"
      << "<text x=\"" << left + pw + 52 << "\" y=\"" << ly + 4 << "\" font-size=\"12\">"
      << Escape(label) << "</text>\n";
  };
  auto series = [&](const std::vector<RoundSummary>& s, const std::string& label,
                    const std::string& colour, double shift) {
    if (s.empty()) return;
    std::ostringstream path;
    for (size_t i = 0; i < s.size(); ++i) {
      const double xx = x(s[i].round) + shift;
      const Interval& ci = s[i].seed_ci;
      o << "<line x1=\"" << xx << "\" y1=\"" << y(ci.low) << "\" x2=\"" << xx
        << "\" y2=\"" << y(ci.high) << "\" stroke=\"" << colour << "\"/>\n"
        << "<line x1=\"" << xx - 4 << "\" y1=\"" << y(ci.low) << "\" x2=\"" << xx + 4
        << "\" y2=\"" << y(ci.low) << "\" stroke=\"" << colour << "\"/>\n"
        << "<line x1=\"" << xx - 4 << "\" y1=\"" << y(ci.high) << "\" x2=\"" << xx + 4
        << "\" y2=\"" << y(ci.high) << "\" stroke=\"" << colour << "\"/>\n"
        << "<circle cx=\"" << xx << "\" cy=\"" << y(s[i].rate) << "\" r=\"4\" fill=\""
        << colour << "\"/>\n";
      path << (i == 0 ? "M" : " L") << xx << " " << y(s[i].rate);
    }
    o << "<path d=\"" << path.str() << "\" fill=\"none\" stroke=\"" << colour
      << "\" stroke-width=\"2.5\"/>\n";
    add_legend(label + " (95% CI over seeds)", colour, "");
  };
  auto published = [&](const std::vector<double>& v, const std::string& label,
                       const std::string& colour, const std::string& dash) {
    if (v.empty()) return;
    std::ostringstream path;
    for (size_t i = 0; i < v.size(); ++i) {
      const double rate = v[i] / in.thesis_out_of;
      o << "<rect x=\"" << x(i + 1) - 4 << "\" y=\"" << y(rate) - 4
        << "\" width=\"8\" height=\"8\" fill=\"" << colour << "\"/>\n";
      path << (i == 0 ? "M" : " L") << x(i + 1) << " " << y(rate);
    }
    o << "<path d=\"" << path.str() << "\" fill=\"none\" stroke=\"" << colour
      << "\" stroke-width=\"2\" stroke-dasharray=\"" << dash << "\"/>\n";
    add_legend(label, colour, dash);
  };
  series(in.ours, in.ours_label, "#1f77b4", -3);
  if (in.baseline) series(*in.baseline, "baseline", "#d62728", 3);
  published(in.thesis, "thesis (AIBO)", "#2ca02c", "6 4");
  published(in.explorer, "AIBO Explorer", "#7f7f7f", "2 3");
  o << "</svg>\n";
  return o.str();
}

StatusOr<std::string> MakeTempDir(const std::string& prefix) {
  const char* tmp = getenv("TMPDIR");
  std::string dir =
      std::string(tmp != nullptr && *tmp ? tmp : "/tmp") + "/" + prefix + "XXXXXX";
  if (mkdtemp(dir.data()) == nullptr) return InternalError("mkdtemp failed for " + dir);
  return dir;
}

Status WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) return InternalError("cannot write '" + path + "'");
  out << text;
  out.close();
  if (!out) return InternalError("writing '" + path + "' failed");
  return Status::Ok();
}

StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError("cannot read '" + path + "'");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

Status RenderPng(const std::string& svg_path, const std::string& png_path) {
  ChildOptions o;
  o.args = {"--format", "png", "--output", png_path, svg_path};
  StatusOr<std::unique_ptr<ChildProcess>> rsvg =
      ChildProcess::Start("rsvg-convert", std::move(o));
  if (rsvg.status().code() == StatusCode::kNotFound) {
    return FailedPreconditionError(
        "rsvg-convert is not installed; it renders the plot to PNG (Debian: apt-get "
        "install "
        "librsvg2-bin, or bash deploy/install-deps.sh)");
  }
  if (!rsvg.ok()) return rsvg.status();
  const int code = (*rsvg)->Wait();
  if (code < 0) {
    return InternalError("rsvg-convert did not finish rendering " + svg_path);
  }
  if (code == 127) {
    return FailedPreconditionError(
        "rsvg-convert is not installed (Debian: apt-get install librsvg2-bin)");
  }
  if (code != 0) {
    return InternalError("rsvg-convert failed (exit " + std::to_string(code) +
                         ") rendering " + svg_path);
  }
  return Status::Ok();
}

}  // namespace aibo::teacher
