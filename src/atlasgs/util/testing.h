// Helpers shared by the unit tests (header-only so that only test binaries see it).
#pragma once

#include <gtest/gtest.h>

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
