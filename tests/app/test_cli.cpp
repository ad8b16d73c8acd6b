// The command line as a user meets it: exit codes, messages with file and line, and no
// output file when the input is bad.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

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
  EXPECT_NE(r.out.find("000000,done,0.3"), std::string::npos) << r.out;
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
  const std::string stl_set = " --set cell.bottom_stl=meshes/bottom.stl --set cell.top_stl=meshes/top.stl"
                              " --set cell.lid_stl=meshes/lid.stl";
  r = run("case '" + kSmallCase + "'" + stl_set + " -q -o stl.h5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cofsweep::store::ArchiveReader archive((dir_ / "stl.h5").string());
  EXPECT_EQ(archive.rows()[0].status, cofsweep::store::CaseStatus::Done);
  EXPECT_NEAR(archive.rows()[0].sigma_steady_pa, 2000.0, 100.0);

  write("meshes/lid.stl", "solid lid\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n"
                          "   vertex 2 0 0\n  endloop\n endfacet\nendsolid lid\n");
  r = run("case '" + kSmallCase + "'" + stl_set + " -q -o broken.h5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("lid.stl"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("degenerate"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "broken.h5"));
}

}  // namespace
