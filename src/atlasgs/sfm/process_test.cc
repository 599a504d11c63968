#include "atlasgs/sfm/process.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "atlasgs/util/error.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Process, FindExecutableSearchesPathAndChecksPaths) {
  const auto sh = FindExecutable("sh");
  ASSERT_TRUE(sh.has_value());
  EXPECT_TRUE(fs::is_regular_file(*sh));
  EXPECT_EQ(FindExecutable("/bin/sh"), fs::path("/bin/sh"));
  EXPECT_FALSE(FindExecutable("atlasgs-no-such-program-4711").has_value());
  EXPECT_FALSE(FindExecutable("/nonexistent/sh").has_value());
  const fs::path dir = MakeTestDir();
  std::ofstream(dir / "not_executable") << "#!/bin/sh\n";
  EXPECT_FALSE(FindExecutable((dir / "not_executable").string()).has_value());
}

TEST(Process, CapturesStdoutAndStderrAndPassesArgumentsVerbatim) {
  const fs::path dir = MakeTestDir();
  const fs::path log = dir / "logs" / "stage.log";
  // The argument would expand or split in a shell command line; it must arrive as one argv entry.
  const std::string tricky = "a  b; $HOME `id` 'q' \"dq\"";
  const ProcessResult result =
      RunProcess("/bin/sh", {"-c", "echo \"[$1]\"; echo to-stderr >&2; exit 3", "sh", tricky}, log);
  EXPECT_FALSE(result.Succeeded());
  EXPECT_EQ(result.exit_status, 3);
  EXPECT_EQ(result.term_signal, 0);
  EXPECT_EQ(result.Describe(), "exit status 3");
  EXPECT_EQ(ReadAll(log), "[" + tricky + "]\nto-stderr\n");
}

TEST(Process, ReportsSignals) {
  const fs::path dir = MakeTestDir();
  const ProcessResult result = RunProcess("/bin/sh", {"-c", "kill -9 $$"}, dir / "kill.log");
  EXPECT_FALSE(result.Succeeded());
  EXPECT_EQ(result.term_signal, 9);
  EXPECT_NE(result.Describe().find("signal 9"), std::string::npos) << result.Describe();
}

TEST(Process, EnvironmentDefaultsDoNotOverrideTheParent) {
  const fs::path dir = MakeTestDir();
  unsetenv("ATLASGS_PROCESS_TEST_A");
  setenv("ATLASGS_PROCESS_TEST_B", "parent", 1);
  const ProcessResult result =
      RunProcess("/bin/sh", {"-c", "echo $ATLASGS_PROCESS_TEST_A $ATLASGS_PROCESS_TEST_B"}, dir / "env.log",
                 {{"ATLASGS_PROCESS_TEST_A", "default"}, {"ATLASGS_PROCESS_TEST_B", "default"}});
  unsetenv("ATLASGS_PROCESS_TEST_B");
  EXPECT_TRUE(result.Succeeded());
  EXPECT_EQ(ReadAll(dir / "env.log"), "default parent\n");
}

TEST(Process, UnstartableProgramThrows) {
  const fs::path dir = MakeTestDir();
  EXPECT_THROW(RunProcess(dir / "missing", {}, dir / "x.log"), Error);
}

TEST(Process, LastLinesKeepsTheTail) {
  const fs::path dir = MakeTestDir();
  {
    std::ofstream out(dir / "log.txt");
    for (int i = 1; i <= 30; ++i) out << "L" << i << "\r\n";
    out << "\n";
  }
  const auto lines = LastLines(dir / "log.txt", 15);
  ASSERT_EQ(lines.size(), 15u);
  EXPECT_EQ(lines.front(), "L16");
  EXPECT_EQ(lines.back(), "L30");
  EXPECT_EQ(LastLines(dir / "log.txt", 100).size(), 30u);
  EXPECT_TRUE(LastLines(dir / "none.txt", 5).empty());
}

}  // namespace
}  // namespace atlasgs
