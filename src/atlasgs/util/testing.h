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
