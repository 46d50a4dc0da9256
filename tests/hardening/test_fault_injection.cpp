// Fault injection: the programs write their outputs while the output folder is not writable, the
// file system is read-only, the disk fills up (a small tmpfs, or a file-size limit), or the
// process is SIGKILLed. Truth, in every case: each output path holds either its previous content
// byte for byte, or the complete output of an undisturbed run (byte for byte, the programs being
// deterministic), or nothing; never a truncated file that make would take as up to date. A
// refused write is also one line on stderr naming the output, exit status 1, and no file left.
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string>
#include <vector>

#include "tests/hardening/process.hpp"

using namespace endoproto::hardening;

namespace {

// Inputs shared by every case: a small and a big S-tube phantom scan, and their distance grids,
// made once in the build tree (tests run as separate processes, maybe at the same time).
const Made& inputs() {
  static const Made made = make_once("fault-inputs", {"phantom", "devoxelise"}, [](const fs::path& dir) {
    for (const auto& [name, size] : {std::pair<std::string, std::string>{"small", "24"}, {"big", "112"}}) {
      const auto a = run({program("phantom"), "--shape", "s-tube", "--size", size, "--spacing", "1", "--radius", "3",
                          "--out", dir / (name + ".mha"),
                          "--truth", dir / (name + "-truth"), "--threads", "2", "--quiet"});
      if (a.exit_code != 0) return "phantom: " + describe(a);
      const auto b = run({program("devoxelise"), dir / (name + ".mha"), "--mesh", dir / (name + "-mesh.vtp"),
                          "--grid", dir / (name + "-grid.nrrd"), "--threads", "2", "--quiet"});
      if (b.exit_code != 0) return "devoxelise: " + describe(b);
    }
    return std::string();
  });
  return made;
}

// One stage under test: its command writing into `out` from the input of size `which`.
struct Stage {
  std::string name;
  std::function<std::vector<std::string>(const fs::path& exe, const std::string& which, const fs::path& out)> argv;
  std::vector<std::string> outputs;  // file names it writes into `out`
};

void PrintTo(const Stage& s, std::ostream* os) { *os << s.name; }

std::vector<Stage> stages() {
  const auto in = [](const std::string& f) { return (inputs().dir / f).string(); };
  return {
      {"convert",
       [=](const fs::path& exe, const std::string& w, const fs::path& out) {
         return std::vector<std::string>{exe, in(w + ".mha"), out / "scan.nrrd", "--quiet"};
       },
       {"scan.nrrd"}},
      {"devoxelise",
       [=](const fs::path& exe, const std::string& w, const fs::path& out) {
         return std::vector<std::string>{exe, in(w + ".mha"), "--mesh", out / "mesh.vtp", "--grid", out / "grid.nrrd",
                                         "--threads", "2", "--quiet"};
       },
       {"mesh.vtp", "grid.nrrd"}},
      {"phantom",
       [=](const fs::path& exe, const std::string& w, const fs::path& out) {
         return std::vector<std::string>{exe, "--shape", "s-tube", "--size", w == "small" ? "24" : "112", "--spacing",
                                         "1", "--radius", "3", "--out",
                                         out / "scan.mha", "--truth", out / "truth", "--threads", "2", "--quiet"};
       },
       {"scan.mha", "truth.vtp", "truth.csv"}},
      {"centreline",
       [=](const fs::path& exe, const std::string& w, const fs::path& out) {
         // The big run samples finely, so that its output is much larger than the small one's.
         return std::vector<std::string>{exe, in(w + "-grid.nrrd"), "--mesh", in(w + "-mesh.vtp"), "--out",
                                         out / "centreline.vtp", "--step", w == "small" ? "0.5" : "0.02",
                                         "--threads", "2"};
       },
       {"centreline.vtp"}},
  };
}

class Faults : public ::testing::TestWithParam<Stage> {
 protected:
  void SetUp() override {
    if (inputs().missing_program) GTEST_SKIP() << inputs().error;
    ASSERT_TRUE(inputs().ok) << inputs().error;
    exe_ = program(GetParam().name);
    if (exe_.empty()) GTEST_SKIP() << "endoproto-" << GetParam().name << " is not built here";
  }

  // Runs the stage undisturbed on `which` into `out`; the test stops when that fails.
  void run_clean(const std::string& which, const fs::path& out) {
    const auto r = run(GetParam().argv(exe_, which, out));
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    for (const auto& f : GetParam().outputs) ASSERT_TRUE(fs::is_regular_file(out / f)) << f;
  }

  // The refused run's contract: exit 1, one line on stderr naming the output folder, and the
  // folder exactly as it was.
  void expect_refused_cleanly(const RunResult& r, const fs::path& out, const std::map<std::string, std::string>& before) {
    RecordProperty("stderr", r.err);
    EXPECT_EQ(r.exit_code, 1) << describe(r);
    EXPECT_EQ(r.signal, 0) << describe(r);
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "not one line: " << r.err;
    EXPECT_NE(r.err.find(out.string()), std::string::npos) << "does not name the output: " << r.err;
    const auto after = snapshot(out);
    EXPECT_EQ(after.size(), before.size()) << "files appeared or vanished";
    for (const auto& [name, bytes] : before) {
      const auto it = after.find(name);
      ASSERT_NE(it, after.end()) << name << " vanished";
      EXPECT_TRUE(it->second == bytes) << name << " changed (" << it->second.size() << " bytes, was " << bytes.size() << ")";
    }
  }

  fs::path exe_;
};

TEST_P(Faults, OutputFolderNotWritable) {
  TempDir t("unwritable-" + GetParam().name);
  const fs::path out = t / "out";
  fs::create_directories(out);
  run_clean("small", out);
  const auto before = snapshot(out);
  fs::permissions(t.path(), fs::perms::all, fs::perm_options::add);
  fs::permissions(out, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read | fs::perms::group_exec |
                           fs::perms::others_read | fs::perms::others_exec);
  RunOptions o;
  // root writes anywhere: the program then runs as an unprivileged user, to whom 0555 holds.
  if (::geteuid() == 0) o.as_user = 65534;
  const auto r = run(GetParam().argv(exe_, "big", out), o);
  fs::permissions(out, fs::perms::owner_all, fs::perm_options::add);
  expect_refused_cleanly(r, out, before);
}

TEST_P(Faults, ReadOnlyFileSystem) {
  TempDir t("readonly-" + GetParam().name);
  const fs::path out = t / "out";
  SmallFilesystem small(out, 64 << 20);
  if (!small.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (needs root): read-only file system not tested";
  run_clean("small", out);
  const auto before = snapshot(out);
  ASSERT_EQ(::mount("tmpfs", out.c_str(), "tmpfs", MS_REMOUNT | MS_RDONLY, nullptr), 0) << std::strerror(errno);
  const auto r = run(GetParam().argv(exe_, "big", out));
  expect_refused_cleanly(r, out, before);
}

TEST_P(Faults, DiskFullSmallTmpfs) {
  TempDir t("diskfull-" + GetParam().name);
  // Room for the small run's outputs and a little more, not for the big run's.
  const fs::path sizing = t / "sizing";
  fs::create_directories(sizing);
  run_clean("small", sizing);
  std::int64_t room = 16 << 10;
  for (const auto& [name, bytes] : snapshot(sizing)) room += (static_cast<std::int64_t>(bytes.size()) + 4095) / 4096 * 4096;
  const fs::path out = t / "out";
  SmallFilesystem small(out, room);
  if (!small.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (needs root): the file-size limit case covers a full disk";
  run_clean("small", out);
  const auto before = snapshot(out);
  const auto r = run(GetParam().argv(exe_, "big", out));
  expect_refused_cleanly(r, out, before);
  EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
}

TEST_P(Faults, FileSizeLimit) {
  TempDir t("fsize-" + GetParam().name);
  const fs::path out = t / "out";
  fs::create_directories(out);
  run_clean("small", out);
  const auto before = snapshot(out);
  std::int64_t largest = 0;
  for (const auto& [name, bytes] : before) largest = std::max<std::int64_t>(largest, bytes.size());
  RunOptions o;
  o.max_file_bytes = largest + 1;  // any of the small outputs fits, the big ones do not
  const auto r = run(GetParam().argv(exe_, "big", out), o);
  expect_refused_cleanly(r, out, before);
}

TEST_P(Faults, KilledWhileWriting) {
  TempDir t("killed-" + GetParam().name);
  // The complete outputs of an undisturbed big run: what a finished file must be.
  const fs::path reference = t / "reference";
  fs::create_directories(reference);
  RunResult clean;
  {
    clean = run(GetParam().argv(exe_, "big", reference));
    ASSERT_EQ(clean.exit_code, 0) << describe(clean);
  }
  const auto complete = snapshot(reference);
  // Kill points: as soon as the first temporary file appears (inside a write), and at 30, 60
  // and 90% of the undisturbed run's time.
  struct Point {
    std::string label;
    double at_s;  // < 0: when a temporary appears
  };
  const std::vector<Point> points = {{"first temporary", -1}, {"30%", 0.3 * clean.seconds},
                                     {"60%", 0.6 * clean.seconds}, {"90%", 0.9 * clean.seconds}};
  int killed_mid_write = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    SCOPED_TRACE("kill at " + points[i].label);
    const fs::path out = t / ("out" + std::to_string(i));
    fs::create_directories(out);
    run_clean("small", out);
    const auto before = snapshot(out);
    const auto t0 = std::chrono::steady_clock::now();
    bool saw_temporary = false;
    RunOptions o;
    o.kill_when = [&] {
      bool temporary = false;
      std::error_code ec;
      for (const auto& e : fs::directory_iterator(out, ec))
        if (e.path().filename().string().find(".tmp.") != std::string::npos) temporary = true;
      saw_temporary = saw_temporary || temporary;
      if (points[i].at_s < 0) return temporary;
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >= points[i].at_s;
    };
    auto r = run(GetParam().argv(exe_, "big", out), o);
    // A write lasts milliseconds: on a loaded machine the poll can miss it and the run ends
    // undisturbed. The first point then tries again (a few times), so that a kill lands inside a
    // write; each attempt's outcome is checked the same way below, on the last one's files.
    for (int attempt = 1; points[i].at_s < 0 && !r.killed_by_us && attempt < 5; ++attempt) {
      EXPECT_EQ(r.exit_code, 0) << describe(r);
      fs::remove_all(out);
      fs::create_directories(out);
      run_clean("small", out);
      saw_temporary = false;
      r = run(GetParam().argv(exe_, "big", out), o);
    }
    if (r.killed_by_us && saw_temporary) ++killed_mid_write;
    EXPECT_TRUE(r.killed_by_us || r.exit_code == 0) << describe(r);
    const auto after = snapshot(out);
    for (const auto& name : GetParam().outputs) {
      const auto it = after.find(name);
      if (it == after.end()) continue;  // absent: make reruns the stage
      const bool previous = before.count(name) && before.at(name) == it->second;
      const bool finished = complete.count(name) && complete.at(name) == it->second;
      EXPECT_TRUE(previous || finished) << name << ": " << it->second.size() << " bytes, neither the previous ("
                                        << (before.count(name) ? before.at(name).size() : 0) << ") nor the complete ("
                                        << (complete.count(name) ? complete.at(name).size() : 0) << ") output";
    }
    // Anything else left is a temporary, whose name no rule of the pipeline's make targets.
    for (const auto& [name, bytes] : after) {
      if (!before.count(name) && !complete.count(name)) {
        EXPECT_NE(name.find(".tmp."), std::string::npos) << "unexpected file " << name;
      }
    }
  }
  // The first kill point is inside a write whenever the write lasts longer than the 0.2 ms poll.
  RecordProperty("killed_mid_write", killed_mid_write);
  RecordProperty("kill_points", static_cast<int>(points.size()));
  EXPECT_GE(killed_mid_write, 1) << "no kill landed while a temporary existed";
}

INSTANTIATE_TEST_SUITE_P(Stages, Faults, ::testing::ValuesIn(stages()),
                         [](const ::testing::TestParamInfo<Stage>& info) { return info.param.name; });

}  // namespace
