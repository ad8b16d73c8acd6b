// The command line as a user meets it: exit codes, messages with file and line, and no
// output file when the input is bad.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "measured/measured_csv.h"

#include "store/archive.h"
#include "test_files.h"

namespace {

namespace fs = std::filesystem;
using cofsweep::test::slurp;

using cofsweep::test::CommandResult;
class Cli : public cofsweep::test::CommandTest {};

const std::string kSmallCase = std::string(COFSWEEP_TEST_DATA_DIR) + "/small-case.toml";

TEST_F(Cli, BadConfigExitsWithTwoNamesTheLineAndWritesNothing) {
  write("bad.toml", "[contact]\nsliding_friction = 0.2\nrestitution = 2.0\n");
  const CommandResult r = run("case bad.toml -o out.h5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.toml:3: 'contact.restitution' = 2.0 must be in (0, 1]"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out.h5"));
}

TEST_F(Cli, BadSetAndMissingFileExitWithTwo) {
  CommandResult r = run("case '" + kSmallCase + "' --set mu=abc -o out.h5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--set: contact.sliding_friction=abc: 'abc' is not a number"), std::string::npos) << r.err;
  r = run("case missing.toml -o out.h5");
  EXPECT_EQ(r.exit_code, 2);
  r = run("frobnicate");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(fs::exists(dir_ / "out.h5"));
}

TEST_F(Cli, SmallCaseRunsWritesAnArchiveAndRefusesToOverwriteIt) {
  CommandResult r = run("case '" + kSmallCase + "' --set mu=0.3 -q -o out.h5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("ns per particle-step"), std::string::npos) << r.out;
  ASSERT_TRUE(fs::exists(dir_ / "out.h5"));
  const cofsweep::store::ArchiveReader archive((dir_ / "out.h5").string());
  ASSERT_EQ(archive.rows().size(), 1u);
  EXPECT_EQ(archive.rows()[0].status, cofsweep::store::CaseStatus::Done);
  EXPECT_EQ(archive.rows()[0].parameters[0], 0.3);
  EXPECT_NE(archive.config_text().find("--set mu=0.3"), std::string::npos);
  EXPECT_NE(archive.config_text().find("sliding_friction = 0.3"), std::string::npos);
  const auto size = fs::file_size(dir_ / "out.h5");
  r = run("case '" + kSmallCase + "' -q -o out.h5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--force"), std::string::npos);
  EXPECT_EQ(fs::file_size(dir_ / "out.h5"), size);
  r = run("summary out.h5 --csv");
  EXPECT_EQ(r.exit_code, 0);
  // The case id as text, every number with full precision: it reads back exactly.
  EXPECT_NE(r.out.find("\n\"000000\",done,0.3,"), std::string::npos) << r.out;
  auto split = [](const std::string& text, char at) {
    std::vector<std::string> parts;
    std::istringstream in(text);
    for (std::string part; std::getline(in, part, at);) parts.push_back(part);
    return parts;
  };
  const std::vector<std::string> lines = split(r.out, '\n');
  ASSERT_EQ(lines.size(), 2u) << r.out;
  const std::vector<std::string> names = split(lines[0], ','), fields = split(lines[1], ',');
  ASSERT_EQ(names.size(), fields.size()) << r.out;
  const auto field = [&](const std::string& name) {
    return fields[std::find(names.begin(), names.end(), name) - names.begin()];
  };
  EXPECT_EQ(std::stod(field("tau_steady_pa")), archive.rows()[0].tau_steady_pa);
  EXPECT_EQ(std::stod(field("wall_s")), archive.rows()[0].wall_s);
  EXPECT_EQ(field("seed"), "1");
}

TEST_F(Cli, ParamsListsEveryKeyAndItsTomlLoads) {
  CommandResult r = run("params");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("contact.sliding_friction (mu)"), std::string::npos);
  r = run("params --toml");
  ASSERT_EQ(r.exit_code, 0);
  write("defaults.toml", r.out);
  r = run("export-mesh defaults.toml -o meshes");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / "meshes" / "lid.stl"));
}

TEST_F(Cli, CaseFailureExitsWithOneAndWritesNothing) {
  const CommandResult r = run("case '" + kSmallCase + "' --set wall_time_limit_s=0.01 -q -o out.h5");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("wall-time limit"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out.h5"));
}

}  // namespace

namespace {

// A user's own geometry: the generated cell written as STL and read back runs the same
// case (the tau of one run is chaotic, so the check is that it runs and holds sigma).
TEST_F(Cli, CaseRunsOnStlMeshesAndBrokenStlIsRefused) {
  CommandResult r = run("export-mesh '" + kSmallCase + "' -o meshes");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string stl_set =
      " --set cell.bottom_stl=meshes/bottom.stl --set cell.top_stl=meshes/top.stl"
      " --set cell.lid_stl=meshes/lid.stl";
  r = run("case '" + kSmallCase + "'" + stl_set + " -q -o stl.h5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cofsweep::store::ArchiveReader archive((dir_ / "stl.h5").string());
  EXPECT_EQ(archive.rows()[0].status, cofsweep::store::CaseStatus::Done);
  EXPECT_NEAR(archive.rows()[0].sigma_steady_pa, 2000.0, 100.0);

  write("meshes/lid.stl",
        "solid lid\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n"
        "   vertex 2 0 0\n  endloop\n endfacet\nendsolid lid\n");
  r = run("case '" + kSmallCase + "'" + stl_set + " -q -o broken.h5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("lid.stl"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("degenerate"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "broken.h5"));
}

}  // namespace

namespace {

const std::string kTinySweep = std::string(COFSWEEP_TEST_DATA_DIR) + "/tiny-sweep.toml";
const std::string kConfigs = std::string(COFSWEEP_TEST_DATA_DIR) + "/../../configs";

// A shell script in the test's folder (for redirections the plain run() cannot do):
// stdout and stderr captured as with run().
CommandResult shell(const fs::path& dir, const std::string& script) {
  return cofsweep::test::run_in(dir, "/bin/sh", "-c '" + script + "'");
}

// Every output is checked before the work and after each write: a missing folder is
// bad input (exit 2, nothing run), a write that fails (a full disk, here a file size
// limit or /dev/full) exits 1 with the reason and leaves no file; never "written".
TEST_F(Cli, AWriteThatFailsIsAnErrorAndLeavesNoFile) {
  const std::string bin = "\"" COFSWEEP_BINARY "\"";
  CommandResult r = run("case '" + kSmallCase + "' -q -o /missing/dir/a.h5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("/missing/dir/a.h5: cannot write here: the folder '/missing/dir' does not exist"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.out.find("tau_steady"), std::string::npos) << "refused before the case ran";
  r = run("run '" + kTinySweep + "' -q -o /missing/dir/t.h5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("/missing/dir/t.h5: cannot write here"), std::string::npos) << r.err;
  r = run("export-mesh '" + kSmallCase + "' -o /proc/meshes");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("/proc/meshes: cannot create the folder"), std::string::npos) << r.err;

  ASSERT_EQ(run("case '" + kSmallCase + "' -q -o a.h5").exit_code, 0);
  r = run("plot a.h5 -o /missing/dir/p.svg");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("written"), std::string::npos) << r.out;

  // A size limit of 8 blocks (4 KB): the SVG and the archives do not fit.
  const std::string limited = "trap \"\" XFSZ; ulimit -f 8; exec " + bin;
  r = shell(dir_.path(), limited + " plot a.h5 -o p.svg");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("p.svg: cannot write: File too large"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("written"), std::string::npos) << r.out;
  r = shell(dir_.path(), limited + " merge a.h5 -o merged.h5");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cannot write: File too large"), std::string::npos) << r.err;
  r = shell(dir_.path(), limited + " case \"" + kSmallCase + "\" -q -o b.h5");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cannot write: File too large"), std::string::npos) << r.err;
  for (const auto& entry : fs::directory_iterator(dir_.path())) {
    const std::string name = entry.path().filename().string();
    EXPECT_TRUE(name == "a.h5" || name == "stdout" || name == "stderr") << "left behind: " << name;
  }

  r = shell(dir_.path(), bin + " summary --csv a.h5 >/dev/full");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cannot write to standard output: No space left on device"), std::string::npos) << r.err;
  r = shell(dir_.path(), bin + " --help >/dev/full");
  EXPECT_EQ(r.exit_code, 1);
}

TEST_F(Cli, SetTakesOneValueSoTheConfigAfterItIsTheConfig) {
  const CommandResult r = run("run --dry-run --set sweep.seeds=1 '" + kTinySweep + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("sweep tiny: 2 cases"), std::string::npos) << r.out;
}

TEST_F(Cli, AMistypedCommandGetsTheNearestOne) {
  CommandResult r = run("sumary a.h5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown command 'sumary'; did you mean 'summary'?"), std::string::npos) << r.err;
  r = run("export-msh x");
  EXPECT_NE(r.err.find("did you mean 'export-mesh'?"), std::string::npos) << r.err;
  r = run("frobnicate");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown command 'frobnicate' (commands: run, fit, diagnose, case, summary"), std::string::npos) << r.err;
}

TEST_F(Cli, VersionWithDashVAndExitCodesInTheHelp) {
  const CommandResult v = run("-V"), version = run("--version");
  EXPECT_EQ(v.exit_code, 0);
  EXPECT_EQ(v.out, version.out);
  EXPECT_EQ(v.out.rfind("cofsweep ", 0), 0u) << v.out;
  EXPECT_NE(v.out.find("(contact loop: "), std::string::npos) << v.out;
  // COFSWEEP_SIMD=default forces the contact loop's baseline code path; another value is
  // bad input.
  const std::string binary = std::string("'") + COFSWEEP_BINARY + "'";
  const CommandResult forced = cofsweep::test::run_in(dir_.path(), "env", "COFSWEEP_SIMD=default " + binary + " -V");
  EXPECT_NE(forced.out.find("(contact loop: default;"), std::string::npos) << forced.out;
  const CommandResult bad = cofsweep::test::run_in(dir_.path(), "env", "COFSWEEP_SIMD=wide " + binary + " -V");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("COFSWEEP_SIMD='wide': expected 'default'"), std::string::npos) << bad.err;
  const CommandResult help = run("--help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* code :
       {"Exit codes: 0 done; 1 a case failed, or an output could not be written", "2 bad input", "3 interrupted"}) {
    EXPECT_NE(help.out.find(code), std::string::npos) << code << "\n" << help.out;
  }
}

TEST_F(Cli, DryRunListsTheCasesAndRunsNothing) {
  CommandResult r = run("run --dry-run '" + kTinySweep + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* id : {"000000", "000005"})
    EXPECT_NE(r.out.find(std::string("\n") + id + " "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sweep tiny: 6 cases, archive tiny.h5; 6 to run; nothing was run"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "tiny.h5"));
  r = run("run --dry-run --shard 1/2 '" + kTinySweep + "'");
  EXPECT_NE(r.out.find("3 cases in shard 1/2, archive tiny-shard1.h5"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("\n000000 "), std::string::npos) << r.out;

  // With --resume: what an existing archive has done and what a resume would run.
  ASSERT_EQ(run("run '" + kTinySweep + "' --set sweep.seeds=1 --shard 0/2 -q -o one.h5").exit_code, 0);
  r = run("run --dry-run '" + kTinySweep + "' --set sweep.seeds=1 --resume -o one.h5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("not in the archive"), std::string::npos) << r.out;
  r = run("run --dry-run '" + kTinySweep + "' --set sweep.seeds=1 --shard 0/2 --resume -o one.h5");
  EXPECT_NE(r.out.find("done\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(exists: resuming); 0 to run"), std::string::npos) << r.out;
}

TEST_F(Cli, ExportMeshTakesASweepConfigAndItsCases) {
  CommandResult r = run("export-mesh '" + kTinySweep + "' -o tiny");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("(case 000000 of sweep 'tiny')"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(dir_ / "tiny" / "lid.stl"));
  // The cell-size sweep: the cells of its cases differ, --case picks one.
  r = run("export-mesh '" + kConfigs + "/cell-size.toml' -o first");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("the cell differs between its cases, --case picks another"), std::string::npos) << r.out;
  ASSERT_EQ(run("export-mesh '" + kConfigs + "/cell-size.toml' --case 000007 -o last").exit_code, 0);
  EXPECT_NE(slurp(dir_ / "first" / "bottom.stl"), slurp(dir_ / "last" / "bottom.stl"));
  r = run("export-mesh '" + kTinySweep + "' --case 000099 -o x");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no case '000099' in sweep 'tiny' (000000 .. 000005)"), std::string::npos) << r.err;
  r = run("export-mesh '" + kSmallCase + "' --case 000001 -o x");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--case picks a case of a sweep config"), std::string::npos) << r.err;
}

// --resume and merge compare what the configs resolve to, not their text: the same
// file named another way is the same sweep; a changed value is refused, naming it.
TEST_F(Cli, ResumeAndMergeCompareTheResolvedConfigNotItsPath) {
  fs::copy_file(kTinySweep, dir_ / "tiny.toml");
  const std::string one_seed = " --set sweep.seeds=1 -q";
  ASSERT_EQ(run("run tiny.toml --shard 0/2 -o s0.h5" + one_seed).exit_code, 0);
  CommandResult r = run("run ./tiny.toml --shard 0/2 --resume -o s0.h5" + one_seed);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = run("run '" + (dir_ / "tiny.toml").string() + "' --shard 0/2 --resume -o s0.h5" + one_seed);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = run("run tiny.toml --shard 0/2 --resume -o s0.h5 --set servo.sigma_pre_pa=1500" + one_seed);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("different sweep config: servo.sigma_pre_pa is 2000.0 in the archive, 1500.0 now"),
            std::string::npos)
      << r.err;

  ASSERT_EQ(run("run ./tiny.toml --shard 1/2 -o s1.h5" + one_seed).exit_code, 0);
  r = run("merge s0.h5 s1.h5 -o all.h5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cofsweep::store::ArchiveReader all((dir_ / "all.h5").string());
  ASSERT_EQ(all.rows().size(), 2u);
  for (const auto& row : all.rows()) EXPECT_EQ(row.status, cofsweep::store::CaseStatus::Done) << row.case_id;
  ASSERT_EQ(run("run tiny.toml --shard 1/2 -o other.h5 --set sweep.retries=2" + one_seed).exit_code, 0);
  r = run("merge s0.h5 other.h5 -o bad.h5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("other.h5: is not a shard of the same sweep as s0.h5: sweep.retries is 0 there, 2 here"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "bad.h5"));
}

}  // namespace

namespace {

// The first python3 with h5py and pandas ("" if none: the README test is skipped).
std::string python_with_h5py_and_pandas() {
  for (const char* python : {"python3", "/usr/bin/python3"}) {
    const std::string probe = std::string(python) + " -c 'import h5py, pandas' >/dev/null 2>&1";
    if (std::system(probe.c_str()) == 0) return python;
  }
  return {};
}

// The Python snippet of README.md ("Reading an archive") runs as written on an archive
// of a sweep and on its `summary --csv`: strings decoded, integers as integers, the
// displacement found as the shear series' dimension scale, the case id kept as text.
// A sweep over a sub-model (archive format 4): the model's name in every view of the
// cases, and the two models never averaged together.
TEST_F(Cli, ASweepOverARollingModelReadsBackByName) {
  std::string config = slurp(kTinySweep);
  const std::string axis = "mu = [0.1, 0.3]";
  ASSERT_NE(config.find(axis), std::string::npos);
  config.replace(config.find(axis), axis.size(), "rolling_model = [\"none\", \"epsd2\"]");
  write("rolling.toml", config + "\n[contact]\nrolling_friction = 0.1\n");
  CommandResult r = run("run --dry-run rolling.toml --set sweep.seeds=1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("rolling_model"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("epsd2"), std::string::npos) << r.out;
  ASSERT_EQ(run("run rolling.toml --set sweep.seeds=2 -q -o rolling.h5").exit_code, 0);
  r = run("summary rolling.h5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("swept: rolling_model"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  none "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  epsd2 "), std::string::npos) << r.out;
  // One seed mean per model, not one over both.
  std::size_t means = 0;
  for (auto at = r.out.find("mean over 2 seeds"); at != std::string::npos; at = r.out.find("mean over 2", at + 1)) {
    ++means;
  }
  EXPECT_EQ(means, 2u) << r.out;
  EXPECT_EQ(r.out.find("mean over 4"), std::string::npos) << r.out;
  r = run("summary --csv rolling.h5");
  EXPECT_NE(r.out.find(",rolling_model,"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(",\"epsd2\","), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(",\"none\","), std::string::npos) << r.out;
  ASSERT_EQ(run("plot rolling.h5 --mean -o rolling.svg").exit_code, 0);
  const std::string svg = slurp(dir_ / "rolling.svg");
  EXPECT_NE(svg.find("rolling_model=none"), std::string::npos);
  EXPECT_NE(svg.find("rolling_model=epsd2"), std::string::npos);
}

// A disk that fills during a sweep (a small tmpfs, mounted in a user and mount namespace
// of its own: `unshare -rm`, no privileges needed): the run stops saying the disk is full,
// and --resume, once there is room, keeps every case that finished: those in the archive
// and those in the journal. One commit per case (commit_interval_s 0.001, one process),
// so where the disk fills depends on sizes only: at 900 kB the archive's spare does not fit
// (the disk is full before the first commit: nothing is in the archive, the finished case
// is in the journal alone); at 1600 kB three commits land first (measured: the same in
// every run).
TEST_F(Cli, AFullDiskBeforeAndAfterTheFirstCommitLosesNoFinishedCase) {
  const std::string script = write("full-disk.sh", R"(set -u
D="$1"; C="$3"; SWEEP="$4"; LOG="$5"
mkdir -p "$D" && mount -t tmpfs -o size="$2" tmpfs "$D" || exit 77
cd "$D"
"$C" run "$SWEEP" -q --set sweep.commit_interval_s=0.001 -o t.h5 2> "$LOG.first"; echo $? > "$LOG.rc"
"$C" summary t.h5 > "$LOG.summary" 2>&1
mount -o remount,size=64m "$D"
"$C" run "$SWEEP" --set sweep.commit_interval_s=0.001 --resume -o t.h5 2> "$LOG.resume"
"$C" summary t.h5 > "$LOG.final" 2>&1
)");
  auto number_before = [](const std::string& text, const std::string& words) {
    const auto at = text.find(words);
    if (at == std::string::npos) return -1;
    auto begin = at;
    while (begin > 0 && std::isdigit(static_cast<unsigned char>(text[begin - 1]))) --begin;
    return begin == at ? -1 : std::stoi(text.substr(begin, at - begin));
  };
  for (const std::string size : {"900k", "1600k"}) {
    SCOPED_TRACE(size);
    const std::string log = (dir_ / ("log-" + size)).string();
    const CommandResult r =
        cofsweep::test::run_in(dir_.path(), "unshare",
                               "-rm bash '" + script + "' '" + (dir_ / ("disk-" + size)).string() + "' " + size +
                                   " '" COFSWEEP_BINARY "' '" + kTinySweep + "' '" + log + "'");
    if (r.exit_code == 77 || !fs::exists(log + ".rc")) {
      GTEST_SKIP() << "no tmpfs in a user namespace here (unshare -rm): " << r.err;
    }
    EXPECT_NE(slurp(log + ".rc"), "0\n") << "the run stops";
    const std::string first = slurp(log + ".first"), summary = slurp(log + ".summary");
    EXPECT_NE(first.find("is full"), std::string::npos) << first;
    EXPECT_NE(first.find("continue with --resume"), std::string::npos) << first;
    const int in_archive = number_before(summary, " done,");
    const int in_journal = std::max(0, number_before(summary, " more results are in t.h5.journal"));
    ASSERT_GE(in_archive, 0) << summary;
    EXPECT_GE(in_archive + in_journal, 1) << summary;
    if (size == "900k") {
      EXPECT_EQ(in_archive, 0) << "full before the first commit\n" << summary;
      EXPECT_NE(first.find("no room for its spare copy yet"), std::string::npos) << first;
    } else {
      EXPECT_GE(in_archive, 1) << "full after the first commit\n" << summary;
    }
    const std::string resume = slurp(log + ".resume");
    EXPECT_EQ(number_before(resume, " done already"), in_archive + in_journal) << "no finished case lost\n" << resume;
    EXPECT_NE(slurp(log + ".final").find("6 cases (6 done, 0 failed"), std::string::npos) << slurp(log + ".final");
  }
}

TEST_F(Cli, TheReadmeSnippetReadsAnArchiveAsWritten) {
  const std::string python = python_with_h5py_and_pandas();
  if (python.empty()) GTEST_SKIP() << "no python3 with h5py and pandas (scripts/install-deps.sh installs them)";
  const std::string readme = slurp(std::string(COFSWEEP_TEST_DATA_DIR) + "/../../README.md");
  const auto section = readme.find("## Reading an archive");
  ASSERT_NE(section, std::string::npos);
  const auto begin = readme.find("```python\n", section), end = readme.find("```\n", begin + 10);
  ASSERT_NE(begin, std::string::npos);
  write("snippet.py", readme.substr(begin + 10, end - begin - 10));

  ASSERT_EQ(run("run '" + kTinySweep + "' --set sweep.seeds=1 -q -o cof.h5").exit_code, 0);
  ASSERT_EQ(shell(dir_.path(), "\"" COFSWEEP_BINARY "\" summary --csv cof.h5 > cof.csv").exit_code, 0);
  const CommandResult r = cofsweep::test::run_in(dir_.path(), python, "snippet.py");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("0  000000   done  0.1     1"), std::string::npos) << "decoded text, an integer seed\n" << r.out;
  EXPECT_NE(r.out.find("0.1 Pa against /case/000000/displacement_m"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0  000000"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("b'"), std::string::npos) << "bytes left undecoded\n" << r.out;
}

// --snapshots: the VTU files and the PVD collection read back with VTK's own reader
// (tests/app/check_snapshots.py, Debian's python3-vtk9) and checked against the archive
// (h5py) and the cell's STL files: particle counts, radii, positions inside the cell,
// the last snapshot equal to the archive's final packing, the meshes where they moved.
TEST_F(Cli, SnapshotsReadBackWithVtkAndMatchTheArchive) {
  CommandResult r = run("export-mesh '" + kSmallCase + "' -o stl");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // 0.6 mm of shear, a snapshot every 0.2 mm: at 0.2 and 0.4 mm (0.6 is the shear's end).
  // Radii spread by 10 %, so that their range is a range.
  r = run("case '" + kSmallCase +
          "' -q -o out.h5 --snapshots --snapshot-every-mm 0.2 --set particles.diameter_spread=0.1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("written 5 snapshots, out.snapshots/000000.pvd"), std::string::npos) << r.out;
  const CommandResult check = cofsweep::test::run_in(dir_.path(), COFSWEEP_SYSTEM_PYTHON,
                                                     "'" COFSWEEP_SNAPSHOT_CHECKER "' out.h5 stl 2 000000");
  EXPECT_EQ(check.exit_code, 0) << check.out << check.err
                                << "\n(needs python3-vtk9 and python3-h5py: scripts/install-deps.sh)";
  EXPECT_NE(check.out.find("1 case(s) checked, 0 failure(s)"), std::string::npos) << check.out;
  // With a shear-to-failure stage: one more snapshot at the stage's end, the final packing's state.
  r = run("case '" + kSmallCase +
          "' -q -o failure.h5 --snapshots --set 'failure.normal_stresses_pa=[700.0]' --set "
          "failure.max_displacement_m=4e-4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("written 4 snapshots, failure.snapshots/000000.pvd"), std::string::npos) << r.out;
  const CommandResult check_failure = cofsweep::test::run_in(dir_.path(), COFSWEEP_SYSTEM_PYTHON,
                                                             "'" COFSWEEP_SNAPSHOT_CHECKER "' failure.h5 stl 0 000000");
  EXPECT_EQ(check_failure.exit_code, 0) << check_failure.out << check_failure.err;
  // The archive keeps the final packing also without --snapshots.
  r = run("case '" + kSmallCase + "' -q -o plain.h5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "plain.snapshots"));
  const cofsweep::store::ArchiveReader plain((dir_ / "plain.h5").string());
  const auto packing = plain.read_final_packing("000000");
  ASSERT_TRUE(packing.has_value());
  EXPECT_EQ(static_cast<double>(packing->size()), plain.read_series("000000").find("particle_count")->back());
  EXPECT_EQ(packing->position_m.size(), 3 * packing->size());
}

TEST_F(Cli, SnapshotsThatCannotBeWrittenStopTheCaseBeforeItRuns) {
  write("out.snapshots", "a file where the snapshot folder goes");
  CommandResult r = run("case '" + kSmallCase + "' -q -o out.h5 --snapshots");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("error: out.snapshots: cannot create the snapshot folder"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out.h5"));
  r = run("case '" + kSmallCase + "' -q -o out.h5 --snapshot-every-mm 0.1");
  EXPECT_EQ(r.exit_code, 2) << "--snapshot-every-mm needs --snapshots";
  EXPECT_NE(r.err.find("--snapshots"), std::string::npos) << r.err;
}

}  // namespace

// export-measured as the generator of blind measurements (issue 23): nothing of the truth
// (archive path, case ids, seed, parameter values) in the file; the apparatus once for
// the file, the bed (bulk density, sample height) per test and the lid height per sample,
// read back by the importer's reader; cases of two ring speeds are not one apparatus.
TEST_F(Cli, ExportMeasuredWritesABlindFileWithTheApparatusAndTheBed) {
  std::string sweep = cofsweep::test::slurp(kTinySweep);
  sweep = sweep.substr(0, sweep.find("[sweep.axes]")) + "[sweep.axes]\nv_ring_m_s = [0.1, 0.2]\n";
  const std::string config = write("speeds.toml", sweep);
  ASSERT_EQ(run("run '" + config + "' --set sweep.seeds=1 -q -o truth.h5").exit_code, 0);
  CommandResult r = run("export-measured truth.h5 --case 000001 --noise 0.01 --noise-seed 4242 -o blind.csv");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string header;  // the metadata lines (the data are numbers and the test column)
  {
    std::istringstream in(cofsweep::test::slurp(dir_ / "blind.csv"));
    for (std::string line; std::getline(in, line) && line.starts_with("#");) header += line + "\n";
  }
  for (const char* leak : {"truth", "000001", "4242", "seed", "friction"}) {
    EXPECT_EQ(header.find(leak), std::string::npos) << "'" << leak << "' in\n" << header;
  }
  const cofsweep::measured::MeasuredData data = cofsweep::measured::read_measured_csv((dir_ / "blind.csv").string());
  EXPECT_EQ(data.metadata.at("cell_diameter_m"), "0.005");
  EXPECT_EQ(data.metadata.at("shear_velocity_m_s"), "0.2");  // the apparatus is stated, the truth is not
  EXPECT_DOUBLE_EQ(data.particle_diameter_m, 5e-4);
  ASSERT_FALSE(data.tests.empty());
  for (const auto& t : data.tests) EXPECT_EQ(t.id, "1");
  for (const auto& s : data.tests.front().samples) EXPECT_GT(s.lid_height_m, 1e-3);
  const std::string bed = data.metadata.at("instrument_level_1");
  EXPECT_NE(bed.find("rho_b_kg_m3="), std::string::npos) << bed;
  EXPECT_NE(bed.find("sample_height_m="), std::string::npos) << bed;
  // The solids fraction of the bed lies where a random packing of spheres in a small cell does.
  const double rho = std::stod(bed.substr(bed.find('=') + 1));
  EXPECT_GT(rho / 2500, 0.45) << bed;
  EXPECT_LT(rho / 2500, 0.66) << bed;
  r = run("export-measured truth.h5 -o both.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("another cell, ring speed or particle diameter"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "both.csv"));
}
