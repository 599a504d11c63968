#include "atlasgs/train/exposure.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "atlasgs/model/adam.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {

ExposureOptions Enabled() {
  ExposureOptions o;
  o.enabled = true;
  return o;
}

TEST(Exposure, DisabledAndFreshTransformsAreTheIdentity) {
  const torch::Tensor color = torch::rand({5, 7, 3});
  ExposureCompensation off;
  EXPECT_FALSE(off.enabled());
  EXPECT_TRUE(off.Apply(0, color).equal(color));
  ExposureCompensation on(Enabled(), 3, {0, 2});
  EXPECT_TRUE(torch::allclose(on.Apply(2, color), color));
  EXPECT_TRUE(on.Apply(2, color).requires_grad());
}

// Two training frames seen with changed gains and offsets whose mean is the identity, and a model
// colour that starts flat: fitting both recovers each frame's change and the true colour (the mean
// transform is re-centred on the identity after every step, so the gauge cannot drift); the held-out frame keeps the identity.
TEST(Exposure, FitsEachFrameGainAndWhiteBalanceWithTheMeanHeldAtTheIdentity) {
  ExposureCompensation e(Enabled(), 3, {0, 1});
  torch::manual_seed(1);
  const torch::Tensor truth = torch::rand({16, 16, 3});
  const torch::Tensor gain0 = torch::tensor({0.7f, 0.8f, 0.9f}), bias0 = torch::tensor({0.02f, -0.01f, 0.03f});
  const torch::Tensor target0 = truth * gain0 + bias0, target1 = truth * (2 - gain0) - bias0;
  Adam model;
  model.Add("colour", torch::full({16, 16, 3}, 0.5f), 0.01);
  for (int it = 0; it < 3000; ++it) {
    e.Prepare(0);  // lr 0.01
    const torch::Tensor c = model.Param("colour");
    const torch::Tensor loss = (e.Apply(0, c) - target0).pow(2).mean() + (e.Apply(1, c) - target1).pow(2).mean();
    loss.backward();
    e.Step();
    model.Step();
    e.params().ZeroGrad();
    model.ZeroGrad();
  }
  const torch::Tensor t0 = e.Transform(0).detach(), t1 = e.Transform(1).detach();
  EXPECT_TRUE(torch::allclose(t0.narrow(1, 0, 3), torch::diag(gain0), 0, 0.02)) << t0;
  EXPECT_TRUE(torch::allclose(t0.select(1, 3), bias0, 0, 0.01)) << t0;
  EXPECT_TRUE(torch::allclose(t1.narrow(1, 0, 3), torch::diag(2 - gain0), 0, 0.02)) << t1;
  EXPECT_TRUE(torch::allclose(model.Param("colour").detach(), truth, 0, 0.02));
  const torch::Tensor identity = torch::cat({torch::eye(3), torch::zeros({3, 1})}, 1);
  EXPECT_TRUE(torch::allclose((t0 + t1) / 2, identity, 0, 1e-5));
  EXPECT_TRUE(torch::allclose(e.Transform(2), identity));
  EXPECT_TRUE(e.Apply(2, truth).equal(truth));
}

// Two-frame transforms loaded from a checkpoint that `write` fills.
ExposureCompensation LoadedFrom(const std::string& name,
                                const std::function<void(torch::serialize::OutputArchive&)>& write) {
  const auto path = MakeTestDir() / name;
  torch::serialize::OutputArchive out;
  write(out);
  out.save_to(path.string());
  ExposureCompensation loaded(Enabled(), 2, {0, 1});
  torch::serialize::InputArchive in;
  in.load_from(path.string());
  loaded.Load(in);
  return loaded;
}

TEST(Exposure, CheckpointRoundTripAndOlderCheckpoints) {
  ExposureCompensation e(Enabled(), 2, {0, 1});
  e.params().Param("exposure/affine").data()[1][0][3] = 0.25;
  const ExposureCompensation back = LoadedFrom("exposure.pt", [&](auto& a) { e.Save(a); });
  EXPECT_FLOAT_EQ(back.Transform(1)[0][3].item<float>(), 0.25f);
  // A checkpoint written without transforms leaves them at the identity.
  const ExposureCompensation fresh = LoadedFrom("no_exposure.pt", [](auto& a) { a.write("other", torch::zeros({1})); });
  EXPECT_FLOAT_EQ(fresh.Transform(1)[0][3].item<float>(), 0.0f);
}

}  // namespace
}  // namespace atlasgs
