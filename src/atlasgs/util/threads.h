// The process's thread pools on one count. torch's intra-op pool and OpenMP (the rasterizer, the
// fused decoder) run `num_threads` threads; OpenBLAS's own pthread pool runs one. The GEMMs of the
// anchor MLPs are small ([V, 32] x [32, <= 60]); a second OpenBLAS thread does not speed them up,
// but it spins (sched_yield) after each call and competes with the OpenMP threads: `bench train` on
// the 60-view room at 384x288 from iteration 500 (2 threads, idle 2-core machine) took a median
// 410 ms per iteration with OpenBLAS at its default of one thread per core and 337 ms with one
// (decode backward 48 -> 19 ms). torch's at::set_num_threads does not reach OpenBLAS.
#pragma once

namespace atlasgs {

// num_threads > 0: torch and OpenMP use that many threads; OpenBLAS always one.
void ConfigureThreads(int num_threads);
// OpenBLAS's thread count, or -1 where the BLAS in use is not OpenBLAS.
int BlasThreads();

}  // namespace atlasgs
