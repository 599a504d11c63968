// Seed corpora for the fuzz harnesses, cut from a synth scene (`atlasgs synth`): small, valid
// instances of every input format, in the framing the harnesses expect (fuzz_input.h).
//   atlasgs_fuzz_seeds <synth scene folder> <corpus root>   -> <corpus root>/<harness>/seed_*
#include <algorithm>
#include <iostream>

#include "atlasgs/capture/scannet_sens.h"
#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/scene/dataset.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/scene/ply_io.h"
#include "atlasgs/train/train_options.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/npy.h"

namespace fs = std::filesystem;
using namespace atlasgs;

namespace {

std::vector<fs::path> Files(const fs::path& dir, const std::string& ext, size_t count) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ext) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  if (out.size() > count) out.resize(count);
  return out;
}

void Seed(const fs::path& corpus, const std::string& harness, const std::string& name, const std::vector<uint8_t>& bytes) {
  fs::create_directories(corpus / harness);
  fuzz::WriteBytes(corpus / harness / ("seed_" + name), bytes);
}

std::vector<uint8_t> Bytes(const std::string& s) { return std::vector<uint8_t>(s.begin(), s.end()); }

// The first two images, their cameras, and the first 40 points they see (tracks cut to them).
ColmapModel SmallModel(const ColmapModel& full) {
  ColmapModel m;
  for (const auto& [id, image] : full.images) {
    if (m.images.size() == 2) break;
    m.images[id] = image;
    m.cameras[image.camera_id] = full.cameras.at(image.camera_id);
  }
  for (auto& [id, image] : m.images) {
    for (auto& p : image.point3D_ids) {
      if (p < 0 || m.points3D.size() >= 40 || m.points3D.count(static_cast<uint64_t>(p))) continue;
      ColmapPoint3D point = full.points3D.at(static_cast<uint64_t>(p));
      std::vector<ColmapTrackElement> track;
      for (const auto& t : point.track)
        if (m.images.count(t.image_id)) track.push_back(t);
      point.track = track;
      m.points3D[point.point3D_id] = point;
    }
    for (auto& p : image.point3D_ids)
      if (p >= 0 && !m.points3D.count(static_cast<uint64_t>(p))) p = -1;
  }
  return m;
}

std::vector<uint8_t> PackedModel(const fs::path& dir, const ColmapModel& m, bool text) {
  fs::create_directories(dir);
  if (text) WriteColmapModelText(dir, m);
  else WriteColmapModelBinary(dir, m);
  const char* ext = text ? ".txt" : ".bin";
  return fuzz::PackParts({ReadFileBytes(dir / (std::string("cameras") + ext)),
                          ReadFileBytes(dir / (std::string("images") + ext)),
                          ReadFileBytes(dir / (std::string("points3D") + ext))});
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: atlasgs_fuzz_seeds <synth scene folder> <corpus root>\n";
    return 2;
  }
  const fs::path scene = argv[1], corpus = argv[2], scratch = fuzz::ScratchDir() / "seeds";
  try {
    for (const auto& f : Files(scene / "depths", ".npy", 2)) Seed(corpus, "npy", f.filename().string(), ReadFileBytes(f));
    for (const auto& f : Files(scene / "normals", ".npy", 2)) Seed(corpus, "npy", f.filename().string(), ReadFileBytes(f));
    for (const auto& f : Files(scene / "semantics", ".npz", 2)) Seed(corpus, "npz", f.filename().string(), ReadFileBytes(f));
    for (const auto& f : Files(scene / "images", ".png", 2)) Seed(corpus, "image", f.filename().string(), ReadFileBytes(f));

    const ColmapModel small = SmallModel(ReadColmapModel(FindSparseModelDir(scene)));
    Seed(corpus, "colmap_binary", "model", PackedModel(scratch / "bin", small, false));
    Seed(corpus, "colmap_text", "model", PackedModel(scratch / "txt", small, true));

    PointCloud cloud;
    for (const auto& [id, p] : small.points3D) {
      cloud.xyz.push_back(p.xyz);
      cloud.rgb.push_back(p.rgb.cast<float>() / 255.f);
    }
    WritePointCloudPly(scratch / "points.ply", cloud);
    Seed(corpus, "ply_points", "points", ReadFileBytes(scratch / "points.ply"));
    TriangleMesh gt = ReadMeshPly(scene / "gt" / "mesh.ply"), mesh;
    for (size_t i = 0; i < std::min<size_t>(gt.triangles.size(), 24); ++i) {
      Eigen::Vector3i t;
      for (int k = 0; k < 3; ++k) {
        t[k] = static_cast<int>(mesh.vertices.size());
        mesh.vertices.push_back(gt.vertices[static_cast<size_t>(gt.triangles[i][k])]);
      }
      mesh.triangles.push_back(t);
    }
    WriteMeshPly(scratch / "mesh.ply", mesh);
    Seed(corpus, "ply_mesh", "mesh", ReadFileBytes(scratch / "mesh.ply"));

    for (const fs::path& p : {scene / "sparse" / "structure_normal.txt", scene / "gt" / "structure.txt"})
      if (fs::exists(p)) Seed(corpus, "structure", p.parent_path().filename().string(), ReadFileBytes(p));

    // MonoSDF cameras.npz for the harness's two images: world_mat_i = K [R | t] (4x4), scale_mat_0.
    std::map<std::string, NpyArray> cams;
    int i = 0;
    for (const auto& [id, image] : small.images) {
      const Intrinsics k = ColmapCameraToIntrinsics(small.cameras.at(image.camera_id), "seed");
      Eigen::Matrix4d K = Eigen::Matrix4d::Identity(), Rt = Eigen::Matrix4d::Identity();
      K(0, 0) = k.fx, K(1, 1) = k.fy, K(0, 2) = k.cx - 0.5, K(1, 2) = k.cy - 0.5;
      Rt.topLeftCorner<3, 3>() = image.CamFromWorld().rotation;
      Rt.topRightCorner<3, 1>() = image.CamFromWorld().translation;
      const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> world = K * Rt;
      cams["world_mat_" + std::to_string(i++)] = NpyArray::FromDouble({4, 4}, world.data());
    }
    const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> scale = Eigen::Matrix4d::Identity();
    cams["scale_mat_0"] = NpyArray::FromDouble({4, 4}, scale.data());
    WriteNpz(scratch / "cameras.npz", cams);
    Seed(corpus, "monosdf_cameras", "cameras", ReadFileBytes(scratch / "cameras.npz"));

    // A checkpoint with its right fingerprint and `latest`, and one whose fingerprint is off by a byte.
    const std::string ckpt = "atlasgs fuzz seed: a checkpoint's bytes";
    fuzz::WriteBytes(scratch / "ckpt.pt", Bytes(ckpt));
    const std::string sum = ToString(FingerprintFile(scratch / "ckpt.pt")) + "\n";
    Seed(corpus, "checkpoint", "good", fuzz::PackParts({Bytes(ckpt), Bytes(sum), Bytes("ckpt_100.pt\n")}));
    Seed(corpus, "checkpoint", "damaged", fuzz::PackParts({Bytes(ckpt + "!"), Bytes(sum), Bytes("ckpt_100.pt\n")}));

    // A two-frame ScanNet .sens: 16 x 12 JPEG colour of the scene's first image's corner, 8 x 6 depth,
    // zlib-compressed and raw.
    const ImageU8 rgb = ReadImage(Files(scene / "images", ".png", 1).at(0), 3);
    ImageU8 corner{16, 12, 3, std::vector<uint8_t>(16 * 12 * 3)};
    for (int y = 0; y < 12; ++y)
      for (int x = 0; x < 16; ++x)
        for (int c = 0; c < 3; ++c)
          corner.pixels[(y * 16 + x) * 3 + c] = rgb.pixels[(static_cast<size_t>(y) * rgb.width + x) * rgb.channels + c];
    SensHeader sens;
    sens.sensor_name = "seed";
    sens.color_width = 16, sens.color_height = 12, sens.depth_width = 8, sens.depth_height = 6;
    sens.intrinsic_color(0, 0) = sens.intrinsic_color(1, 1) = 14;
    sens.intrinsic_depth(0, 0) = sens.intrinsic_depth(1, 1) = 7;
    std::vector<SensFrameData> frames(2);
    for (size_t f = 0; f < frames.size(); ++f) {
      frames[f].color = EncodeJpeg(corner, 90);
      frames[f].camera_to_world(0, 3) = 0.1 * static_cast<double>(f);
      for (int k = 0; k < 48; ++k) frames[f].depth.push_back(static_cast<uint16_t>(1500 + 10 * k));
    }
    for (const auto depth : {SensDepthCompression::kZlibU16, SensDepthCompression::kRawU16}) {
      sens.depth_compression = depth;
      const std::string name = depth == SensDepthCompression::kZlibU16 ? "zlib" : "raw";
      WriteSensFile(scratch / (name + ".sens"), sens, frames);
      Seed(corpus, "sens", name, ReadFileBytes(scratch / (name + ".sens")));
    }
    Seed(corpus, "panoptic", "list", Bytes(R"([{"id": 1, "category_id": 131, "isthing": false}, {"id": 2, "category_id": 122}, {"id": 7, "category": "ceiling-merged"}])"));
    Seed(corpus, "panoptic", "object", Bytes(R"({"segments_info": [{"id": 3, "category_name": "floor-wood"}, {"id": 4, "category_id": 0}]})"));

    Seed(corpus, "config", "fast", Bytes(ToJson(PresetOptions("fast")).dump(1)));
    Seed(corpus, "config", "overrides", Bytes(R"({"iterations": 300, "structure": {"l3d": false}, "sky": {"lambda": 0.5}})"));
  } catch (const Error& e) {
    std::cerr << "atlasgs_fuzz_seeds: " << e.what() << "\n";
    return 1;
  }
  fs::remove_all(fuzz::ScratchDir());
  std::cout << "seeds written under " << corpus.string() << "\n";
  return 0;
}
