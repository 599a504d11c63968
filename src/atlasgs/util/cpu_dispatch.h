// Hot loops outside the rasterizer compiled twice, for x86-64-v3 (AVX2, FMA) and for the baseline
// x86-64 the project builds for, the copy picked once at load time by the CPU (GCC's
// target_clones, an ifunc). The rasterizer's tile kernels have their own per-ISA translation unit;
// this is for loops that are not worth one.
//
// Put it on a leaf function that holds the loop: the body of an OpenMP region is outlined before
// the cloning and would stay baseline, so the region calls the cloned function.
#pragma once

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define ATLASGS_CPU_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define ATLASGS_CPU_CLONES
#endif
