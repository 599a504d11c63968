// Helpers shared by the report tests: a tiny synth scene and a short training run in the test's own folder.
#pragma once

#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "atlasgs/synth/dataset.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/util/error.h"

namespace atlasgs::report_testing {

inline std::filesystem::path TinyRoom(const std::filesystem::path& dir, int views = 6) {
  SynthOptions so;
  so.num_views = views;
  so.width = 64;
  so.height = 48;
  so.seed = 5;
  so.sfm_candidates_per_view = 300;
  GenerateDataset(so, dir);
  return dir;
}

inline TrainRunResult ShortRun(const std::filesystem::path& scene, const std::filesystem::path& run_dir,
                               const std::string& model, int iterations, bool eval = false) {
  TrainRunOptions run;
  run.scene = scene;
  run.run_dir = run_dir;
  run.train = PresetOptions("test");
  run.train.model = model;
  run.train.iterations = iterations;
  run.train.checkpoints = {1.0};
  run.train.log_every = 5;
  run.train.eval = eval;
  return RunTraining(run, nullptr, nullptr);
}

inline std::vector<uint8_t> DecodeBase64(const std::string& s) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::vector<uint8_t> out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : s) {
    if (c == '=') break;
    const int v = value(c);
    if (v < 0) throw Error("bad base64 character");
    acc = acc << 6 | uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(uint8_t(acc >> bits & 0xff));
    }
  }
  return out;
}

// Independent little-endian float PLY reader for the tests: property names and rows.
struct FloatPly {
  std::vector<std::string> names;
  size_t count = 0;
  std::vector<float> data;  // count x names.size()
  float At(size_t row, const std::string& name) const {
    for (size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return data[row * names.size() + i];
    throw Error("no property " + name);
  }
};

inline FloatPly ReadFloatPly(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  FloatPly ply;
  std::string line;
  std::getline(in, line);
  if (line != "ply") throw Error("not a ply");
  std::getline(in, line);
  if (line != "format binary_little_endian 1.0") throw Error("format: " + line);
  while (std::getline(in, line) && line != "end_header") {
    if (line.rfind("element vertex ", 0) == 0) ply.count = std::stoul(line.substr(15));
    else if (line.rfind("property float ", 0) == 0) ply.names.push_back(line.substr(15));
    else throw Error("unexpected header line: " + line);
  }
  ply.data.resize(ply.count * ply.names.size());
  in.read(reinterpret_cast<char*>(ply.data.data()), std::streamsize(ply.data.size() * 4));
  if (size_t(in.gcount()) != ply.data.size() * 4) throw Error("short body");
  in.peek();
  if (!in.eof()) throw Error("trailing bytes");
  return ply;
}

}  // namespace atlasgs::report_testing
