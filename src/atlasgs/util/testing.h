// Helpers shared by the unit tests (header-only so that only test binaries see it).
#pragma once

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <csignal>
#include <filesystem>
#include <string>

namespace atlasgs {

// A fresh, empty directory unique to the running test.
inline std::filesystem::path MakeTestDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path dir = std::filesystem::temp_directory_path() / "atlasgs_tests" /
                              (std::string(info->test_suite_name()) + "." + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// A full disk for the scope's writes: the file-size limit (RLIMIT_FSIZE) lowered to `bytes`, with
// SIGXFSZ ignored as the CLI does, so that a write past it fails instead of killing the test.
class ScopedFileSizeLimit {
 public:
  explicit ScopedFileSizeLimit(rlim_t bytes) {
    previous_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    ok_ = getrlimit(RLIMIT_FSIZE, &old_) == 0;
    rlimit limited = old_;
    limited.rlim_cur = bytes;
    ok_ = ok_ && setrlimit(RLIMIT_FSIZE, &limited) == 0;
  }
  ~ScopedFileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, previous_handler_);
  }
  bool ok() const { return ok_; }
  ScopedFileSizeLimit(const ScopedFileSizeLimit&) = delete;
  ScopedFileSizeLimit& operator=(const ScopedFileSizeLimit&) = delete;

 private:
  rlimit old_{};
  void (*previous_handler_)(int) = SIG_DFL;
  bool ok_ = false;
};

}  // namespace atlasgs

// Expects `statement` to throw a std::exception whose message contains `text`.
#define EXPECT_THROW_WITH(statement, text)                                                  \
  do {                                                                                      \
    try {                                                                                   \
      statement;                                                                            \
      ADD_FAILURE() << "no exception from " #statement;                                     \
    } catch (const std::exception& e) {                                                     \
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();           \
    }                                                                                       \
  } while (0)
