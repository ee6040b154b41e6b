#include "clients/teacher/report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "clients/teacher/runner.h"
#include "clients/teacher/scenario.h"

namespace aibo::teacher {
namespace {

TEST(WilsonTest, KnownIntervals) {
  const Interval none = Wilson(0, 10);
  EXPECT_DOUBLE_EQ(none.low, 0.0);
  EXPECT_NEAR(none.high, 0.2775, 1e-3);
  const Interval half = Wilson(5, 10);
  EXPECT_NEAR(half.low, 0.2366, 1e-3);
  EXPECT_NEAR(half.high, 0.7634, 1e-3);
  const Interval all = Wilson(100, 100);
  EXPECT_NEAR(all.low, 0.9630, 1e-3);
  EXPECT_DOUBLE_EQ(all.high, 1.0);
  const Interval empty = Wilson(0, 0);
  EXPECT_EQ(empty.low, 0.0);
  EXPECT_EQ(empty.high, 1.0);
}

TEST(SeedWilsonTest, SeedsThatAgreeGiveThePooledInterval) {
  // Every seed 3 of 5: they vary less than independent trials would (not at
  // all), and the interval is still not narrower than Wilson's.
  const std::vector<SeedTrials> same(10, SeedTrials{3, 5});
  EXPECT_DOUBLE_EQ(DesignEffect(same), 1.0);
  EXPECT_NEAR(SeedWilson(same).low, Wilson(30, 50).low, 1e-12);
  EXPECT_NEAR(SeedWilson(same).high, Wilson(30, 50).high, 1e-12);
  // One seed, or all successes: nothing to estimate.
  EXPECT_DOUBLE_EQ(DesignEffect({{1, 5}}), 1.0);
  EXPECT_NEAR(SeedWilson({{1, 5}}).low, Wilson(1, 5).low, 1e-12);
  EXPECT_DOUBLE_EQ(DesignEffect(std::vector<SeedTrials>(4, SeedTrials{5, 5})), 1.0);
  EXPECT_EQ(SeedWilson({}).low, 0.0);
  EXPECT_EQ(SeedWilson({}).high, 1.0);
}

TEST(SeedWilsonTest, SeedsThatSucceedOrFailTogetherWidenIt) {
  // Five seeds 5 of 5, five 0 of 5: rate 0.5 over 50 evaluations, but the
  // seeds' variance is 10/9 * 10 * 2.5^2 / 50^2 = 1/36 against the binomial
  // 0.25 / 50: design effect 50/9, an effective sample of 9.
  std::vector<SeedTrials> split(5, SeedTrials{5, 5});
  split.resize(10, SeedTrials{0, 5});
  EXPECT_NEAR(DesignEffect(split), 50.0 / 9.0, 1e-12);
  const Interval ci = SeedWilson(split);
  EXPECT_NEAR(ci.low, 0.2265, 1e-3);
  EXPECT_NEAR(ci.high, 0.7735, 1e-3);
  EXPECT_NEAR(ci.low, WilsonRate(0.5, 9).low, 1e-12);
  const Interval pooled = Wilson(25, 50);
  EXPECT_GT(pooled.low, 0.36);
  EXPECT_LT(ci.low, pooled.low - 0.1);
  // Seeds of different sizes weigh by their evaluations: 4 of 4 and 0 of 1
  // pool to 0.8 over 5.
  EXPECT_NEAR(DesignEffect({{4, 4}, {0, 1}}),
              (2.0 * (0.8 * 0.8 + 0.8 * 0.8) / 25.0) / (0.8 * 0.2 / 5.0), 1e-12);
}

std::vector<RoundRow> Rows() {
  std::vector<RoundRow> rows;
  for (uint64_t seed = 1; seed <= 2; ++seed) {
    for (int round = 1; round <= 2; ++round) {
      RoundRow r;
      r.seed = seed;
      r.round = round;
      r.evaluations = 5;
      r.successes = round == 1 ? 1 : 5;
      r.episodes = 10;
      r.teaching_commands = 12;
      r.feedback_given = 4;
      r.remote_control_entries = 7;
      r.positive_entries = 2;
      r.negative_entries = 1;
      r.demonstrations = 3;
      r.demonstrations_succeeded = round == 1 ? 3 : 2;
      rows.push_back(r);
    }
  }
  return rows;
}

TEST(CsvTest, RoundTripsAndRefusesBadRows) {
  const std::string csv = ToCsv(Rows());
  EXPECT_EQ(csv.substr(0, csv.find('\n')), CsvHeader());
  auto back = ParseCsv(csv, "r.csv");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), 4u);
  EXPECT_EQ((*back)[3].seed, 2u);
  EXPECT_EQ((*back)[3].successes, 5);
  EXPECT_EQ((*back)[0].remote_control_entries, 7u);
  EXPECT_EQ((*back)[3].demonstrations, 3);
  EXPECT_EQ((*back)[3].demonstrations_succeeded, 2);

  auto bad_header = ParseCsv("seed,round\n1,1\n", "r.csv");
  ASSERT_FALSE(bad_header.ok());
  EXPECT_NE(bad_header.status().message().find("r.csv:1"), std::string::npos);
  auto bad_field = ParseCsv(CsvHeader() + "\n1,1,x,5,1,1,1,0,1,1,1\n", "r.csv");
  ASSERT_FALSE(bad_field.ok());
  EXPECT_NE(bad_field.status().message().find("r.csv:2: 'x'"), std::string::npos);
  auto short_row = ParseCsv(CsvHeader() + "\n1,1,1\n", "r.csv");
  ASSERT_FALSE(short_row.ok());
  EXPECT_NE(short_row.status().message().find("expected 13 fields"), std::string::npos);
  auto impossible = ParseCsv(CsvHeader() + "\n1,1,6,5,1,1,1,0,1,1,1,0,0\n", "r.csv");
  EXPECT_FALSE(impossible.ok());
  auto more_shown = ParseCsv(CsvHeader() + "\n1,1,1,5,1,1,1,0,1,1,1,2,3\n", "r.csv");
  ASSERT_FALSE(more_shown.ok());
  EXPECT_NE(more_shown.status().message().find("r.csv:2: more demonstrations succeeded"),
            std::string::npos)
      << more_shown.status().message();
}

TEST(CsvTest, ReadsResultsWrittenBeforeDemonstrationsWereCounted) {
  const std::string old_header =
      CsvHeader().substr(0, CsvHeader().find(",demonstrations"));
  auto old = ParseCsv(old_header + "\n3,2,4,5,40,12,30,1,7,2,1\n", "old.csv");
  ASSERT_TRUE(old.ok()) << old.status().ToString();
  ASSERT_EQ(old->size(), 1u);
  EXPECT_EQ((*old)[0].successes, 4);
  EXPECT_EQ((*old)[0].negative_entries, 1u);
  EXPECT_EQ((*old)[0].demonstrations, 0);
  // The old header takes old rows only.
  auto mixed = ParseCsv(old_header + "\n3,2,4,5,40,12,30,1,7,2,1,3,3\n", "old.csv");
  ASSERT_FALSE(mixed.ok());
  EXPECT_NE(mixed.status().message().find("expected 11 fields"), std::string::npos);
}

// A results file is read whole; a missing one, one that is not a results CSV
// and one with no rows are refused naming the file.
TEST(CsvTest, LoadResultsNamesTheFileItRefuses) {
  auto dir = MakeTempDir("load-results-");
  ASSERT_TRUE(dir.ok()) << dir.status().ToString();
  const std::string good = *dir + "/good.csv", empty = *dir + "/empty.csv",
                    other = *dir + "/other.csv";
  ASSERT_TRUE(WriteFile(good, ToCsv(Rows())).ok());
  ASSERT_TRUE(WriteFile(empty, CsvHeader() + "\n").ok());
  ASSERT_TRUE(WriteFile(other, "name,value\nx,1\n").ok());
  auto rows = LoadResults(good);
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  EXPECT_EQ(rows->size(), 4u);
  auto missing = LoadResults(*dir + "/missing.csv");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("missing.csv"), std::string::npos);
  for (const std::string& bad : {empty, other}) {
    auto r = LoadResults(bad);
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(r.status().message().find(bad), std::string::npos) << r.status().message();
  }
  std::filesystem::remove_all(*dir);
}

ReportInput Input() {
  ReportInput in;
  in.title = "Learning <test>";
  in.name = "learning_test";
  in.k = 5;
  in.ours = Summarize(Rows());
  std::vector<RoundRow> base = Rows();
  for (RoundRow& r : base) r.successes = 1;
  in.baseline = Summarize(base);
  in.thesis = {0, 1};
  in.explorer = {2, 2};
  return in;
}

TEST(SummaryTest, PoolsSeedsPerRound) {
  const auto s = Summarize(Rows());
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].round, 1);
  EXPECT_EQ(s[0].seeds, 2);
  EXPECT_EQ(s[0].successes, 2);
  EXPECT_EQ(s[0].trials, 10);
  EXPECT_DOUBLE_EQ(s[0].mean_successes, 1.0);
  EXPECT_DOUBLE_EQ(s[1].rate, 1.0);
  EXPECT_NEAR(s[1].ci.low, Wilson(10, 10).low, 1e-12);
  // The two seeds agree in both rounds: the interval over seeds is the pooled one.
  EXPECT_DOUBLE_EQ(s[0].design_effect, 1.0);
  EXPECT_NEAR(s[0].seed_ci.low, s[0].ci.low, 1e-12);

  std::vector<RoundRow> apart = Rows();
  apart[0].successes = 0;  // round 1: seed 1 0 of 5,
  apart[2].successes = 5;  // seed 2 5 of 5
  const auto t = Summarize(apart);
  EXPECT_GT(t[0].design_effect, 1.0);
  EXPECT_LT(t[0].seed_ci.low, t[0].ci.low);
  EXPECT_GT(t[0].seed_ci.high, t[0].ci.high);
}

TEST(MarkdownTest, TableHasOursBaselineAndThesis) {
  const std::string md = MarkdownReport(Input());
  EXPECT_NE(
      md.find("| round | ours (of 5) | ours success [95% CI] | ours [95% CI over "
              "seeds] | baseline (of 5) | baseline success [95% CI] | baseline [95% "
              "CI over seeds] | thesis (of 5) | AIBO Explorer (of 5) |\n"
              "|---|---|---|---|---|---|---|---|---|\n"),
      std::string::npos)
      << md;
  EXPECT_NE(
      md.find("| 1 | 1.00 | 20% [6%, 51%] | [6%, 51%] | 1.00 | 20% [6%, 51%] | [6%, "
              "51%] | 0 | 2 |"),
      std::string::npos)
      << md;
  EXPECT_NE(md.find("| 2 | 5.00 | 100% [72%, 100%] | [72%, 100%] |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("The seeds' design effect per round: ours 1.00, 1.00; baseline 1.00, "
                    "1.00.\n"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("(learning_test.png)"), std::string::npos);
}

TEST(SvgTest, PlotHasEverySeriesAndEscapesText) {
  const std::string svg = SvgPlot(Input());
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find("Learning &lt;test&gt;"), std::string::npos);
  EXPECT_NE(svg.find("ours (95% CI over seeds)"), std::string::npos);
  EXPECT_NE(svg.find("baseline (95% CI over seeds)"), std::string::npos);
  EXPECT_NE(svg.find("thesis (AIBO)"), std::string::npos);
  EXPECT_NE(svg.find("AIBO Explorer"), std::string::npos);
}

TEST(MarkdownTest, GivesEachRoundsDesignEffect) {
  std::vector<RoundRow> apart = Rows();
  apart[0].successes = 0;  // round 1: seed 1 0 of 5, seed 2 5 of 5: the seeds'
  apart[2].successes = 5;  // variance 2 * 12.5 / 100 over 0.25 / 10
  ReportInput in = Input();
  in.ours = Summarize(apart);
  in.baseline.reset();
  const std::string md = MarkdownReport(in);
  EXPECT_NE(md.find("The seeds' design effect per round: ours 10.00, 1.00.\n"),
            std::string::npos)
      << md;
}

TEST(SvgTest, ErrorBarsAreTheIntervalOverSeeds) {
  std::vector<RoundRow> apart = Rows();
  apart[0].successes = 0;
  apart[2].successes = 5;
  ReportInput in = Input();
  in.ours = Summarize(apart);
  in.baseline.reset();
  const std::string svg = SvgPlot(in);
  // The plot area runs from y = 50 (100%) down 330 pixels to 0%.
  auto y = [](double rate) {
    std::ostringstream o;
    o << "y1=\"" << 50 + (1.0 - rate) * 330 << "\"";
    return o.str();
  };
  ASSERT_GT(in.ours[0].design_effect, 1.0);
  EXPECT_NE(svg.find(y(in.ours[0].seed_ci.low)), std::string::npos) << svg;
  EXPECT_EQ(svg.find(y(in.ours[0].ci.low)), std::string::npos) << svg;
}

TEST(PngTest, RendersTheSvg) {
  char dir[] = "/tmp/teacher-report-XXXXXX";
  ASSERT_NE(mkdtemp(dir), nullptr);
  const std::string svg = std::string(dir) + "/plot.svg";
  const std::string png = std::string(dir) + "/plot.png";
  ASSERT_TRUE(WriteFile(svg, SvgPlot(Input())).ok());
  const Status s = RenderPng(svg, png);
  ASSERT_TRUE(s.ok()) << s.ToString();
  std::ifstream in(png, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  const Status missing = RenderPng(std::string(dir) + "/none.svg", png);
  EXPECT_FALSE(missing.ok());
  std::system(("rm -rf " + std::string(dir)).c_str());
}

// Rows of one seed and round, `successes` of 4 evaluations.
std::string OneRoundCsv(int successes) {
  RoundRow r;
  r.seed = 1;
  r.round = 1;
  r.successes = successes;
  r.evaluations = 4;
  return ToCsv({r});
}

TEST(WriteReportsTest, ComparesWithTheNamedBaseline) {
  char dir[] = "/tmp/teacher-report-XXXXXX";
  ASSERT_NE(mkdtemp(dir), nullptr);
  const std::string out(dir);
  const std::string path =
      std::string(AIBO_SOURCE_DIR) + "/tests/clients/teacher/small_sequence.toml";
  ASSERT_TRUE(WriteFile(out + "/small_sequence-far.csv", OneRoundCsv(1)).ok());
  ASSERT_TRUE(WriteFile(out + "/small_sequence-baseline.csv", OneRoundCsv(4)).ok());
  ASSERT_TRUE(WriteFile(out + "/small_sequence-baseline-far.csv", OneRoundCsv(2)).ok());
  auto ours = LoadScenario(path, {});
  ASSERT_TRUE(ours.ok()) << ours.status().ToString();

  ASSERT_TRUE(
      WriteReports(*ours, out, "small_sequence-far", "small_sequence-baseline-far").ok());
  auto md = ReadFile(out + "/small_sequence-far.md");
  ASSERT_TRUE(md.ok());
  EXPECT_NE(md->find("| 1 | 1.00 | 25% "), std::string::npos) << *md;
  EXPECT_NE(md->find("| 2.00 | 50% "), std::string::npos) << "the far baseline:\n" << *md;
  EXPECT_EQ(md->find("| 4.00 | 100% "), std::string::npos) << *md;

  // Without a name, the scenario's own baseline.
  ASSERT_TRUE(WriteReports(*ours, out, "small_sequence-far").ok());
  md = ReadFile(out + "/small_sequence-far.md");
  ASSERT_TRUE(md.ok());
  EXPECT_NE(md->find("| 4.00 | 100% "), std::string::npos) << *md;

  // A baseline learner's run is labelled as the baseline, whatever its name.
  auto baseline = LoadScenario(path, {"learner.kind=\"baseline\""});
  ASSERT_TRUE(baseline.ok()) << baseline.status().ToString();
  ASSERT_TRUE(WriteReports(*baseline, out, "small_sequence-baseline-far").ok());
  md = ReadFile(out + "/small_sequence-baseline-far.md");
  ASSERT_TRUE(md.ok());
  EXPECT_NE(md->find("Learner: preference baseline"), std::string::npos) << *md;
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace aibo::teacher
