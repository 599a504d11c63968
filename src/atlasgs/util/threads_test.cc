#include "atlasgs/util/threads.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <omp.h>

namespace atlasgs {
namespace {

TEST(Threads, OneCountForTorchAndOpenMpAndOneBlasThread) {
  ConfigureThreads(2);
  EXPECT_EQ(at::get_num_threads(), 2);
  EXPECT_EQ(omp_get_max_threads(), 2);
  if (BlasThreads() < 0) GTEST_SKIP() << "the BLAS in use is not OpenBLAS";
  EXPECT_EQ(BlasThreads(), 1);
  ConfigureThreads(1);
  EXPECT_EQ(at::get_num_threads(), 1);
  EXPECT_EQ(omp_get_max_threads(), 1);
  EXPECT_EQ(BlasThreads(), 1);
}

}  // namespace
}  // namespace atlasgs
