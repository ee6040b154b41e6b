#include "clients/teacher/report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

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
}

TEST(MarkdownTest, TableHasOursBaselineAndThesis) {
  const std::string md = MarkdownReport(Input());
  EXPECT_NE(md.find("| round | ours (of 5) | ours success [95% CI] | baseline (of 5) |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("AIBO Explorer (of 5)"), std::string::npos);
  EXPECT_NE(md.find("| 1 | 1.00 | 20% [6%, 51%] | 1.00 | 20% [6%, 51%] | 0 | 2 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| 2 | 5.00 | 100% [72%, 100%]"), std::string::npos) << md;
  EXPECT_NE(md.find("(learning_test.png)"), std::string::npos);
}

TEST(SvgTest, PlotHasEverySeriesAndEscapesText) {
  const std::string svg = SvgPlot(Input());
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find("Learning &lt;test&gt;"), std::string::npos);
  EXPECT_NE(svg.find("ours (95% CI)"), std::string::npos);
  EXPECT_NE(svg.find("baseline (95% CI)"), std::string::npos);
  EXPECT_NE(svg.find("thesis (AIBO)"), std::string::npos);
  EXPECT_NE(svg.find("AIBO Explorer"), std::string::npos);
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
      std::string(AIBO_SOURCE_DIR) + "/tests/teacher/small_sequence.toml";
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
