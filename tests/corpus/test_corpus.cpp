// The bad-input corpus (tests/corpus/MANIFEST): every malformed config, sweep, measured
// CSV, STL and archive must end with exit code 2, a message naming the file (and the
// line where there is one) and saying what is wrong, and no output file.
#include <gtest/gtest.h>

#include <hdf5.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "store/archive.h"
#include "config/stl.h"
#include "test_files.h"

namespace {

namespace fs = std::filesystem;

const fs::path kCorpus = fs::path(COFSWEEP_TEST_DATA_DIR).parent_path() / "corpus";
const std::string kSmallCase = std::string(COFSWEEP_TEST_DATA_DIR) + "/small-case.toml";

struct Entry {
  std::string command, file;
  long line = 0;
  std::string words;
  int manifest_line = 0;
};

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

std::vector<Entry> manifest() {
  std::ifstream in(kCorpus / "MANIFEST");
  std::vector<Entry> entries;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (trim(line).empty() || trim(line)[0] == '#') continue;
    std::vector<std::string> fields;
    std::stringstream s(line);
    std::string f;
    while (std::getline(s, f, '|')) fields.push_back(trim(f));
    if (fields.size() != 4) {
      ADD_FAILURE() << "MANIFEST line " << n << " has " << fields.size() << " fields";
      continue;
    }
    entries.push_back({fields[0], fields[1], std::stol(fields[2]), fields[3], n});
  }
  return entries;
}

using cofsweep::test::slurp;

class Corpus : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = std::make_unique<cofsweep::test::TempDir>("corpus");
    dir_ = folder_->path();
    fs::create_directories(dir_ / "generated");
    make_generated_inputs();
  }
  static void TearDownTestSuite() { folder_.reset(); }

  static int run(const std::string& args) {
    const std::string cmd = "cd '" + dir_.string() + "' && '" COFSWEEP_BINARY "' " + args + " >stdout 2>stderr";
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  // The inputs that are easier made than stored: a sparse 1.1 GiB CSV, meshes derived
  // from the generated cell, damaged archives.
  static void make_generated_inputs() {
    const fs::path g = dir_ / "generated";
    {
      std::ofstream(g / "huge.csv") << "# cofsweep-measured: 1\n";
      fs::resize_file(g / "huge.csv", (1ull << 30) + (100ull << 20));
    }
    ASSERT_EQ(run("export-mesh '" + kSmallCase + "' -o good"), 0) << slurp(dir_ / "stderr");
    cofsweep::dem::TriangleSoup cup = cofsweep::config::read_stl((dir_ / "good/bottom.stl").string());
    cofsweep::dem::TriangleSoup open_cup;
    for (const auto& t : cup) {
      if (!(t[0].z == 0 && t[1].z == 0 && t[2].z == 0)) open_cup.push_back(t);  // drop the floor
    }
    cofsweep::config::write_stl_ascii((g / "cup-without-floor.stl").string(), "cup", open_cup);
    cofsweep::dem::TriangleSoup lid = cofsweep::config::read_stl((dir_ / "good/lid.stl").string());
    for (auto& t : lid)
      for (auto& v : t) v.x *= 1.3, v.y *= 1.3;
    cofsweep::config::write_stl_ascii((g / "lid-larger-than-ring.stl").string(), "lid", lid);

    hid_t f = H5Fcreate((g / "archive-foreign.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    H5Fclose(f);
    cofsweep::store::CaseRow row;
    row.case_id = "000000";
    for (const char* name : {"archive-wrong-version.h5", "archive-truncated.h5"}) {
      auto w = cofsweep::store::ArchiveWriter::create((g / name).string(), "", cofsweep::store::standard_layout(), {row}, true);
      cofsweep::shear::CaseResult r;
      r.shear.time_s.assign(5000, 1.0);
      for (auto* v : {&r.shear.displacement_m, &r.shear.shear_force_n, &r.shear.shear_stress_pa,
                      &r.shear.contact_area_m2, &r.shear.normal_force_n, &r.shear.normal_stress_pa,
                      &r.shear.lid_position_m, &r.shear.kinetic_energy_j, &r.shear.particle_count}) {
        v->assign(5000, 2.0);
      }
      w.write_case(0, row, cofsweep::shear::CaseParameters{}, r);
    }
    f = H5Fopen((g / "archive-wrong-version.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    hid_t attr = H5Aopen(f, "format_version", H5P_DEFAULT);
    const long long unknown = 99;
    H5Awrite(attr, H5T_NATIVE_LLONG, &unknown);
    H5Aclose(attr);
    H5Fclose(f);
    fs::resize_file(g / "archive-truncated.h5", fs::file_size(g / "archive-truncated.h5") / 3);
  }

  static fs::path dir_;
  static std::unique_ptr<cofsweep::test::TempDir> folder_;

 public:
  static const fs::path& folder() { return dir_; }
};

fs::path Corpus::dir_;
std::unique_ptr<cofsweep::test::TempDir> Corpus::folder_;

std::string input_path(const std::string& file) {
  return file.rfind("generated/", 0) == 0 ? (Corpus::folder() / file).string()
                                          : (kCorpus / file).string();
}

TEST_F(Corpus, EveryBadInputIsRefusedWithFileLineAndReasonAndNoOutput) {
  const auto entries = manifest();
  ASSERT_GE(entries.size(), 40u);
  for (const auto& e : entries) {
    const std::string in = input_path(e.file);
    std::string args;
    if (e.command == "case") args = "case '" + in + "' -q -o out.h5";
    else if (e.command == "sweep") args = "run '" + in + "' -q -o out.h5";
    else if (e.command == "measured") args = "measured '" + in + "'";
    else if (e.command == "mesh") args = "mesh '" + in + "'";
    else if (e.command == "summary") args = "summary '" + in + "'";
    else if (e.command == "merge") args = "merge '" + in + "' -o out.h5";
    else if (e.command == "cup" || e.command == "lid") {
      const std::string cup = e.command == "cup" ? in : "good/bottom.stl";
      const std::string lid = e.command == "lid" ? in : "good/lid.stl";
      args = "case '" + kSmallCase + "' --set cell.bottom_stl=" + cup + " --set cell.top_stl=good/top.stl --set cell.lid_stl=" +
             lid + " -q -o out.h5";
    } else {
      ADD_FAILURE() << "MANIFEST line " << e.manifest_line << ": unknown command " << e.command;
      continue;
    }
    const int code = run(args);
    const std::string err = slurp(dir_ / "stderr");
    EXPECT_EQ(code, 2) << e.file << ": " << err;
    const std::string where = e.line > 0 ? in + ":" + std::to_string(e.line) + ":" : in;
    EXPECT_NE(err.find(where), std::string::npos) << e.file << " must be named" << (e.line ? " with its line" : "")
                                                  << ", got: " << err;
    EXPECT_NE(err.find(e.words), std::string::npos) << e.file << ": expected '" << e.words << "', got: " << err;
    EXPECT_FALSE(fs::exists(dir_ / "out.h5")) << e.file << " left an output file";
    fs::remove(dir_ / "out.h5");
    // The commands that write an archive must not touch an existing one either, even
    // when told to replace it (--force): bad input is found before anything is written.
    if (args.find("-o out.h5") != std::string::npos) {
      const std::string sentinel = "an archive from an earlier run\n";
      std::ofstream(dir_ / "out.h5") << sentinel;
      EXPECT_EQ(run(args + " --force"), 2) << e.file << ": " << slurp(dir_ / "stderr");
      EXPECT_EQ(slurp(dir_ / "out.h5"), sentinel) << e.file << " modified an existing output file";
      fs::remove(dir_ / "out.h5");
    }
  }
}

}  // namespace
