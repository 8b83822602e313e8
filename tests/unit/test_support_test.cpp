// The test support's own promises, where breaking one would cost more than a failed test.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "unit/test_support.hpp"

namespace mien::test {
namespace {

// Every test runs in a process of its own under ctest: a directory left behind by each once
// filled a CI machine's disk (2.6 GB of /tmp per run).
TEST(TestSupport, ATemporaryDirectoryIsRemovedWhenItsProcessExits) {
  const auto prefix = std::string("mien-test-removed-at-exit-");
  auto left_behind = [&] {
    int count = 0;
    for (const auto& entry : std::filesystem::directory_iterator(std::filesystem::temp_directory_path()))
      if (entry.path().filename().string().starts_with(prefix)) ++count;
    return count;
  };
  const auto mine = temporary_directory("kept-by-the-parent");
  EXPECT_EXIT(
      {
        const auto dir = temporary_directory("removed-at-exit");
        std::ofstream(dir / "a file") << "in it";
        std::filesystem::create_directories(dir / "and" / "below");
        std::exit(std::filesystem::exists(dir / "a file") ? 0 : 1);
      },
      testing::ExitedWithCode(0), "");
  EXPECT_EQ(left_behind(), 0) << "the child's directory outlived it";
  EXPECT_TRUE(std::filesystem::is_directory(mine)) << "the child removed its parent's directory";
}

}  // namespace
}  // namespace mien::test
