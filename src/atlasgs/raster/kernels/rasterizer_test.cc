// Forward of the tile rasterizer against the brute-force reference, and edge cases.
#include "atlasgs/raster/kernels/rasterizer.h"

#include "atlasgs/raster/kernels/support_blocks.h"
#include "atlasgs/raster/kernels/tile_kernels.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <utility>

#include "atlasgs/raster/raster_test_util.h"
#include "atlasgs/raster/reference_rasterizer.h"
#include "atlasgs/raster/synthetic_surfels.h"

namespace atlasgs {
namespace {

using raster_kernels::KernelOptions;
using raster_kernels::TileRasterizer;

// Renders `set` with the tile kernels in S and with the reference in double; every channel must
// agree within tol * max(1, |reference|).
template <typename S>
void ExpectMatchesReference(const SurfelSet& set, const Camera& camera, const KernelOptions& opt,
                            double tol, const double background[3] = nullptr,
                            bool check_radii = true) {
  const int w = camera.intrinsics.width, h = camera.intrinsics.height;
  const auto typed = set.As<S>();
  ImageSet<S> tiled(w, h, set.count);
  TileRasterizer<S> rasterizer;
  rasterizer.Forward(typed.View(set.count), ToCameraParams<S>(camera, background), opt, tiled.View(),
                     tiled.radii.data());
  const auto typed_d = set.As<double>();
  ImageSet<double> ref(w, h, set.count);
  ReferenceRasterize<double>(typed_d.View(set.count), ToCameraParams<double>(camera, background), opt,
                             ref.View(), ref.radii.data(), nullptr);
  for (int c = 0; c < ImageSet<S>::kNumChannels; ++c) {
    double max_err = 0;
    size_t worst = 0;
    for (size_t k = 0; k < ref.channels[c].size(); ++k) {
      const double a = tiled.channels[c][k], b = ref.channels[c][k];
      ASSERT_TRUE(std::isfinite(a)) << ImageSet<S>::kChannelNames[c] << " " << k;
      const double err = std::abs(a - b) / std::max(1.0, std::abs(b));
      if (err > max_err) max_err = err, worst = k;
    }
    EXPECT_LE(max_err, tol) << ImageSet<S>::kChannelNames[c] << " at " << worst << ": "
                            << tiled.channels[c][worst] << " vs " << ref.channels[c][worst];
  }
  if (!check_radii) return;
  int mismatched_radii = 0;
  for (int64_t i = 0; i < set.count; ++i) mismatched_radii += tiled.radii[i] != ref.radii[i];
  EXPECT_LE(mismatched_radii, sizeof(S) == 4 ? 2 : 0);
}

// The affine form p = x a + y b + c of the homogeneous intersection k x l that the tile kernels
// evaluate, against the cross product itself.
TEST(SupportBlocks, SplatPlaneIsTheIntersectionOfThePixelsPlanes) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> value(-3, 3);
  for (int trial = 0; trial < 100; ++trial) {
    raster_kernels::Splat<double> g{};
    for (int k = 0; k < 3; ++k) g.tu[k] = value(rng), g.tv[k] = value(rng), g.tw[k] = value(rng);
    const raster_kernels::SplatPlane<double> plane(g);
    const double x = 10 * value(rng), y = 10 * value(rng);
    double k[3], l[3], p[3];
    for (int c = 0; c < 3; ++c) k[c] = x * g.tw[c] - g.tu[c], l[c] = y * g.tw[c] - g.tv[c];
    raster_kernels::Cross(k, l, p);
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(x * plane.a[c] + y * plane.b[c] + plane.c[c], p[c], 1e-12 * (1 + std::abs(p[c])));
  }
}

// The scratch layout is a permutation of the tile's pixels (and the pad lies beyond them).
TEST(SupportBlocks, PlaneIndexIsAPermutationOfTheTile) {
  std::set<int> seen;
  for (int r = 0; r < raster_kernels::kTileSize; ++r)
    for (int c = 0; c < raster_kernels::kTileSize; ++c) {
      const int p = raster_kernels::PlaneIndex(r, c);
      ASSERT_GE(p, 0);
      ASSERT_LT(p, raster_kernels::kTilePixels);
      EXPECT_EQ(raster_kernels::PlaneRow(p), r);
      EXPECT_EQ(raster_kernels::PlaneCol(p), c);
      seen.insert(p);
    }
  EXPECT_EQ(int(seen.size()), raster_kernels::kTilePixels);
  EXPECT_GE(raster_kernels::PlaneRow(raster_kernels::kTilePixels), raster_kernels::kTileSize);
}

// Every 4x2 block that meets a support rectangle inside a 16x16 tile is handed out exactly once,
// in row-major order, two at a time; an odd last block is paired with the pad. Each block's 8
// values are consecutive in the scratch layout.
TEST(SupportBlocks, PairsCoverEachBlockOfTheSupportOnce) {
  constexpr int kTile = raster_kernels::kTileSize, kPad = raster_kernels::kTilePixels;
  for (int c0 = 0; c0 < kTile; ++c0)
    for (int c1 = c0; c1 < kTile; ++c1)
      for (int r0 : {0, 5, 14, 15})
        for (int r1 = r0; r1 < std::min(kTile, r0 + 5); ++r1) {
          std::vector<std::pair<int, int>> expected;  // (first row, first column) of each block
          for (int band = r0 / 2; band <= r1 / 2; ++band)
            for (int q = c0 / 4; q <= c1 / 4; ++q) expected.push_back({2 * band, 4 * q});
          raster_kernels::SupportBlocks blocks(c0, c1, r0, r1);
          std::vector<std::pair<int, int>> seen;
          while (!blocks.Done()) {
            const raster_kernels::BlockPair at = blocks.NextPair();
            seen.push_back({at.row_a, at.col_a});
            EXPECT_EQ(at.pa, raster_kernels::PlaneIndex(at.row_a, at.col_a));
            for (int i = 0; i < 8; ++i)
              EXPECT_EQ(raster_kernels::PlaneIndex(at.row_a + i / 4, at.col_a + i % 4), at.pa + i);
            if (at.pb != kPad) {
              seen.push_back({at.row_b, at.col_b});
              EXPECT_EQ(at.pb, raster_kernels::PlaneIndex(at.row_b, at.col_b));
              EXPECT_NE(at.pa, at.pb);
            }
            ASSERT_LE(seen.size(), expected.size() + 1);
          }
          EXPECT_EQ(seen, expected) << "columns " << c0 << "-" << c1 << ", rows " << r0 << "-" << r1;
        }
}

TEST(TileRasterizer, MatchesReferenceDouble) {
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    const Camera camera = TestCamera(45, 38, 20.3, 21.1);  // off-centre principal point, partial tiles
    const SurfelSet set = RandomSurfels(60, camera, seed);
    const double bg[3] = {0.2, 0.5, 0.9};
    ExpectMatchesReference<double>(set, camera, KernelOptions{}, 1e-10, bg);
  }
}

TEST(TileRasterizer, MatchesReferenceFloat) {
  for (uint64_t seed = 11; seed <= 13; ++seed) {
    const Camera camera = TestCamera(64, 48, 30.0, 25.5);
    const SurfelSet set = RandomSurfels(150, camera, seed);
    ExpectMatchesReference<float>(set, camera, KernelOptions{}, 1e-5);
  }
}

TEST(TileRasterizer, MatchesReferenceWithOtherSwitches) {
  const Camera camera = TestCamera(40, 33, 17.0, 19.0);
  const SurfelSet set = RandomSurfels(50, camera, 5);
  KernelOptions opt;
  opt.tight_bbox = false;
  ExpectMatchesReference<double>(set, camera, opt, 1e-10);
  opt.low_pass_filter = false;
  ExpectMatchesReference<double>(set, camera, opt, 1e-10);
  for (const auto mode : {raster_kernels::LowPassDepth::kIntersection, raster_kernels::LowPassDepth::kCentre}) {
    opt = KernelOptions{};
    opt.low_pass_depth = mode;
    ExpectMatchesReference<double>(set, camera, opt, 1e-10);
  }
  opt = KernelOptions{};
  opt.num_threads = 1;
  ExpectMatchesReference<double>(set, camera, opt, 1e-10);
}

TEST(TileRasterizer, DenseSceneHitsEarlyStopAndMatches) {
  const Camera camera = TestCamera(48, 40, 24.0, 20.0);
  RandomSurfelOptions ro;
  ro.min_opacity = 0.8;
  ro.max_opacity = 0.99;
  ro.min_scale = 0.3;
  ro.max_scale = 0.8;
  const SurfelSet set = RandomSurfels(300, camera, 21, ro);
  ImageSet<double> img(48, 40, set.count);
  TileRasterizer<double> r;
  const auto typed = set.As<double>();
  r.Forward(typed.View(set.count), ToCameraParams<double>(camera), KernelOptions{}, img.View(), nullptr);
  // Most pixels saturate: alpha >= 1 - 1e-4 cannot be reached (stop before), but > 0.99.
  int saturated = 0;
  for (double a : img.channels[2]) saturated += a > 0.99;
  EXPECT_GT(saturated, 48 * 40 / 2);
  ExpectMatchesReference<double>(set, camera, KernelOptions{}, 1e-10);
}

TEST(ReferenceRasterizer, SignatureSeesDiscreteChanges) {
  // The finite-difference tests rely on the signature changing when a decision changes.
  const Camera camera = TestCamera(32, 32, 16.0, 16.0);
  SurfelSet set = RandomSurfels(30, camera, 4);
  auto signature = [&](const SurfelSet& s) {
    ImageSet<double> img(32, 32, s.count);
    RasterSignature sig;
    ReferenceRasterize<double>(s.As<double>().View(s.count), ToCameraParams<double>(camera),
                               KernelOptions{}, img.View(), nullptr, &sig);
    return sig;
  };
  const RasterSignature base = signature(set);
  EXPECT_TRUE(signature(set) == base);
  SurfelSet tiny = set;
  tiny.means[0] += 1e-9;
  EXPECT_TRUE(signature(tiny) == base);
  int changed = 0;
  for (int i = 0; i < 10; ++i) {
    SurfelSet moved = set;
    moved.means[3 * i] += 0.05;
    changed += !(signature(moved) == base);
    SurfelSet opaque = set;
    opaque.opacities[i] = 0.999;  // clamps
    changed += !(signature(opaque) == base);
  }
  EXPECT_GE(changed, 10);  // some surfels are off-screen or too small to clamp
}

// Forward and backward are bit-identical for any thread count: tiles are independent and each
// surfel's per-tile gradients are summed in a fixed order.
TEST(TileRasterizer, ThreadCountDoesNotChangeResults) {
  const Camera camera = TestCamera(80, 50, 41.0, 23.0);
  const SurfelSet set = RandomSurfels(400, camera, 77);
  const auto typed = set.As<float>();
  std::vector<float> ones(80 * 50 * 4, 0.25f);
  const raster_kernels::ImageGrads<float> g{ones.data(), ones.data(), ones.data(), ones.data(),
                                            ones.data(), ones.data(), ones.data()};
  SurfelSet::Typed<float> grads[2];
  ImageSet<float> images[2] = {ImageSet<float>(80, 50, set.count), ImageSet<float>(80, 50, set.count)};
  for (int t = 0; t < 2; ++t) {
    KernelOptions opt;
    opt.num_threads = t + 1;
    TileRasterizer<float> r;
    r.Forward(typed.View(set.count), ToCameraParams<float>(camera), opt, images[t].View(), nullptr);
    for (auto* v : {&grads[t].means, &grads[t].scales, &grads[t].quats, &grads[t].opacities,
                    &grads[t].colors, &grads[t].semantics})
      v->resize(4 * set.count);
    std::vector<float> g2d(2 * set.count);
    r.Backward(g, {grads[t].means.data(), grads[t].scales.data(), grads[t].quats.data(),
                   grads[t].opacities.data(), grads[t].colors.data(), grads[t].semantics.data(),
                   g2d.data()});
  }
  for (int c = 0; c < ImageSet<float>::kNumChannels; ++c) EXPECT_EQ(images[0].channels[c], images[1].channels[c]);
  EXPECT_EQ(grads[0].means, grads[1].means);
  EXPECT_EQ(grads[0].scales, grads[1].scales);
  EXPECT_EQ(grads[0].quats, grads[1].quats);
  EXPECT_EQ(grads[0].opacities, grads[1].opacities);
  EXPECT_EQ(grads[0].colors, grads[1].colors);
  EXPECT_EQ(grads[0].semantics, grads[1].semantics);
}

// One tile, (0, 0), through one build's forward and backward kernels: the images, the per-pixel
// state and the per-pair gradient rows.
struct TileRun {
  ImageSet<float> image{48, 40, 0};
  std::vector<float> final_t, m1, m2, acc;
  std::vector<int32_t> last, median;
};
TileRun RunTile(const raster_kernels::TileKernels<float>& kernels) {
  const Camera camera = TestCamera(48, 40, 22.0, 21.0);
  const SurfelSet set = RandomSurfels(200, camera, 15);
  const auto typed = set.As<float>();
  std::vector<raster_kernels::Splat<float>> splats;
  std::vector<raster_kernels::SurfelGeometry> geo(set.count);
  const auto cam = ToCameraParams<float>(camera);
  const auto cam_d = raster_kernels::ToDoubleCamera(cam);
  for (int64_t i = 0; i < set.count; ++i) {
    raster_kernels::Splat<float> s;
    if (raster_kernels::ProjectSurfel(typed.View(set.count), i, cam_d, KernelOptions{}, &s, &geo[i]))
      splats.push_back(s);
  }
  std::stable_sort(splats.begin(), splats.end(), [](const auto& a, const auto& b) { return a.depth < b.depth; });
  std::vector<int32_t> list;
  for (int k = 0; k < int(splats.size()); ++k)
    if (splats[k].x0 < 16 && splats[k].y0 < 16) list.push_back(k);
  EXPECT_GT(list.size(), 10u);
  TileRun run;
  for (auto* v : {&run.final_t, &run.m1, &run.m2}) v->resize(48 * 40);
  for (auto* v : {&run.last, &run.median}) v->resize(48 * 40);
  const raster_kernels::PixelState<float> state{run.final_t.data(), run.m1.data(), run.m2.data(), run.last.data(),
                                                run.median.data()};
  auto forward_scratch = std::make_unique<raster_kernels::ForwardTileScratch<float>>();
  kernels.forward(splats.data(), list.data(), int(list.size()), 0, 0, cam, KernelOptions{}, *forward_scratch,
                  run.image.View(), state);
  // Made-up pixel gradients, different per channel and pixel.
  std::vector<float> dimage[ImageSet<float>::kNumChannels];
  for (int c = 0; c < ImageSet<float>::kNumChannels; ++c) {
    dimage[c].resize(run.image.channels[c].size());
    for (size_t i = 0; i < dimage[c].size(); ++i) dimage[c][i] = std::sin(0.37f * float(i) + float(c));
  }
  const raster_kernels::ImageGrads<float> grads{dimage[0].data(), dimage[1].data(), dimage[2].data(),
                                                dimage[3].data(), dimage[4].data(), dimage[5].data(),
                                                dimage[6].data()};
  auto backward_scratch = std::make_unique<raster_kernels::BackwardTileScratch<float>>();
  run.acc.resize(list.size() * raster_kernels::SplatGrad::kSize);
  kernels.backward(splats.data(), list.data(), int(list.size()), 0, 0, cam, KernelOptions{}, state, grads,
                   *backward_scratch, run.acc.data());
  return run;
}

// The dispatch picks the widest build this CPU runs, at most the one ATLASGS_RASTER_ISA names.
TEST(TileKernels, DispatchPicksTheWidestBuildTheCpuHas) {
  const char* cap = std::getenv("ATLASGS_RASTER_ISA");
  const std::string capped = cap ? cap : "";
  const char* expected = !raster_kernels::CpuHasAvx2() || capped == "generic"   ? "generic"
                         : !raster_kernels::CpuHasAvx512() || capped == "avx2" ? "avx2"
                                                                                : "avx512";
  EXPECT_STREQ(raster_kernels::BestTileKernels<float>().isa, expected);
}

// The AVX2 build of the tile kernels agrees with the baseline build (to rounding: FMAs).
TEST(TileKernels, Avx2MatchesGeneric) {
  if (!raster_kernels::CpuHasAvx2()) GTEST_SKIP() << "no AVX2 on this CPU";
  const auto generic = raster_kernels::GenericTileKernels<float>();
  const auto avx2 = raster_kernels::Avx2TileKernels<float>();
  ASSERT_NE(generic.forward, avx2.forward);
  const TileRun a = RunTile(generic), b = RunTile(avx2);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) {
      const int p = y * 48 + x;
      EXPECT_NEAR(a.image.channels[2][p], b.image.channels[2][p], 1e-5);
      EXPECT_NEAR(a.image.channels[1][p], b.image.channels[1][p], 1e-5 * std::max(1.0f, std::abs(a.image.channels[1][p])));
      EXPECT_EQ(a.last[p], b.last[p]);
    }
  for (size_t i = 0; i < a.acc.size(); ++i) EXPECT_NEAR(a.acc[i], b.acc[i], 1e-3 * std::max(1.0f, std::abs(a.acc[i])));
}

// The AVX-512 build computes what the AVX2 build does, bit for bit (the same 8-lane operations
// and FMAs, with more registers).
TEST(TileKernels, Avx512MatchesAvx2BitForBit) {
  if (!raster_kernels::CpuHasAvx512()) GTEST_SKIP() << "no AVX-512 on this CPU";
  const TileRun a = RunTile(raster_kernels::Avx2TileKernels<float>());
  const TileRun b = RunTile(raster_kernels::Avx512TileKernels<float>());
  for (int c = 0; c < ImageSet<float>::kNumChannels; ++c) EXPECT_EQ(a.image.channels[c], b.image.channels[c]);
  EXPECT_EQ(a.final_t, b.final_t);
  EXPECT_EQ(a.m1, b.m1);
  EXPECT_EQ(a.m2, b.m2);
  EXPECT_EQ(a.last, b.last);
  EXPECT_EQ(a.median, b.median);
  EXPECT_EQ(a.acc, b.acc);
  EXPECT_GT(*std::max_element(a.last.begin(), a.last.end()), 5);  // the tile blended several surfels
}

TEST(TileRasterizer, EmptySceneGivesBackground) {
  const Camera camera = TestCamera(20, 17, 10.0, 8.5);
  SurfelSet set;
  set.Resize(0);
  const double bg[3] = {0.1, 0.2, 0.3};
  ImageSet<float> img(20, 17, 0);
  TileRasterizer<float> r;
  r.Forward(set.As<float>().View(0), ToCameraParams<float>(camera, bg), KernelOptions{}, img.View(),
            nullptr);
  for (int p = 0; p < 20 * 17; ++p) {
    for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(img.channels[0][3 * p + c], bg[c]);
    EXPECT_EQ(img.channels[2][p], 0.0f);
    EXPECT_EQ(img.channels[1][p], 0.0f);
  }
}

TEST(TileRasterizer, SurfelsBehindCameraAndEdgeOnAreHarmless) {
  const Camera camera = TestCamera(32, 32, 16.0, 16.0);
  SurfelSet set = RandomSurfels(40, camera, 3);
  const Rigid3 world_from_cam = camera.cam_from_world.Inverse();
  // 0..9: behind the camera or inside the near plane; 10..19: edge-on (normal perpendicular to
  // the viewing ray of their centre).
  for (int i = 0; i < 20; ++i) {
    Eigen::Vector3d p_cam(0.1 * (i % 5) - 0.2, 0.05 * i - 0.5, i < 10 ? -1.0 + 0.13 * i : 2.0);
    const Eigen::Vector3d p = world_from_cam * p_cam;
    for (int c = 0; c < 3; ++c) set.means[3 * i + c] = p[c];
    if (i >= 10) {
      // Tangent frame containing the ray direction: normal perpendicular to p_cam.
      const Eigen::Vector3d ray = p_cam.normalized();
      const Eigen::Vector3d n_cam = ray.unitOrthogonal();
      const Eigen::Vector3d u_cam = ray, v_cam = n_cam.cross(u_cam);
      Eigen::Matrix3d rot_cam;
      rot_cam << u_cam, v_cam, n_cam;
      const Eigen::Quaterniond q(world_from_cam.rotation * rot_cam);
      set.quats[4 * i] = q.w(), set.quats[4 * i + 1] = q.x(), set.quats[4 * i + 2] = q.y(),
                    set.quats[4 * i + 3] = q.z();
    }
  }
  // An exactly edge-on surfel's view cosine (culled at 0) and support rectangle are at the edge of
  // rounding, and the kernels and the reference decide them differently. With e0ed020's
  // intersection depth its pixels fail the near-plane test in both, so the two agree; with the
  // centre's or the clamped depth (the default) one of them may draw it with the low-pass filter
  // where the other culls it, so only finiteness is checked there.
  KernelOptions e0ed020;
  e0ed020.low_pass_depth = raster_kernels::LowPassDepth::kIntersection;
  // Radii of the (ill-conditioned) edge-on conics may differ by rounding: not compared.
  ExpectMatchesReference<double>(set, camera, e0ed020, 1e-10, nullptr, false);
  ImageSet<double> img(32, 32, set.count);
  TileRasterizer<double> r;
  const auto typed = set.As<double>();
  r.Forward(typed.View(set.count), ToCameraParams<double>(camera), KernelOptions{}, img.View(),
            img.radii.data());
  for (int i = 0; i < 10; ++i) EXPECT_EQ(img.radii[i], 0) << i;
  for (int c = 0; c < ImageSet<double>::kNumChannels; ++c)
    for (double v : img.channels[c]) ASSERT_TRUE(std::isfinite(v));
  // Backward stays finite too.
  std::vector<double> ones(32 * 32 * 4, 1.0);
  raster_kernels::ImageGrads<double> g{ones.data(), ones.data(), ones.data(), ones.data(),
                                       ones.data(), ones.data(), ones.data()};
  SurfelSet grads;
  grads.Resize(set.count);
  std::vector<double> g2d(2 * set.count);
  r.Backward(g, {grads.means.data(), grads.scales.data(), grads.quats.data(), grads.opacities.data(),
                 grads.colors.data(), grads.semantics.data(), g2d.data()});
  for (const auto* v : {&grads.means, &grads.scales, &grads.quats, &grads.opacities, &grads.colors,
                        &grads.semantics, &g2d})
    for (double x : *v) ASSERT_TRUE(std::isfinite(x));
  for (int i = 0; i < 10; ++i) EXPECT_EQ(grads.means[3 * i], 0.0);
}

// One surfel 2 m ahead of a 48 x 48 camera (scales 0.1 m), its normal at `incidence` = |n . ray| to
// the viewing ray (tilted about the camera's y axis: seen edge-on it is a vertical line through the
// image centre), and the gradient of sum(depth_sum) w.r.t. its quaternion. Also returns
// depth_sum / alpha at the most opaque pixel.
double DepthRotationGradient(double incidence, raster_kernels::LowPassDepth mode,
                             double* depth_at_most_opaque = nullptr) {
  const Camera camera = TestCamera(48, 48, 24.0, 24.0);
  SurfelSet set = RandomSurfels(1, camera, 7);
  const Rigid3 world_from_cam = camera.cam_from_world.Inverse();
  const Eigen::Vector3d p_cam(0.003, 0.002, 2.0);
  const Eigen::Vector3d p = world_from_cam * p_cam;
  for (int c = 0; c < 3; ++c) set.means[c] = p[c];
  set.scales[0] = set.scales[1] = 0.1;
  set.opacities[0] = 0.8;
  const double tilt = std::acos(incidence);
  const Eigen::Vector3d n_cam(-std::sin(tilt), 0, -std::cos(tilt)), v_cam(0, 1, 0);
  Eigen::Matrix3d rot_cam;
  rot_cam << v_cam.cross(n_cam), v_cam, n_cam;
  const Eigen::Quaterniond q(world_from_cam.rotation * rot_cam);
  set.quats = {q.w(), q.x(), q.y(), q.z()};
  KernelOptions opt;
  opt.low_pass_depth = mode;
  ImageSet<double> img(48, 48, 1);
  TileRasterizer<double> r;
  const auto typed = set.As<double>();
  r.Forward(typed.View(1), ToCameraParams<double>(camera), opt, img.View(), nullptr);
  if (depth_at_most_opaque) {
    const auto& alpha = img.channels[2];
    const int pix = int(std::max_element(alpha.begin(), alpha.end()) - alpha.begin());
    *depth_at_most_opaque = img.channels[1][pix] / alpha[pix];
  }
  std::vector<double> zeros(48 * 48 * 4, 0.0), ones(48 * 48, 1.0);
  raster_kernels::ImageGrads<double> g{zeros.data(), ones.data(), zeros.data(), zeros.data(),
                                       zeros.data(), zeros.data(), zeros.data()};
  SurfelSet grads;
  grads.Resize(1);
  std::vector<double> g2d(2);
  r.Backward(g, {grads.means.data(), grads.scales.data(), grads.quats.data(), grads.opacities.data(),
                 grads.colors.data(), grads.semantics.data(), g2d.data()});
  return Eigen::Map<const Eigen::Vector4d>(grads.quats.data()).norm();
}

// A surfel seen nearly edge-on is drawn by the low-pass filter, where the ray meets its plane far
// from the centre: that intersection's depth, and its gradient w.r.t. the rotation, grow without
// bound as the incidence goes to 0. The centre's depth gives the low-pass pixels no depth gradient
// w.r.t. the rotation; the clamped depth stays on the surfel's disk (within LowPassDepthRadius x
// scale of the centre's depth), so its gradient stays bounded too. A surfel seen face-on is drawn
// (nearly) the same by all three.
TEST(TileRasterizer, CentreAndClampedDepthsKeepAnEdgeOnSurfelsDepthGradientBounded) {
  using raster_kernels::LowPassDepth;
  const LowPassDepth hit = LowPassDepth::kIntersection, centre = LowPassDepth::kCentre,
                     clamped = LowPassDepth::kClamped;
  std::cout << "  |d sum(depth) / dq| by incidence, intersection / centre / clamped depth:";
  for (double incidence : {0.003, 0.01, 0.03, 0.1, 0.9})
    std::cout << " " << incidence << ": " << DepthRotationGradient(incidence, hit) << " / "
              << DepthRotationGradient(incidence, centre) << " / " << DepthRotationGradient(incidence, clamped);
  double depth_hit = 0, depth_centre = 0, depth_clamped = 0;
  const double edge_on_hit = DepthRotationGradient(0.01, hit, &depth_hit);
  const double edge_on_centre = DepthRotationGradient(0.01, centre, &depth_centre);
  const double edge_on_clamped = DepthRotationGradient(0.01, clamped, &depth_clamped);
  std::cout << "; depth at the most opaque pixel " << depth_hit << " / " << depth_centre << " / "
            << depth_clamped << "\n";
  EXPECT_NEAR(depth_centre, 2.0, 1e-9);  // the centre's view z
  EXPECT_GT(std::abs(depth_hit - 2.0), 0.05);
  EXPECT_LE(std::abs(depth_clamped - 2.0), raster_kernels::LowPassDepthRadius(1.0 / 255.0) * 0.1);
  EXPECT_GT(edge_on_hit, 100 * edge_on_centre);
  EXPECT_GT(edge_on_hit, 10 * edge_on_clamped);
  EXPECT_GT(DepthRotationGradient(0.003, hit), 2 * edge_on_hit);  // grows as the incidence falls
  EXPECT_LT(DepthRotationGradient(0.003, centre), 2 * edge_on_centre);
  EXPECT_LT(DepthRotationGradient(0.003, clamped), 2 * edge_on_clamped);
  const double face_on_hit = DepthRotationGradient(0.9, hit);
  EXPECT_NEAR(DepthRotationGradient(0.9, centre), face_on_hit, 1e-3 * face_on_hit);
  EXPECT_NEAR(DepthRotationGradient(0.9, clamped), face_on_hit, 1e-3 * face_on_hit);
}

TEST(TileRasterizer, PrincipalPointShiftsImage) {
  // Moving cx by exactly 16 px (one tile) shifts the image by 16 columns.
  Camera a = TestCamera(64, 32, 20.0, 16.0), b = a;
  b.intrinsics.cx += 16.0;
  RandomSurfelOptions ro;
  ro.frustum_margin = 0;
  const SurfelSet set = RandomSurfels(40, a, 8, ro);
  ImageSet<double> ia(64, 32, set.count), ib(64, 32, set.count);
  const auto typed = set.As<double>();
  TileRasterizer<double> r;
  r.Forward(typed.View(set.count), ToCameraParams<double>(a), KernelOptions{}, ia.View(), nullptr);
  r.Forward(typed.View(set.count), ToCameraParams<double>(b), KernelOptions{}, ib.View(), nullptr);
  double max_err = 0;
  int nonzero = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x + 16 < 64; ++x) {
      max_err = std::max(max_err, std::abs(ia.channels[2][y * 64 + x] - ib.channels[2][y * 64 + x + 16]));
      nonzero += ia.channels[2][y * 64 + x] > 0;
    }
  EXPECT_GT(nonzero, 100);
  EXPECT_LT(max_err, 1e-9);
}

}  // namespace
}  // namespace atlasgs
