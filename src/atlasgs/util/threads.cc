#include "atlasgs/util/threads.h"

#include <ATen/Parallel.h>
#include <dlfcn.h>
#include <omp.h>

namespace atlasgs {
namespace {

// Looked up at run time: the BLAS behind libtorch is chosen by Debian's alternatives, and another
// one has no such symbol.
template <typename F>
F BlasSymbol(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_DEFAULT, name));
}

}  // namespace

void ConfigureThreads(int num_threads) {
  if (num_threads > 0) {
    at::set_num_threads(num_threads);
    omp_set_num_threads(num_threads);
  }
  if (auto set = BlasSymbol<void (*)(int)>("openblas_set_num_threads")) set(1);
}

int BlasThreads() {
  auto get = BlasSymbol<int (*)()>("openblas_get_num_threads");
  return get ? get() : -1;
}

}  // namespace atlasgs
