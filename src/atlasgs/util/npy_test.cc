#include "atlasgs/util/npy.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>

#include <chrono>
#include <fstream>
#include <thread>

#include "atlasgs/util/error.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {

TEST(Npy, RoundTripFloatAndDouble) {
  const auto dir = MakeTestDir();
  std::vector<float> f = {1.5f, -2.f, 3.25f, 0.f, 7.f, 8.f};
  WriteNpy(dir / "a.npy", NpyArray::FromFloat({2, 3}, f.data()));
  NpyArray a = ReadNpy(dir / "a.npy");
  EXPECT_EQ(a.shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(a.dtype, "f4");
  EXPECT_EQ(a.ToFloat(), f);
  std::vector<double> d = {1e-300, 2.0, -3.0};
  WriteNpy(dir / "b.npy", NpyArray::FromDouble({3}, d.data()));
  NpyArray b = ReadNpy(dir / "b.npy");
  EXPECT_EQ(b.shape, (std::vector<int64_t>{3}));
  EXPECT_EQ(b.ToDouble(), d);
}

TEST(Npy, HeaderIsSixtyFourByteAligned) {
  std::vector<float> f(5, 1.f);
  auto bytes = SerializeNpy(NpyArray::FromFloat({5}, f.data()));
  EXPECT_EQ((bytes.size() - 5 * 4) % 64, 0u);
  EXPECT_EQ(bytes[10 + (bytes[8] | bytes[9] << 8) - 1], '\n');
}

TEST(Npy, FortranOrderIsTransposedToC) {
  // NumPy's np.asfortranarray([[1,2,3],[4,5,6]], dtype='<i4') stores 1,4,2,5,3,6.
  std::string header = "{'descr': '<i4', 'fortran_order': True, 'shape': (2, 3), }";
  header.append(64 - (10 + header.size() + 1) % 64, ' ');
  header += '\n';
  std::vector<uint8_t> buf = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0,
                              static_cast<uint8_t>(header.size()), 0};
  buf.insert(buf.end(), header.begin(), header.end());
  for (int32_t v : {1, 4, 2, 5, 3, 6})
    for (int k = 0; k < 4; ++k) buf.push_back(static_cast<uint8_t>(v >> (8 * k)));
  NpyArray a = ParseNpy(buf, "mem");
  EXPECT_EQ(a.ToFloat(), (std::vector<float>{1, 2, 3, 4, 5, 6}));
}

TEST(Npy, TruncatedDataIsAClearError) {
  const auto dir = MakeTestDir();
  std::vector<float> f(100, 2.f);
  auto bytes = SerializeNpy(NpyArray::FromFloat({10, 10}, f.data()));
  bytes.resize(bytes.size() - 7);
  std::ofstream(dir / "t.npy", std::ios::binary).write(reinterpret_cast<char*>(bytes.data()), bytes.size());
  try {
    ReadNpy(dir / "t.npy");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("t.npy"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos);
  }
}

TEST(Npy, NotNpyIsAClearError) {
  const auto dir = MakeTestDir();
  std::ofstream(dir / "x.npy") << "hello world, definitely not numpy";
  EXPECT_THROW(ReadNpy(dir / "x.npy"), Error);
  EXPECT_THROW(ReadNpy(dir / "missing.npy"), Error);
}

TEST(Npz, RoundTripCompressedAndStored) {
  const auto dir = MakeTestDir();
  std::vector<float> p(4 * 3 * 2);
  for (size_t i = 0; i < p.size(); ++i) p[i] = 0.1f * i;
  std::vector<float> c = {0.5f, 1.f, 0.25f, 0.f, 1.f, 1.f};
  for (bool compress : {true, false}) {
    WriteNpz(dir / "s.npz",
             {{"probabilities", NpyArray::FromFloat({3, 2, 4}, p.data())},
              {"confidence", NpyArray::FromFloat({3, 2}, c.data())}},
             compress);
    auto arrays = ReadNpz(dir / "s.npz");
    ASSERT_EQ(arrays.size(), 2u);
    EXPECT_EQ(arrays.at("probabilities").shape, (std::vector<int64_t>{3, 2, 4}));
    EXPECT_EQ(arrays.at("probabilities").ToFloat(), p);
    EXPECT_EQ(arrays.at("confidence").ToFloat(), c);
  }
}

TEST(Npz, SameArraysGiveIdenticalFiles) {
  const auto dir = MakeTestDir();
  std::vector<float> v = {1.f, 2.f, 3.f};
  WriteNpz(dir / "a.npz", {{"x", NpyArray::FromFloat({3}, v.data())}});
  std::this_thread::sleep_for(std::chrono::milliseconds(2100));  // zip times have 2 s resolution
  WriteNpz(dir / "b.npz", {{"x", NpyArray::FromFloat({3}, v.data())}});
  EXPECT_EQ(ReadFileBytes(dir / "a.npz"), ReadFileBytes(dir / "b.npz"));
}

TEST(Npz, CorruptArchiveIsAClearError) {
  const auto dir = MakeTestDir();
  std::ofstream(dir / "bad.npz") << "PK but not really a zip";
  try {
    ReadNpz(dir / "bad.npz");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.npz"), std::string::npos);
  }
}

// Fuzz findings and their neighbours (./run fuzz, src/atlasgs/fuzz/regressions/npy): a dtype
// without a size (std::stoi threw std::invalid_argument), a dimension beyond int64 (std::stoll threw
// std::out_of_range), an element count whose product overflows: each an error naming the file.
TEST(Npy, FuzzFindingsAreErrorsNamingTheFile) {
  const std::filesystem::path kept = std::filesystem::path(ATLASGS_SOURCE_DIR) / "src/atlasgs/fuzz/regressions/npy";
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(kept)) {
    ++files;
    try {
      ReadNpy(e.path());
      ADD_FAILURE() << e.path() << ": no error";
    } catch (const Error& err) {
      EXPECT_NE(std::string(err.what()).find(e.path().filename().string()), std::string::npos) << err.what();
    }
  }
  EXPECT_GE(files, 3);
}

// A zip entry whose directory claims far more bytes than the archive could inflate to is an error,
// not an allocation of that size.
TEST(Npz, EntrySizeBeyondTheArchiveIsAnError) {
  const auto dir = MakeTestDir();
  std::vector<float> v(16, 1.f);
  WriteNpz(dir / "a.npz", {{"x", NpyArray::FromFloat({16}, v.data())}}, /*compress=*/false);
  std::vector<uint8_t> bytes = ReadFileBytes(dir / "a.npz");
  const uint8_t central[4] = {'P', 'K', 1, 2};
  auto it = std::search(bytes.begin(), bytes.end(), central, central + 4);
  ASSERT_NE(it, bytes.end());
  const uint32_t claimed = 0x7fffffff;
  std::memcpy(&*(it + 24), &claimed, 4);  // the entry's uncompressed size in the central directory
  WriteFileBytesAtomic(dir / "big.npz", bytes);
  try {
    ReadNpz(dir / "big.npz");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("big.npz"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("corrupt zip entry 'x.npy' (2147483647 bytes from"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace atlasgs
