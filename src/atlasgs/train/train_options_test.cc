#include "atlasgs/train/train_options.h"

#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

TEST(TrainOptions, ExponentialScheduleMatchesReference) {
  LrSchedule s{0.01, 0.0001};
  EXPECT_DOUBLE_EQ(s.At(0.0), 0.01);
  EXPECT_NEAR(s.At(0.5), 0.001, 1e-15);  // geometric midpoint
  EXPECT_NEAR(s.At(1.0), 0.0001, 1e-15);
  LrSchedule structure{0.005, 0.001, 7000.0 / 40000};
  EXPECT_EQ(structure.At(6999.0 / 40000), 0.0);
  EXPECT_DOUBLE_EQ(structure.At(7000.0 / 40000), 0.005);
  EXPECT_NEAR(structure.At(1.0), 0.001, 1e-15);
}

TEST(TrainOptions, NormalPriorRampQuirk) {
  LossOptions l;
  EXPECT_DOUBLE_EQ(l.NormalPriorWeight(0.0), 0.1);
  EXPECT_NEAR(l.NormalPriorWeight(3500.0 / 40000), 0.05, 1e-12);
  EXPECT_NEAR(l.NormalPriorWeight(6999.0 / 40000), 0.1 / 7000, 1e-12);
  EXPECT_DOUBLE_EQ(l.NormalPriorWeight(7000.0 / 40000), 0.1);  // jump back up
}

TEST(TrainOptions, PresetsScaleSchedulesTogether) {
  const TrainOptions paper = PresetOptions("paper");
  EXPECT_EQ(paper.iterations, 40000);
  EXPECT_EQ(paper.At(paper.loss.depth_from), 500);
  EXPECT_EQ(paper.At(paper.growth_schedule.densify_until), 20000);
  const TrainOptions fast = PresetOptions("fast");
  EXPECT_EQ(fast.At(fast.loss.normal_consistency_from), std::lround(7000.0 / 40000 * fast.iterations));
  for (const auto& name : PresetNames()) EXPECT_NO_THROW(PresetOptions(name).Validate()) << name;
  EXPECT_THROW(PresetOptions("slow"), Error);
}

TEST(TrainOptions, OverridesJsonAndSetRoundTrip) {
  TrainOptions o = PresetOptions("test");
  ApplySetting(o, "loss.lambda_depth=0.5");
  ApplySetting(o, "model=2dgs");
  ApplySetting(o, "loss.semantic=false");
  ApplyJson(o, nlohmann::json::parse(R"({"anchor": {"voxel_size": 0.03}, "lr.offset.init": 0.02})"), "cfg.json");
  EXPECT_DOUBLE_EQ(o.loss.lambda_depth, 0.5);
  EXPECT_EQ(o.model, "2dgs");
  EXPECT_FALSE(o.loss.semantic);
  EXPECT_DOUBLE_EQ(o.anchor.voxel_size, 0.03);
  EXPECT_DOUBLE_EQ(o.lr.offset.init, 0.02);
  TrainOptions back;
  ApplyJson(back, ToJson(o), "roundtrip");
  EXPECT_EQ(ToJson(back), ToJson(o));
  try {
    ApplySetting(o, "loss.lamda_depth=1");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown option 'loss.lamda_depth'"), std::string::npos);
  }
  EXPECT_THROW(ApplySetting(o, "loss.semantic=3x"), Error);  // a string for a bool
}

// The low-pass depth is one of three names; the boolean of earlier configurations still reads, so
// that their runs resume with the depth they were trained with.
TEST(TrainOptions, LowPassDepthNamesAndTheEarlierBoolean) {
  TrainOptions o = PresetOptions("fast");
  for (const char* name : {"intersection", "centre", "clamped"}) {
    ApplySetting(o, std::string("low_pass_depth=") + name);
    EXPECT_NO_THROW(o.Validate()) << name;
  }
  ApplyJson(o, nlohmann::json::parse(R"({"low_pass_centre_depth": false})"), "old/config.json");
  EXPECT_EQ(o.low_pass_depth, "intersection");
  ApplyJson(o, nlohmann::json::parse(R"({"low_pass_centre_depth": true})"), "old/config.json");
  EXPECT_EQ(o.low_pass_depth, "centre");
  EXPECT_FALSE(ToJson(o).contains("low_pass_centre_depth"));
  EXPECT_THROW(ApplyJson(o, nlohmann::json::parse(R"({"low_pass_centre_depth": "yes"})"), "cfg"), Error);
  ApplySetting(o, "low_pass_depth=center");
  try {
    o.Validate();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'intersection', 'centre' or 'clamped', got 'center'"), std::string::npos)
        << e.what();
  }
}

// Integer options take integers in their range only: nlohmann converted 3e19 to an int with undefined
// behaviour (fuzz finding, src/atlasgs/fuzz/regressions/config); an integral float is fine.
TEST(TrainOptions, IntegerOptionsRejectFractionsAndOutOfRangeNumbers) {
  TrainOptions o = PresetOptions("fast");
  ApplyJson(o, nlohmann::json::parse(R"({"iterations": 2000.0, "seed": 18446744073709551615})"), "cfg");
  EXPECT_EQ(o.iterations, 2000);
  EXPECT_EQ(o.seed, 18446744073709551615ull);
  for (const char* bad : {R"({"iterations": 30099999999999999995})", R"({"iterations": 1.5})",
                          R"({"iterations": 3e19})", R"({"iterations": -3e19})", R"({"seed": -1})",
                          R"({"anchor": {"num_offsets": 4294967296}})", R"({"iterations": "many"})"}) {
    try {
      ApplyJson(o, nlohmann::json::parse(bad), "cfg.json");
      ADD_FAILURE() << bad << ": no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("must be an integer"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("cfg.json"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(ApplySetting(o, "iterations=1e30"), Error);
}

// The fast preset decays every learning rate of the anchor model to the end of its run (the
// reference keeps the features', the scaling's and the covariance MLP's constant); paper keeps them.
TEST(TrainOptions, FastPresetKeepsTheNormalPriorWeightFromTheFirstStep) {
  const LossOptions fast = PresetOptions("fast").loss, paper = PresetOptions("paper").loss;
  for (double progress : {0.0, 0.05, 0.17, 0.175, 0.5, 1.0})
    EXPECT_DOUBLE_EQ(fast.NormalPriorWeight(progress), 0.1) << progress;
  EXPECT_NEAR(paper.NormalPriorWeight(0.17), 0.1 * (0.175 - 0.17) / 0.175, 1e-12);  // the reference's ramp
}

TEST(TrainOptions, FastPresetDecaysEveryAnchorModelLearningRate) {
  const LearningRates fast = PresetOptions("fast").lr, paper = PresetOptions("paper").lr;
  for (const auto& [name, member] : std::vector<std::pair<const char*, LrSchedule LearningRates::*>>{
           {"offset", &LearningRates::offset}, {"anchor_feat", &LearningRates::anchor_feat},
           {"anchor_sem_feat", &LearningRates::anchor_sem_feat}, {"scaling", &LearningRates::scaling},
           {"mlp_opacity", &LearningRates::mlp_opacity}, {"mlp_cov", &LearningRates::mlp_cov},
           {"mlp_color", &LearningRates::mlp_color}, {"mlp_sem", &LearningRates::mlp_sem}}) {
    const LrSchedule& f = fast.*member;
    EXPECT_EQ(f.init, (paper.*member).init) << name;
    EXPECT_LE(f.At(1.0), 0.1 * f.At(0.0) * (1 + 1e-12)) << name;
  }
  EXPECT_EQ(paper.mlp_cov.At(1.0), paper.mlp_cov.At(0.0));
  EXPECT_NEAR(fast.mlp_cov.At(0.5), 0.004 / std::sqrt(10.0), 1e-12);  // log-linear
}

TEST(TrainOptions, StructureKeysAndAblationSwitches) {
  TrainOptions o = PresetOptions("fast");
  EXPECT_TRUE(o.structure.enabled && o.structure.l3d && o.structure.l2d);
  EXPECT_FALSE(o.structure.wall_directions);
  // Reference schedule: re-fit at 7000 of 40000, L2D from 20000, lr from the start; the fast preset
  // starts the structure terms at 35 % of its run (train_presets.cc) and keeps L2D at 50 %.
  EXPECT_EQ(PresetOptions("paper").At(PresetOptions("paper").structure.start), 7000);
  EXPECT_EQ(o.At(o.structure.start), std::lround(0.35 * o.iterations));
  EXPECT_EQ(PresetOptions("paper").At(o.structure.l2d_from), 20000);
  EXPECT_EQ(o.structure.Lr().At(o.structure.start * 0.99), 0.0);
  EXPECT_DOUBLE_EQ(o.structure.Lr().At(o.structure.start), 0.005);
  EXPECT_NEAR(o.structure.Lr().At(1.0), 0.001, 1e-15);
  ApplySetting(o, "structure.l3d=false");
  ApplySetting(o, "structure.l2d=false");
  ApplySetting(o, "structure.update_full=true");
  ApplyJson(o, nlohmann::json::parse(R"({"structure": {"lambda": 0.2, "lr": {"init": 0.01}}})"), "cfg.json");
  EXPECT_FALSE(o.structure.l3d);
  EXPECT_FALSE(o.structure.l2d);
  EXPECT_TRUE(o.structure.update_full);
  EXPECT_DOUBLE_EQ(o.structure.lambda, 0.2);
  EXPECT_DOUBLE_EQ(o.structure.lr.init, 0.01);
  EXPECT_EQ(ToJson(o)["structure"]["l3d"], false);
  EXPECT_THROW(ApplySetting(o, "structure.lr.start=0.5"), Error);  // the lr starts with structure.start
  ApplySetting(o, "structure.start=1.5");
  EXPECT_THROW(o.Validate(), Error);
}

}  // namespace
}  // namespace atlasgs
